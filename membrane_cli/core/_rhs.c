/* The right-hand side of the indentation BVP and its analytic Jacobian, node by node in C.
 *
 * This is membrane_cli/core/model.py's Problem.fun and Problem.jac (membrane_rhs), with the
 * free-region map (membrane_free_map: model._free_map), the stored energy's quadrature
 * (membrane_stored_energy: measures.stored_energy) and solve_bvp's collocation residuals of this
 * right-hand side (membrane_collocation: scipy's collocation_fun).  Their numpy code is the
 * reference, and the tests hold the two to each other to rounding (tests/test_rhs_kernel.py):
 * the same formulas in the same order, one node at a time.  Why compiled: a numpy call costs a
 * fixed ~1 us whatever its length, and the model's right-hand side is ~150 such calls on the
 * 30-300 nodes of a solve, so 220 us a call went to overhead, not arithmetic; the failure maps
 * spent a third of their time there.  Loaded with ctypes (membrane_cli/core/kernel.py), so it
 * needs no Python headers and costs no import time to speak of.
 *
 * Arrays are C-ordered: y[(row) * m + node], J[(i * n + j) * m + node], P[(i * k + c) * m + node].
 * Equation numbers are the thesis's (model.py's module docstring has the regions).
 */
#include <math.h>
#include <string.h>

#define PI 3.14159265358979311599796346854
#define KAPPA 4.0 /* model.KAPPA: weight of the uniform part of the free-region map */

/* The integer configuration (kernel.CompiledRHS.icfg, from model.Problem) */
enum {
    I_MATERIAL, /* 0 Varga, 1 neo-Hookean */
    I_SHANK,
    I_WRINKLED,
    I_N,        /* states */
    I_K,        /* unknown parameters */
    I_N_EDGES,  /* 2, or 3 with the shank */
    I_IP,       /* the pressure's parameter, -1 for a fixed pressure */
    I_CAP, I_SHANK0, I_FREE, I_ZONE, I_OUTER, I_BASE, /* first rows of the regions (-1: none) */
    I_COUNT
};
/* The real configuration */
enum { D_J0, D_RHO, D_V0, D_P_FIXED, D_COUNT };

typedef struct {
    int material;
    double J0;
} Mat;

/* material.second(lam, mu): w_l, w_m, w_ll, w_lm, w_mm (materials.py) */
static void second(const Mat *M, double lam, double mu, double *w) {
    if (M->material == 0) {
        double J0 = M->J0, c = 2.0 / (J0 - 1.0);
        w[0] = 2.0 + c * (mu - J0 / lam);
        w[1] = 2.0 + c * (lam - J0 / mu);
        w[2] = c * J0 / (lam * lam);
        w[3] = c;
        w[4] = c * J0 / (mu * mu);
    } else {
        double il = 1.0 / lam, im = 1.0 / mu;
        double il2 = il * il, im2 = im * im;
        w[0] = lam - il2 * il * im2;
        w[1] = mu - il2 * im2 * im;
        w[2] = 1.0 + 3.0 * il2 * il2 * im2;
        w[3] = 2.0 * il2 * il * im2 * im;
        w[4] = 1.0 + 3.0 * il2 * im2 * im2;
    }
}

/* material.third(lam, mu): w_lll, w_llm, w_lmm, w_mmm */
static void third(const Mat *M, double lam, double mu, double *w) {
    if (M->material == 0) {
        double J0 = M->J0, c = 2.0 / (J0 - 1.0);
        w[0] = -2.0 * c * J0 / (lam * lam * lam);
        w[1] = 0.0;
        w[2] = 0.0;
        w[3] = -2.0 * c * J0 / (mu * mu * mu);
    } else {
        double il = 1.0 / lam, im = 1.0 / mu;
        double il2 = il * il, im2 = im * im;
        w[0] = -12.0 * il2 * il2 * il * im2;
        w[1] = -6.0 * il2 * il2 * im2 * im;
        w[2] = -6.0 * il2 * il * im2 * im2;
        w[3] = -12.0 * il2 * im2 * im2 * im;
    }
}

/* material.w(lam, mu): the strain energy per reference area (2.117; neo-Hookean) */
static double energy(const Mat *M, double lam, double mu) {
    if (M->material == 0) {
        double J0 = M->J0, b = J0 - 1.0, J = lam * mu;
        return 2.0 * (lam + mu + (1.0 + J - 2.0 * J0 - J0 * log(J)) / b);
    }
    double lm = lam * mu;
    return 0.5 * (lam * lam + mu * mu + 1.0 / (lm * lm) - 3.0);
}

static double mu_star(const Mat *M, double lam) {
    return M->material == 0 ? M->J0 / (M->J0 - 1.0 + lam) : 1.0 / sqrt(lam);
}

/* material.relaxed(lam): N1, N1', N1'' of the relaxed energy w*(lam) = w(lam, mu*(lam)) */
static void relaxed(const Mat *M, double lam, double *N) {
    double m = mu_star(M, lam), w2[5], w3[4];
    second(M, lam, m, w2);
    third(M, lam, m, w3);
    double m1 = -w2[3] / w2[4];
    double m2 = -(w3[1] + 2.0 * w3[2] * m1 + w3[3] * m1 * m1) / w2[4];
    N[0] = w2[0];
    N[1] = w2[2] + w2[3] * m1;
    N[2] = w3[0] + 2.0 * w3[1] * m1 + w3[2] * m1 * m1 + w2[3] * m2;
}

/* model._stretch_rhs and _stretch_jac at one node: L = lam', M = mu' per unit phi, (2.173),
 * (2.172), and their partial derivatives in lam, mu, tau, phi; zero at a pole node. */
typedef struct {
    double L, M, w[5];
    double L_l, L_m, L_t, L_p, M_l, M_m, M_t, M_p;
} Stretch;

static void stretch(const Mat *Mt, double lam, double mu, double ct, double st, double S,
                    double C, int pole, int jac, Stretch *o) {
    double *w = o->w;
    second(Mt, lam, mu, w);
    double w_l = w[0], w_m = w[1], w_ll = w[2], w_lm = w[3], w_mm = w[4];
    double Sx = pole ? 1.0 : S;
    double N = (w_m - lam * w_lm) * ct - (w_l - mu * w_lm) * C;
    o->L = pole ? 0.0 : N / (w_ll * Sx);
    o->M = pole ? 0.0 : (lam * ct - mu * C) / Sx;
    if (!jac)
        return;
    double w3[4];
    third(Mt, lam, mu, w3);
    double w_lll = w3[0], w_llm = w3[1], w_lmm = w3[2];
    double inv = pole ? 0.0 : 1.0 / (w_ll * Sx);
    double dN_dl = -lam * w_llm * ct - (w_ll - mu * w_llm) * C;
    double dN_dm = (w_mm - lam * w_lmm) * ct + mu * w_lmm * C;
    double dN_dt = -(w_m - lam * w_lm) * st;
    double dN_dp = (w_l - mu * w_lm) * S;
    double cot = pole ? 0.0 : C / Sx;
    o->L_l = dN_dl * inv - o->L * w_lll / w_ll;
    o->L_m = dN_dm * inv - o->L * w_llm / w_ll;
    o->L_t = dN_dt * inv;
    o->L_p = dN_dp * inv - o->L * cot;
    double iS = pole ? 0.0 : 1.0 / Sx;
    o->M_l = ct * iS;
    o->M_m = -C * iS;
    o->M_t = -lam * st * iS;
    o->M_p = pole ? 0.0 : mu - o->M * cot;
}

/* --- the free-region map (model._free_map, free_map_derivatives) ------------------------- */
static double zmap(double phi) { return log(phi / (PI - phi)) + KAPPA * phi; }
static double dz(double phi) { return 1.0 / phi + 1.0 / (PI - phi) + KAPPA; }
static double d2z(double phi) { return -1.0 / (phi * phi) + 1.0 / ((PI - phi) * (PI - phi)); }

/* np.interp(x, xp, fp) on an increasing table */
static double interp(double x, const double *xp, const double *fp, int nt) {
    if (x != x)
        return x; /* NaN passes through */
    if (x <= xp[0])
        return fp[0];
    if (x >= xp[nt - 1])
        return fp[nt - 1];
    int lo = 0, hi = nt - 1;
    while (hi - lo > 1) {
        int mid = (lo + hi) / 2;
        if (xp[mid] <= x)
            lo = mid;
        else
            hi = mid;
    }
    double slope = (fp[lo + 1] - fp[lo]) / (xp[lo + 1] - xp[lo]);
    return slope * (x - xp[lo]) + fp[lo];
}

/* phi(s) and D = dphi/ds on [a, b] at all m nodes: Newton on w = logit(phi/pi) from the
 * tabulated inverse, every node stepped until the largest step is below 3e-9 (the numpy code's
 * stopping rule, so the same iterates); w is scratch of m doubles. */
static void free_map(const double *s, int m, double a, double b, const double *ztab,
                     const double *wtab, int nt, double *phi, double *D, double *w) {
    double za = zmap(a), zb = zmap(b);
    double wa = log(a / (PI - a)), wb = log(b / (PI - b));
    double kp = KAPPA * PI;
    for (int i = 0; i < m; i++) {
        double zt = za + s[i] * (zb - za);
        double v = interp(zt, ztab, wtab, nt);
        w[i] = fmin(fmax(v, wa), wb);
    }
    for (int it = 0; it < 50; it++) {
        double big = 0.0;
        int nan = 0;
        for (int i = 0; i < m; i++) {
            double zt = za + s[i] * (zb - za);
            double sg = 1.0 / (1.0 + exp(-w[i]));
            double q = sg * (1.0 - sg);
            double dw = (w[i] + kp * sg - zt) / (1.0 + kp * q);
            double v = w[i] - dw;
            w[i] = fmin(fmax(v, wa), wb);
            double ad = fabs(dw);
            if (ad != ad)
                nan = 1;
            else if (ad > big)
                big = ad;
        }
        if (nan || !(big > 3e-9))
            break;
    }
    for (int i = 0; i < m; i++) {
        double p = PI / (1.0 + exp(-w[i]));
        p = s[i] == 0.0 ? a : (s[i] == 1.0 ? b : p);
        phi[i] = p;
        D[i] = (zb - za) / dz(p);
    }
}

/* --- the regions at one node ------------------------------------------------------------- */
/* J and P get a region's block and its parameter derivatives; NULL for the right-hand side
 * alone.  Pw (n x 2 x m) collects d f / d phi_w1 and d phi_w2 for the zone's chain rule. */
typedef struct {
    const Mat *mat;
    int n, k, m;
    double rho, kV;
    double *f, *J, *P, *Pw;
} Ctx;

#define F(r, i) ctx->f[(r) * ctx->m + (i)]
#define JJ(r, c, i) ctx->J[((r) * ctx->n + (c)) * ctx->m + (i)]
#define PP(r, c, i) ctx->P[((r) * ctx->k + (c)) * ctx->m + (i)]
#define PW(r, e, i) ctx->Pw[((r) * 2 + (e)) * ctx->m + (i)]

/* add a derivative to parameter column col (>= 0), to a zone edge (-2: phi_w1, -3: phi_w2),
 * or nowhere (-1) */
static void add_param(const Ctx *ctx, int row, int col, int i, double v) {
    if (col >= 0)
        PP(row, col, i) += v;
    else if (col <= -2)
        PW(row, -2 - col, i) += v;
}

/* The lam' and mu' rows of a region's Jacobian block in lam, mu, tau at node i, times the map's
 * factor k (the cap's e, the free region's D) */
static void stretch_rows(const Ctx *ctx, int r0, int i, double k, const Stretch *o) {
    JJ(r0, r0, i) = k * o->L_l;
    JJ(r0, r0 + 1, i) = k * o->L_m;
    JJ(r0, r0 + 2, i) = k * o->L_t;
    JJ(r0 + 1, r0, i) = k * o->M_l;
    JJ(r0 + 1, r0 + 1, i) = k * o->M_m;
    JJ(r0 + 1, r0 + 2, i) = k * o->M_t;
}

/* On the cap, phi = s e (e = phi_c1, or phi_s with the shank): lam, mu, tau, v */
static void cap(const Ctx *ctx, int r0, const double *s, const double *y, int i, double e,
                int col_end) {
    int m = ctx->m;
    double lam = y[r0 * m + i], mu = y[(r0 + 1) * m + i], tau = y[(r0 + 2) * m + i];
    int pole = s[i] == 0.0;
    double phi = s[i] * e, S = sin(phi), C = cos(phi), ct = cos(tau), st = sin(tau);
    Stretch o;
    stretch(ctx->mat, lam, mu, ct, st, S, C, pole, ctx->J != NULL, &o);
    double kV = ctx->kV, u2 = (mu * S) * (mu * S);
    double g[4] = {o.L, o.M, -lam / ctx->rho, kV * u2 * lam * st};
    for (int r = 0; r < 4; r++)
        F(r0 + r, i) = e * g[r];
    if (!ctx->J)
        return;
    stretch_rows(ctx, r0, i, e, &o);
    JJ(r0 + 2, r0, i) = -e / ctx->rho;
    JJ(r0 + 3, r0, i) = e * kV * u2 * st;
    JJ(r0 + 3, r0 + 1, i) = e * kV * 2.0 * mu * (S * S) * lam * st;
    JJ(r0 + 3, r0 + 2, i) = e * kV * u2 * lam * ct;
    double gp[4] = {o.L_p, o.M_p, 0.0 * s[i], kV * 2.0 * (mu * mu) * S * C * lam * st};
    for (int r = 0; r < 4; r++)
        add_param(ctx, r0 + r, col_end, i, g[r] + e * s[i] * gp[r]);
}

/* On the cylinder, phi = a + s (b - a) from phi_s to phi_c1: lam, h, v with mu = rho / sin(phi) */
static void shank(const Ctx *ctx, int r0, const double *s, const double *y, int i, double a,
                  double b) {
    int m = ctx->m;
    double lam = y[r0 * m + i];
    double phi = a + s[i] * (b - a), S = sin(phi), C = cos(phi);
    double mu = ctx->rho / S;
    Stretch o;
    stretch(ctx->mat, lam, mu, 0.0, -1.0, S, C, 0, ctx->J != NULL, &o);
    double kV = ctx->kV, D = b - a, rho2 = ctx->rho * ctx->rho;
    double g[3] = {o.L, lam, -kV * rho2 * lam};
    for (int r = 0; r < 3; r++)
        F(r0 + r, i) = D * g[r];
    if (!ctx->J)
        return;
    /* model.py passes M = 0 to _stretch_jac here; only L's derivatives are used */
    double L_phi = o.L_p + o.L_m * (-mu * C / S); /* mu = rho / sin(phi) moves with phi */
    JJ(r0, r0, i) = D * o.L_l;
    JJ(r0 + 1, r0, i) = D;
    JJ(r0 + 2, r0, i) = -D * kV * rho2;
    double gp[3] = {L_phi, 0.0, 0.0};
    for (int r = 0; r < 3; r++) {
        add_param(ctx, r0 + r, 0, i, -g[r] + D * (1.0 - s[i]) * gp[r]);
        add_param(ctx, r0 + r, 1, i, g[r] + D * s[i] * gp[r]);
    }
}

/* phi_a, phi_b, D_a, D_b of the free-region map at one node; ends = {z(b) - z(a), z'(a), z'(b)}
 * of the region, computed once (model.free_map_derivatives) */
static void map_derivatives(double s, const double *ends, double phi, double *out) {
    double dzp = dz(phi), zba = ends[0];
    out[0] = (1.0 - s) * ends[1] / dzp;
    out[1] = s * ends[2] / dzp;
    out[2] = -ends[1] / dzp - zba * d2z(phi) * out[0] / (dzp * dzp);
    out[3] = ends[2] / dzp - zba * d2z(phi) * out[1] / (dzp * dzp);
}

/* free_map on [a, b] and the constants map_derivatives needs */
static void region_map(const double *s, int m, double a, double b, const double *ztab,
                       const double *wtab, int nt, double *phi, double *D, double *w,
                       double *ends) {
    free_map(s, m, a, b, ztab, wtab, nt, phi, D, w);
    ends[0] = zmap(b) - zmap(a);
    ends[1] = dz(a);
    ends[2] = dz(b);
}

/* Free membrane (taut, p_c = 0) on the graded map of a region: lam, mu, tau, h, v, at the
 * node's phi and D = dphi/ds; ends: the map's constants (map_derivatives).
 * zone != 0: the hoop-wrinkled zone, T2 = 0 and the relaxed energy (model._zone). */
static void free_region(const Ctx *ctx, int r0, const double *s, const double *y, int i,
                        const double *ends, double p, double phi, double D, int zone,
                        int col_a, int col_b, int col_p) {
    int m = ctx->m;
    double lam = y[r0 * m + i], mu = y[(r0 + 1) * m + i], tau = y[(r0 + 2) * m + i];
    double S = sin(phi), C = cos(phi), ct = cos(tau), st = sin(tau);
    double kV = ctx->kV, u2 = (mu * S) * (mu * S);
    double L, M, T, N1 = 0, N1p = 0, N1pp = 0, w_l = 0;
    Stretch o;
    if (zone) {
        double N[3];
        relaxed(ctx->mat, lam, N);
        N1 = N[0], N1p = N[1], N1pp = N[2];
        L = -N1 * C / (N1p * S);
        M = (lam * ct - mu * C) / S;
        T = lam * mu * p / N1;
    } else {
        stretch(ctx->mat, lam, mu, ct, st, S, C, 0, ctx->J != NULL, &o);
        w_l = o.w[0];
        L = o.L, M = o.M;
        T = (lam * mu * p - o.w[1] * st / S) / w_l;
    }
    double g[5] = {L, M, T, -lam * st, kV * u2 * lam * st};
    for (int r = 0; r < 5; r++)
        F(r0 + r, i) = D * g[r];
    if (!ctx->J)
        return;
    double gp[5];
    if (zone) {
        JJ(r0, r0, i) = -D * (C / S) * (1.0 - N1 * N1pp / (N1p * N1p));
        JJ(r0 + 1, r0, i) = D * ct / S;
        JJ(r0 + 1, r0 + 1, i) = -D * C / S;
        JJ(r0 + 1, r0 + 2, i) = -D * lam * st / S;
        JJ(r0 + 2, r0, i) = D * (mu * p - T * N1p) / N1;
        JJ(r0 + 2, r0 + 1, i) = D * lam * p / N1;
        gp[0] = N1 / (N1p * (S * S));
        gp[1] = mu - M * C / S;
        gp[2] = 0.0;
    } else {
        double w_m = o.w[1], w_ll = o.w[2], w_lm = o.w[3], w_mm = o.w[4];
        double T_l = (mu * p - w_lm * st / S - T * w_ll) / w_l;
        double T_m = (lam * p - w_mm * st / S - T * w_lm) / w_l;
        double T_t = (-w_m * ct / S) / w_l;
        double T_p = (w_m * st * C / (S * S)) / w_l;
        stretch_rows(ctx, r0, i, D, &o);
        JJ(r0 + 2, r0, i) = D * T_l;
        JJ(r0 + 2, r0 + 1, i) = D * T_m;
        JJ(r0 + 2, r0 + 2, i) = D * T_t;
        gp[0] = o.L_p;
        gp[1] = o.M_p;
        gp[2] = T_p;
    }
    JJ(r0 + 3, r0, i) = -D * st;
    JJ(r0 + 3, r0 + 2, i) = -D * lam * ct;
    JJ(r0 + 4, r0, i) = D * kV * u2 * st;
    JJ(r0 + 4, r0 + 1, i) = D * kV * 2.0 * mu * (S * S) * lam * st;
    JJ(r0 + 4, r0 + 2, i) = D * kV * u2 * lam * ct;
    gp[3] = 0.0;
    gp[4] = kV * 2.0 * (mu * mu) * S * C * lam * st;
    double md[4];
    map_derivatives(s[i], ends, phi, md);
    for (int r = 0; r < 5; r++) {
        add_param(ctx, r0 + r, col_a, i, md[2] * g[r] + D * gp[r] * md[0]);
        add_param(ctx, r0 + r, col_b, i, md[3] * g[r] + D * gp[r] * md[1]);
    }
    if (col_p >= 0)
        PP(r0 + 2, col_p, i) += D * lam * mu / (zone ? N1 : w_l);
}

/* On the support, from the pole phi = pi: phi = pi - s c, c = pi - phi_c2: lam, mu */
static void base(const Ctx *ctx, int r0, const double *s, const double *y, int i, double b,
                 int col) {
    int m = ctx->m;
    double lam = y[r0 * m + i], mu = y[(r0 + 1) * m + i];
    double c = PI - b;
    int pole = s[i] == 0.0;
    double S = sin(s[i] * c), C = -cos(s[i] * c); /* sin(phi) from the distance to the pole */
    Stretch o;
    stretch(ctx->mat, lam, mu, -1.0, 0.0, S, C, pole, ctx->J != NULL, &o);
    F(r0, i) = -c * o.L;
    F(r0 + 1, i) = -c * o.M;
    if (!ctx->J)
        return;
    JJ(r0, r0, i) = -c * o.L_l;
    JJ(r0, r0 + 1, i) = -c * o.L_m;
    JJ(r0 + 1, r0, i) = -c * o.M_l;
    JJ(r0 + 1, r0 + 1, i) = -c * o.M_m;
    /* d phi / d b = s and d(-c)/db = 1:  d/db = g - c s g_phi */
    add_param(ctx, r0, col, i, o.L - c * s[i] * o.L_p);
    add_param(ctx, r0 + 1, col, i, o.M - c * s[i] * o.M_p);
}

static double expit(double z) { return 1.0 / (1.0 + exp(-z)); }

/* one component of the solution's cubic at offset t within its interval (cubic.CubicPieces) */
static double spline(const double *c, size_t plane, size_t at, double t) {
    double z2 = t * t;
    return c[3 * plane + at] + c[2 * plane + at] * t + c[plane + at] * z2 + c[at] * (z2 * t);
}

/* The right-hand side (J == NULL) or also its Jacobians J (n x n x m) and P (n x k x m) of the
 * problem configured by icfg, dcfg, at the m nodes s with states y (n x m) and parameters params.
 * scratch: 3 m doubles, and 2 n m more with J when wrinkled.  Returns 0. */
int membrane_rhs(const int *icfg, const double *dcfg, int m, const double *s, const double *y,
                 const double *params, const double *ztab, const double *wtab, int nt, double *f,
                 double *J, double *P, double *scratch) {
    Mat mat = {icfg[I_MATERIAL], dcfg[D_J0]};
    int n = icfg[I_N], k = icfg[I_K], ne = icfg[I_N_EDGES], ip = icfg[I_IP];
    int shank_on = icfg[I_SHANK], wrinkled = icfg[I_WRINKLED];
    Ctx ctx = {&mat, n, k, m, dcfg[D_RHO], PI / dcfg[D_V0], f, J, P, NULL};
    double e[3];
    for (int j = 0; j < ne; j++)
        e[j] = PI * expit(params[j]);
    double phs = shank_on ? e[0] : 0.0, a = e[ne - 2], b = e[ne - 1];
    double p = ip >= 0 ? params[ip] : dcfg[D_P_FIXED];
    int c1 = ne - 2, c2 = ne - 1;
    double *phi = scratch, *D = scratch + m, *w = scratch + 2 * m, ends[3];
    if (J) {
        memset(J, 0, sizeof(double) * (size_t)n * n * m);
        memset(P, 0, sizeof(double) * (size_t)n * k * m);
    }
    double cap_end = shank_on ? phs : a;
    int cap_col = shank_on ? 0 : c1;
    for (int i = 0; i < m; i++)
        cap(&ctx, icfg[I_CAP], s, y, i, cap_end, J ? cap_col : -1);
    if (shank_on)
        for (int i = 0; i < m; i++)
            shank(&ctx, icfg[I_SHANK0], s, y, i, phs, a);
    int colp = J ? ip : -1;
    if (wrinkled) {
        /* model._zone_chain: phi_w1 = a + (b - a) q1, phi_w2 = w1 + (b - w1) q2 */
        double z1 = params[ne], z2 = params[ne + 1];
        double q1 = expit(z1), q2 = expit(z2);
        double w1 = a + (b - a) * q1, w2 = w1 + (b - w1) * q2;
        double *Pw = NULL;
        if (J) {
            Pw = scratch + 3 * m;
            memset(Pw, 0, sizeof(double) * (size_t)n * 2 * m);
        }
        ctx.Pw = Pw;
        region_map(s, m, a, w1, ztab, wtab, nt, phi, D, w, ends);
        for (int i = 0; i < m; i++)
            free_region(&ctx, icfg[I_FREE], s, y, i, ends, p, phi[i], D[i], 0,
                        J ? c1 : -1, J ? -2 : -1, colp);
        region_map(s, m, w1, w2, ztab, wtab, nt, phi, D, w, ends);
        for (int i = 0; i < m; i++)
            free_region(&ctx, icfg[I_ZONE], s, y, i, ends, p, phi[i], D[i], 1,
                        J ? -2 : -1, J ? -3 : -1, colp);
        region_map(s, m, w2, b, ztab, wtab, nt, phi, D, w, ends);
        for (int i = 0; i < m; i++)
            free_region(&ctx, icfg[I_OUTER], s, y, i, ends, p, phi[i], D[i], 0,
                        J ? -3 : -1, J ? c2 : -1, colp);
        if (J) {
            /* the zone edges' chain rule (model.Problem.jac): d[(edge, var)] */
            double d1[4] = {1.0 - q1, q1, (b - a) * q1 * (1.0 - q1), 0.0};
            double d2[4];
            for (int v = 0; v < 3; v++)
                d2[v] = (1.0 - q2) * d1[v];
            d2[1] += q2;
            d2[3] = (b - w1) * q2 * (1.0 - q2);
            int cols[4] = {c1, c2, ne, ne + 1};
            for (int v = 0; v < 4; v++)
                for (int r = 0; r < n; r++)
                    for (int i = 0; i < m; i++) {
                        double *dst = &P[(r * k + cols[v]) * m + i];
                        if (d1[v] != 0.0)
                            *dst += Pw[(r * 2) * m + i] * d1[v];
                        if (d2[v] != 0.0)
                            *dst += Pw[(r * 2 + 1) * m + i] * d2[v];
                    }
        }
    } else {
        region_map(s, m, a, b, ztab, wtab, nt, phi, D, w, ends);
        for (int i = 0; i < m; i++)
            free_region(&ctx, icfg[I_FREE], s, y, i, ends, p, phi[i], D[i], 0,
                        J ? c1 : -1, J ? c2 : -1, colp);
    }
    for (int i = 0; i < m; i++)
        base(&ctx, icfg[I_BASE], s, y, i, b, J ? c2 : -1);
    if (J) {
        /* the contact angles are logits: d phi / d z = phi (pi - phi) / pi */
        for (int c = 0; c < ne; c++) {
            double sc = e[c] * (PI - e[c]) / PI;
            for (int r = 0; r < n; r++)
                for (int i = 0; i < m; i++)
                    P[(r * k + c) * m + i] *= sc;
        }
    }
    return 0;
}

/* The free-region map alone (model.free_map): phi and D = dphi/ds at the m points s on [a, b];
 * w: scratch of m doubles.  Returns 0. */
int membrane_free_map(int m, const double *s, double a, double b, const double *ztab,
                      const double *wtab, int nt, double *phi, double *D, double *w) {
    free_map(s, m, a, b, ztab, wtab, nt, phi, D, w);
    return 0;
}

/* measures.stored_energy: E / (A G) = (1/2) int_0^pi w sin(phi) dphi, by ng-point Gauss-Legendre
 * (nodes gx, weights gw on [0, 1]) on every interval of the converged solution's mesh x (m nodes),
 * its cubic c (4, n, m - 1) evaluated within each interval, w*(lam) in a wrinkled zone.
 * scratch: 4 ng (m - 1) doubles.  Returns E. */
double membrane_stored_energy(const int *icfg, const double *dcfg, int m, const double *x,
                              const double *c, const double *params, int ng, const double *gx,
                              const double *gw, const double *ztab, const double *wtab, int nt,
                              double *scratch) {
    Mat mat = {icfg[I_MATERIAL], dcfg[D_J0]};
    int n = icfg[I_N], ne = icfg[I_N_EDGES], shank_on = icfg[I_SHANK];
    int nint = m - 1, np = ng * nint;
    size_t plane = (size_t)n * nint;
    double rho = dcfg[D_RHO];
    double e[3];
    for (int j = 0; j < ne; j++)
        e[j] = PI * expit(params[j]);
    double phs = shank_on ? e[0] : 0.0, a = e[ne - 2], b = e[ne - 1];
    double *sp = scratch, *wt = scratch + np, *phi = scratch + 2 * np, *D = scratch + 3 * np;
    for (int i = 0; i < nint; i++) {
        double h = x[i + 1] - x[i];
        for (int g = 0; g < ng; g++) {
            sp[i * ng + g] = x[i] + h * gx[g];
            wt[i * ng + g] = h * gw[g];
        }
    }
/* the spline's component r at point j (in interval j / ng) */
#define Y(r, j)                                                                        \
    (spline(c, plane, (size_t)(r) * nint + (j) / ng, sp[j] - x[(j) / ng]))
    double total = 0.0;
    /* the cap, phi = s e, and the shank, phi = phs + s (a - phs), mu = rho / sin(phi) */
    double cap_end = shank_on ? phs : a;
    int r0 = icfg[I_CAP];
    for (int j = 0; j < np; j++) {
        double S = sin(sp[j] * cap_end);
        total += wt[j] * (energy(&mat, Y(r0, j), Y(r0 + 1, j)) * S * cap_end);
    }
    if (shank_on) {
        r0 = icfg[I_SHANK0];
        for (int j = 0; j < np; j++) {
            double S = sin(phs + sp[j] * (a - phs));
            total += wt[j] * (energy(&mat, Y(r0, j), rho / S) * S * (a - phs));
        }
    }
    /* the free membrane on its graded map(s) */
    double lo[3] = {a, 0, 0}, hi[3] = {b, 0, 0};
    int rows[3] = {icfg[I_FREE], -1, -1}, zone[3] = {0, 0, 0}, nfree = 1;
    if (icfg[I_WRINKLED]) {
        double q1 = expit(params[ne]), q2 = expit(params[ne + 1]);
        double w1 = a + (b - a) * q1, w2 = w1 + (b - w1) * q2;
        lo[0] = a, hi[0] = w1, lo[1] = w1, hi[1] = w2, lo[2] = w2, hi[2] = b;
        rows[1] = icfg[I_ZONE], rows[2] = icfg[I_OUTER], zone[1] = 1, nfree = 3;
    }
    for (int f = 0; f < nfree; f++) {
        free_map(sp, np, lo[f], hi[f], ztab, wtab, nt, phi, D, D); /* D is its Newton scratch too */
        r0 = rows[f];
        for (int j = 0; j < np; j++) {
            double lam = Y(r0, j);
            double mu = zone[f] ? mu_star(&mat, lam) : Y(r0 + 1, j);
            double dphi = D[j];
            total += wt[j] * (energy(&mat, lam, mu) * sin(phi[j]) * dphi);
        }
    }
    /* the support, phi = pi - s c from the pole */
    double cc = PI - b;
    r0 = icfg[I_BASE];
    for (int j = 0; j < np; j++)
        total += wt[j] * (energy(&mat, Y(r0, j), Y(r0 + 1, j)) * sin(sp[j] * cc) * cc);
#undef Y
    return 0.5 * total;
}

/* scipy's collocation_fun (solve_bvp's collocation residuals) with this right-hand side, in one
 * call: f at the m nodes x, the cubic's midpoints y_middle, f_middle there, and the residuals
 * col_res = y_i+1 - y_i - h/6 (f_i + f_i+1 + 4 f_middle), by scipy's arithmetic in its order.
 * y: (n, m); col_res, y_middle, f_middle: (n, m - 1); f: (n, m).  scratch: 4 m doubles. */
int membrane_collocation(const int *icfg, const double *dcfg, int m, const double *x,
                         const double *h, const double *y, const double *params,
                         const double *ztab, const double *wtab, int nt, double *col_res,
                         double *y_middle, double *f, double *f_middle, double *scratch) {
    int n = icfg[I_N], mm = m - 1;
    double *x_middle = scratch + 3 * m;
    membrane_rhs(icfg, dcfg, m, x, y, params, ztab, wtab, nt, f, NULL, NULL, scratch);
    for (int r = 0; r < n; r++)
        for (int i = 0; i < mm; i++) {
            size_t a = (size_t)r * m + i, o = (size_t)r * mm + i;
            y_middle[o] = 0.5 * (y[a + 1] + y[a]) - 0.125 * h[i] * (f[a + 1] - f[a]);
        }
    for (int i = 0; i < mm; i++)
        x_middle[i] = x[i] + 0.5 * h[i];
    membrane_rhs(icfg, dcfg, mm, x_middle, y_middle, params, ztab, wtab, nt, f_middle, NULL,
                 NULL, scratch);
    for (int r = 0; r < n; r++)
        for (int i = 0; i < mm; i++) {
            size_t a = (size_t)r * m + i, o = (size_t)r * mm + i;
            col_res[o] = y[a + 1] - y[a] - h[i] / 6 * (f[a] + f[a + 1] + 4 * f_middle[o]);
        }
    return 0;
}
