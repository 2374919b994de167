"""The indentation boundary-value problem in the form scipy's ``solve_bvp`` takes.

Symbols (thesis numbering; nondimensional, R = 1, G = 1)
--------------------------------------------------------
phi             reference (material) polar angle, phi = 0 under the indenter tip
lam, mu         meridional and hoop stretch (2.36, 2.39); mu = u / sin(phi) (2.72)
tau             tangent angle of the meridian: l = cos(tau) i - sin(tau) k (2.161)
u, h            radius and height of the deformed point (2.175, 2.176)
p               fluid pressure p_f (2.150); p0 its value for the inflated sphere (3.12)
p_c             contact pressure (2.157)
rho             indenter radius; the cap is a sphere of radius rho, tip at height h_d
phi_c1, phi_c2  contact edges with the indenter and with the support (3.14)
r0              inflated radius (3.2); V0 = 4 pi r0^3 / 3 (2.156)

Equations: lam' (2.173), tau' (2.174), mu' (2.172), h' = -lam sin(tau) (2.180),
V' = pi u^2 lam sin(tau) (the disk sum 3.13 written along the meridian).  The stored energy
E = 2 pi int w sin(phi) dphi is a quadrature of the converged solution (``bvp.stored_energy``):
carrying it as three more states made every Newton step about 1.6 times dearer for no gain in
accuracy.

Three regions, one interval
---------------------------
Each region is mapped onto s in [0, 1] and the three state vectors are stacked, so one
``solve_bvp`` call solves the whole free-boundary problem with phi_c1, phi_c2 (and p, and the tip
height when the pole stretch is prescribed) as unknown parameters:

======  ====================  =======================================  =====================
region  phi(s)                states                                   contact
======  ====================  =======================================  =====================
1 cap   s phi_c1              lam, mu, tau, v                          tau' = -lam / rho
2 free  z(phi) linear in s,   lam, mu, tau, h, v                       p_c = 0
        z = logit(phi/pi) + KAPPA phi
3 base  pi - s (pi - phi_c2)  lam, mu                                  tau = pi, h = 0
======  ====================  =======================================  =====================

Region 3 runs *from* the pole phi = pi, so both poles sit at s = 0 and sin(phi) near phi = pi is
computed from the distance to the pole, sin(s (pi - phi_c2)), never from phi itself (NOTES.md).
The hoop stretch mu, not u, is the state everywhere: u = mu sin(phi) near a pole would divide the
absolute error of u by a small number.  At the poles mu = lam (boundary condition) and
lam' = mu' = 0 (removable singularities).  ``v = V / V0`` is a quadrature state, so the volume
constraint is a boundary condition.

The free region's map (:func:`free_map`) grades the resolution towards small contacts: near a
small contact the free membrane varies on the scale of the contact itself, so a uniform map in
phi would leave the mesh refinement to resolve a layer phi_c1 wide.

On the cap the height is algebraic, h = h_d + rho (1 - cos tau), so region 1 carries no h; on the
support tau = pi and h = 0, so region 3 carries neither.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .materials import Material

PI = np.pi

# State layout: indices into the stacked state vector y (shape (N_STATES, m)).
LAM1, MU1, TAU1, V1 = 0, 1, 2, 3
LAM2, MU2, TAU2, H2, V2 = 4, 5, 6, 7, 8
LAM3, MU3 = 9, 10
N_STATES = 11


@dataclass(frozen=True)
class Problem:
    """One boundary-value problem: material, geometry, pressure mode and the control.

    pressure  ``"volume"`` (V = V0, p unknown) or ``"constant"`` (p = p_fixed, permeable membrane)
    control   ``"d"``: tip height ``h_d`` prescribed; ``"lambda_0"``: pole stretch ``lam0``
              prescribed and ``h_d`` unknown (passes the near-vertical rise of lam0 at failure)

    Unknown parameters, in order: logit(phi_c1/pi), logit(phi_c2/pi), then p (volume mode),
    then h_d (lambda_0 mode).  The logits keep 0 < phi_c1 < phi_c2 < pi through every Newton
    iterate (the free-region map needs it) and resolve contact angles near the poles in
    relative terms.
    """

    material: Material
    r0: float
    rho: float
    pressure: str = "volume"
    control: str = "d"
    h_d: float = 0.0  # used when control == "d"
    lam0: float = 1.0  # used when control == "lambda_0"
    p_fixed: float = 0.0  # used when pressure == "constant"

    # --- parameter bookkeeping -------------------------------------------------------------
    @property
    def V0(self) -> float:
        return 4.0 * PI * self.r0**3 / 3.0

    @property
    def n_params(self) -> int:
        return 2 + (self.pressure == "volume") + (self.control == "lambda_0")

    def unpack(self, params):
        """Return ``(phi_c1, phi_c2, p, h_d)`` from the unknown-parameter vector."""
        a, b = PI * _expit(params[0]), PI * _expit(params[1])
        i = 2
        if self.pressure == "volume":
            p = params[i]
            i += 1
        else:
            p = self.p_fixed
        h_d = params[i] if self.control == "lambda_0" else self.h_d
        return a, b, p, h_d

    def pack(self, phi_c1, phi_c2, p, h_d) -> np.ndarray:
        out = [float(_logit(phi_c1 / PI)), float(_logit(phi_c2 / PI))]
        if self.pressure == "volume":
            out.append(p)
        if self.control == "lambda_0":
            out.append(h_d)
        return np.array(out, dtype=float)

    @property
    def i_p(self) -> int | None:
        return 2 if self.pressure == "volume" else None

    @property
    def i_hd(self) -> int | None:
        return self.n_params - 1 if self.control == "lambda_0" else None

    # --- the pieces shared by the regions ---------------------------------------------------
    def _stretch_rhs(self, lam, mu, ct, st, S, C, pole):
        """lam' (2.173) and mu' (2.172) per unit phi, with the removable pole singularity."""
        w_l, w_m, w_ll, w_lm, w_mm = self.material.second(lam, mu)
        Sx = np.where(pole, 1.0, S)
        N = (w_m - lam * w_lm) * ct - (w_l - mu * w_lm) * C
        L = np.where(pole, 0.0, N / (w_ll * Sx))
        M = np.where(pole, 0.0, (lam * ct - mu * C) / Sx)
        return L, M, (w_l, w_m, w_ll, w_lm, w_mm), N, Sx

    def _stretch_jac(self, lam, mu, ct, st, S, C, pole, L, M, der, Sx):
        """Partial derivatives of (L, M) with respect to lam, mu, tau and phi."""
        w_l, w_m, w_ll, w_lm, w_mm = der
        w_lll, w_llm, w_lmm, _ = self.material.third(lam, mu)
        inv = np.where(pole, 0.0, 1.0 / (w_ll * Sx))
        dN_dl = -lam * w_llm * ct - (w_ll - mu * w_llm) * C
        dN_dm = (w_mm - lam * w_lmm) * ct + mu * w_lmm * C
        dN_dt = -(w_m - lam * w_lm) * st
        dN_dp = (w_l - mu * w_lm) * S
        cot = np.where(pole, 0.0, C / Sx)
        L_l = dN_dl * inv - L * w_lll / w_ll
        L_m = dN_dm * inv - L * w_llm / w_ll
        L_t = dN_dt * inv
        L_p = dN_dp * inv - L * cot
        iS = np.where(pole, 0.0, 1.0 / Sx)
        M_l = ct * iS
        M_m = -C * iS
        M_t = -lam * st * iS
        M_p = np.where(pole, 0.0, mu - M * cot)
        return (L_l, L_m, L_t, L_p), (M_l, M_m, M_t, M_p)

    def _geometry(self, s, params):
        a, b, p, h_d = self.unpack(params)
        c = PI - b
        phi1 = s * a
        phi2, D2 = free_map(s, a, b)
        S3 = np.sin(s * c)  # sin(phi) from the distance to the pole phi = pi
        C3 = -np.cos(s * c)
        return a, b, c, p, h_d, phi1, phi2, D2, S3, C3

    # --- solve_bvp callbacks ----------------------------------------------------------------
    def fun(self, s, y, params):
        """Right-hand side dy/ds, shape (N_STATES, m)."""
        a, b, c, p, h_d, phi1, phi2, D, S3, C3 = self._geometry(s, params)
        mat = self.material
        pole = s == 0.0
        f = np.empty_like(y)
        kV = PI / self.V0

        # region 1: on the cap
        lam, mu, tau = y[LAM1], y[MU1], y[TAU1]
        S, C = np.sin(phi1), np.cos(phi1)
        ct, st = np.cos(tau), np.sin(tau)
        L, M, der, _, _ = self._stretch_rhs(lam, mu, ct, st, S, C, pole)
        f[LAM1] = a * L
        f[MU1] = a * M
        f[TAU1] = -a * lam / self.rho
        f[V1] = a * kV * (mu * S) ** 2 * lam * st

        # region 2: free
        lam, mu, tau = y[LAM2], y[MU2], y[TAU2]
        S, C = np.sin(phi2), np.cos(phi2)
        ct, st = np.cos(tau), np.sin(tau)
        nopole = np.zeros_like(pole)
        L, M, der, _, _ = self._stretch_rhs(lam, mu, ct, st, S, C, nopole)
        w_l, w_m = der[0], der[1]
        f[LAM2] = D * L
        f[MU2] = D * M
        f[TAU2] = D * (lam * mu * p - w_m * st / S) / w_l
        f[H2] = -D * lam * st
        f[V2] = D * kV * (mu * S) ** 2 * lam * st

        # region 3: on the support, integrated from phi = pi towards phi_c2
        lam, mu = y[LAM3], y[MU3]
        L, M, der, _, _ = self._stretch_rhs(lam, mu, -1.0, 0.0, S3, C3, pole)
        f[LAM3] = -c * L
        f[MU3] = -c * M
        return f

    def jac(self, s, y, params):
        """Analytic Jacobians (df/dy, df/dparams), shapes (n, n, m) and (n, k, m)."""
        a, b, c, p, h_d, phi1, phi2, D, S3, C3 = self._geometry(s, params)
        m = s.size
        pole = s == 0.0
        nopole = np.zeros_like(pole)
        k = self.n_params
        J = np.zeros((N_STATES, N_STATES, m))
        P = np.zeros((N_STATES, k, m))
        kV = PI / self.V0

        # region 1 ------------------------------------------------------------------------
        lam, mu, tau = y[LAM1], y[MU1], y[TAU1]
        S, C = np.sin(phi1), np.cos(phi1)
        ct, st = np.cos(tau), np.sin(tau)
        L, M, der, _, Sx = self._stretch_rhs(lam, mu, ct, st, S, C, pole)
        (L_l, L_m, L_t, L_p), (M_l, M_m, M_t, M_p) = self._stretch_jac(
            lam, mu, ct, st, S, C, pole, L, M, der, Sx
        )
        J[LAM1, LAM1], J[LAM1, MU1], J[LAM1, TAU1] = a * L_l, a * L_m, a * L_t
        J[MU1, LAM1], J[MU1, MU1], J[MU1, TAU1] = a * M_l, a * M_m, a * M_t
        J[TAU1, LAM1] = -a / self.rho
        u2 = (mu * S) ** 2
        J[V1, LAM1] = a * kV * u2 * st
        J[V1, MU1] = a * kV * 2.0 * mu * S**2 * lam * st
        J[V1, TAU1] = a * kV * u2 * lam * ct
        # d/d phi_c1: f = a g(phi = s a)  ->  g + a s g_phi
        V_p = kV * 2.0 * mu**2 * S * C * lam * st
        P[LAM1, 0] = L + a * s * L_p
        P[MU1, 0] = M + a * s * M_p
        P[TAU1, 0] = -lam / self.rho
        P[V1, 0] = kV * u2 * lam * st + a * s * V_p

        # region 2 ------------------------------------------------------------------------
        lam, mu, tau = y[LAM2], y[MU2], y[TAU2]
        S, C = np.sin(phi2), np.cos(phi2)
        ct, st = np.cos(tau), np.sin(tau)
        L, M, der, _, Sx = self._stretch_rhs(lam, mu, ct, st, S, C, nopole)
        (L_l, L_m, L_t, L_p), (M_l, M_m, M_t, M_p) = self._stretch_jac(
            lam, mu, ct, st, S, C, nopole, L, M, der, Sx
        )
        w_l, w_m, w_ll, w_lm, w_mm = der
        Q = lam * mu * p - w_m * st / S
        T = Q / w_l
        T_l = (mu * p - w_lm * st / S - T * w_ll) / w_l
        T_m = (lam * p - w_mm * st / S - T * w_lm) / w_l
        T_t = (-w_m * ct / S) / w_l
        T_p = (w_m * st * C / S**2) / w_l
        T_pr = lam * mu / w_l
        u2 = (mu * S) ** 2
        Vg = kV * u2 * lam * st
        J[LAM2, LAM2], J[LAM2, MU2], J[LAM2, TAU2] = D * L_l, D * L_m, D * L_t
        J[MU2, LAM2], J[MU2, MU2], J[MU2, TAU2] = D * M_l, D * M_m, D * M_t
        J[TAU2, LAM2], J[TAU2, MU2], J[TAU2, TAU2] = D * T_l, D * T_m, D * T_t
        J[H2, LAM2], J[H2, TAU2] = -D * st, -D * lam * ct
        J[V2, LAM2] = D * kV * u2 * st
        J[V2, MU2] = D * kV * 2.0 * mu * S**2 * lam * st
        J[V2, TAU2] = D * kV * u2 * lam * ct
        V_p = kV * 2.0 * mu**2 * S * C * lam * st
        g = {LAM2: (L, L_p), MU2: (M, M_p), TAU2: (T, T_p), H2: (-lam * st, 0.0), V2: (Vg, V_p)}
        phi_a, phi_b, D_a, D_b = free_map_derivatives(s, a, b, phi2)
        for row, (gv, gp) in g.items():
            # f = D(s; a, b) g(phi(s; a, b), y)
            P[row, 0] = D_a * gv + D * gp * phi_a
            P[row, 1] = D_b * gv + D * gp * phi_b
        if self.i_p is not None:
            P[TAU2, self.i_p] = D * T_pr

        # region 3 ------------------------------------------------------------------------
        lam, mu = y[LAM3], y[MU3]
        L, M, der, _, Sx = self._stretch_rhs(lam, mu, -1.0, 0.0, S3, C3, pole)
        (L_l, L_m, _, L_p), (M_l, M_m, _, M_p) = self._stretch_jac(
            lam, mu, -1.0, 0.0, S3, C3, pole, L, M, der, Sx
        )
        J[LAM3, LAM3], J[LAM3, MU3] = -c * L_l, -c * L_m
        J[MU3, LAM3], J[MU3, MU3] = -c * M_l, -c * M_m
        # phi = pi - s c, c = pi - b: d phi / d b = s, and f = -c g  ->  d/db = g - c s g_phi
        P[LAM3, 1] = L - c * s * L_p
        P[MU3, 1] = M - c * s * M_p
        # the parameters are logits: d phi_c / d z = phi_c (pi - phi_c) / pi
        P[:, 0] *= a * (PI - a) / PI
        P[:, 1] *= b * (PI - b) / PI
        return J, P

    def bc(self, ya, yb, params):
        """Boundary and matching conditions, shape (N_STATES + k,)."""
        a, b, p, h_d = self.unpack(params)
        r = [
            ya[TAU1],  # tau(0) = 0 (2.181)
            ya[MU1] - ya[LAM1],  # pole: mu = lam (replaces u(0) = 0, 2.182)
            ya[V1],
            ya[MU3] - ya[LAM3],  # pole phi = pi: mu = lam (replaces u(pi) = 0, 2.184)
            ya[LAM2] - yb[LAM1],  # continuity at phi_c1
            ya[MU2] - yb[MU1],
            ya[TAU2] - yb[TAU1],
            ya[H2] - (h_d + self.rho * (1.0 - np.cos(yb[TAU1]))),  # on the cap surface
            ya[V2] - yb[V1],
            yb[LAM3] - yb[LAM2],  # continuity at phi_c2
            yb[MU3] - yb[MU2],
            yb[TAU2] - PI,  # flat on the support (2.186)
            yb[H2],  # at the support (2.185)
        ]
        if self.pressure == "volume":
            r.append(yb[V2] - 1.0)  # V = V0 (2.156)
        if self.control == "lambda_0":
            r.append(ya[LAM1] - self.lam0)
        return np.array(r)

    def bc_jac(self, ya, yb, params):
        """Jacobians of :meth:`bc` with respect to ya, yb and the parameters."""
        k = self.n_params
        nb = N_STATES + k
        A = np.zeros((nb, N_STATES))
        B = np.zeros((nb, N_STATES))
        P = np.zeros((nb, k))
        A[0, TAU1] = 1.0
        A[1, MU1], A[1, LAM1] = 1.0, -1.0
        A[2, V1] = 1.0
        A[3, MU3], A[3, LAM3] = 1.0, -1.0
        A[4, LAM2], B[4, LAM1] = 1.0, -1.0
        A[5, MU2], B[5, MU1] = 1.0, -1.0
        A[6, TAU2], B[6, TAU1] = 1.0, -1.0
        A[7, H2] = 1.0
        B[7, TAU1] = -self.rho * np.sin(yb[TAU1])
        A[8, V2], B[8, V1] = 1.0, -1.0
        B[9, LAM3], B[9, LAM2] = 1.0, -1.0
        B[10, MU3], B[10, MU2] = 1.0, -1.0
        B[11, TAU2] = 1.0
        B[12, H2] = 1.0
        i = 13
        if self.pressure == "volume":
            B[i, V2] = 1.0
            i += 1
        if self.control == "lambda_0":
            A[i, LAM1] = 1.0
            P[7, self.i_hd] = -1.0
        return A, B, P


def _logit(x):
    return np.log(x / (1.0 - x))


def _expit(z):
    return 1.0 / (1.0 + np.exp(-z))


#: weight of the uniform part of the free-region map z(phi) = logit(phi/pi) + KAPPA phi
KAPPA = 4.0


def _z(phi):
    return np.log(phi / (PI - phi)) + KAPPA * phi


def _dz(phi):
    return 1.0 / phi + 1.0 / (PI - phi) + KAPPA


def _d2z(phi):
    return -1.0 / phi**2 + 1.0 / (PI - phi) ** 2


def free_map(s, a, b):
    """Free-region map: z(phi(s)) = (1 - s) z(a) + s z(b), z(phi) = logit(phi/pi) + KAPPA phi.

    The resolution it gives, dphi/ds = (z(b) - z(a)) / z'(phi), scales like the distance to the
    nearer pole close to a small contact (where the free membrane varies on the scale of the
    contact, logarithmically like the point-load solution) and is nearly uniform in the middle
    (the KAPPA term; a pure logistic map would stretch the middle three-fold).  phi(s) is found
    by safeguarded Newton iterations on z, vectorised over the nodes.  Returns ``(phi, dphi/ds)``.
    """
    s = np.asarray(s, dtype=float)
    za, zb = _z(a), _z(b)
    zt = za + s * (zb - za)
    phi = a + s * (b - a)  # start: the uniform map
    for _ in range(50):
        step = (_z(phi) - zt) / _dz(phi)
        new = phi - step
        # keep inside (a, b): bisect towards the violated end instead of leaving the interval
        new = np.where(new <= a, 0.5 * (phi + a), np.where(new >= b, 0.5 * (phi + b), new))
        done = np.max(np.abs(new - phi)) <= 1e-15 * PI
        phi = new
        if done:
            break
    phi = np.where(s == 0.0, a, np.where(s == 1.0, b, phi))
    D = (zb - za) / _dz(phi)
    return phi, D


def free_map_derivatives(s, a, b, phi):
    """d phi/d a, d phi/d b, d D/d a, d D/d b of :func:`free_map` at the nodes s."""
    za, zb = _z(a), _z(b)
    dzp = _dz(phi)
    phi_a = (1.0 - s) * _dz(a) / dzp
    phi_b = s * _dz(b) / dzp
    D_a = -_dz(a) / dzp - (zb - za) * _d2z(phi) * phi_a / dzp**2
    D_b = _dz(b) / dzp - (zb - za) * _d2z(phi) * phi_b / dzp**2
    return phi_a, phi_b, D_a, D_b


def phi_of(s, a, b, region):
    """Reference angle phi at mapped coordinate s in region 1, 2 or 3."""
    if region == 1:
        return s * a
    if region == 2:
        return free_map(s, a, b)[0]
    return PI - s * (PI - b)
