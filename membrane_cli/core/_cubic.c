/* Piecewise cubics evaluated as scipy's PPoly evaluates them, in C: membrane_cli/core/cubic.py's
 * CubicPieces.__call__ (the numpy code is the reference; tests/test_cubic.py holds both to
 * scipy's PPoly bit for bit).  The same interval rule (x[i] <= xp < x[i+1], the first and last
 * intervals beyond the ends) and the same sums in the same order.  Why compiled: solve_bvp's
 * residual estimate and the measures evaluate the solution spline ~12 times per solve, and the
 * numpy version's dozen calls cost ~25 us each time on any number of points.
 *
 * c: (4, ncomp, nint) in C order (the cubic, quadratic, linear and constant coefficients),
 * x: the nint + 1 nodes, xp: np points; out: (ncomp, np).  nu: 0 the values, 1 the slopes. */
#include <stddef.h>

int membrane_cubic(int ncomp, int nint, const double *x, const double *c, int np,
                   const double *xp, int nu, double *out) {
    size_t plane = (size_t)ncomp * nint;
    for (int j = 0; j < np; j++) {
        double v = xp[j];
        /* searchsorted(x, v, side="right") - 1, clipped to [0, nint - 1] */
        int lo = 0, hi = nint + 1; /* the count of nodes <= v lies in [lo, hi] */
        while (lo < hi) {
            int mid = (lo + hi) / 2;
            if (x[mid] <= v)
                lo = mid + 1;
            else
                hi = mid;
        }
        int i = lo - 1;
        if (i < 0)
            i = 0;
        if (i > nint - 1)
            i = nint - 1;
        double s = v - x[i];
        for (int r = 0; r < ncomp; r++) {
            size_t at = (size_t)r * nint + i;
            double c0 = c[at], c1 = c[plane + at], c2 = c[2 * plane + at], c3 = c[3 * plane + at];
            if (nu == 0) {
                double z2 = s * s;
                out[(size_t)r * np + j] = c3 + c2 * s + c1 * z2 + c0 * (z2 * s);
            } else {
                out[(size_t)r * np + j] = c2 + (c1 * s) * 2.0 + (c0 * (s * s)) * 3.0;
            }
        }
    }
    return 0;
}
