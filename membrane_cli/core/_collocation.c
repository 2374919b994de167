/* The collocation Jacobian of scipy's solve_bvp straight into CSC, region by region, in C.
 *
 * This is membrane_cli/core/bvp_swaps.py's block_global_jac (scipy 1.17's construct_global_jac
 * arithmetic on each region's q x q blocks; the numpy code is the reference, and the tests hold
 * the two to each other: tests/test_bvp_helpers.py): the same CSC pattern (every exact zero left
 * out), the values to rounding.  Why compiled: the numpy code builds a dozen (m, q, q) arrays per
 * region and filters them for zeros, 1-1.5 ms on the 250-320 nodes of a curve's solve, more than
 * the right-hand side's Jacobian it is made from.
 *
 * Layout of the arguments (C order): df_dy (n, n, m), df_dy_middle (n, n, m - 1), df_dp (n, k, m),
 * df_dp_middle (n, k, m - 1), dbc_dya and dbc_dyb (n + k, n), dbc_dp (n + k, k), h (m - 1);
 * blocks: nb (start, stop) row pairs covering 0..n in order.
 *
 * Columns of the matrix (N = n m + k): column i n + c (component c of node i, in region [a, b))
 * holds rows (i - 1) n + a..b of the residuals of interval i - 1 (d1: d Phi_{i-1} / d y_i), rows
 * i n + a..b of interval i (d0: d Phi_i / d y_i), and at i = 0, m - 1 the n + k boundary rows
 * (m - 1) n + j; the k parameter columns hold every row.
 */
#include <stddef.h>

/* d0 or d1 block entry (r, c) of interval i within region [a, b): scipy's
 *   d0 = -I - h/6 (J_i + 2 Jm_i) - h^2/12 Jm_i J_i,  d1 = I - h/6 (J_i+1 + 2 Jm_i) + h^2/12 Jm_i J_i+1 */
static double block(const double *dfy, const double *dfym, int n, int m, int a, int b, int i,
                    int node, int r, int c, double h, int one) {
    double mm = 0.0;
    for (int t = a; t < b; t++)
        mm += dfym[((size_t)r * n + t) * (m - 1) + i] * dfy[((size_t)t * n + c) * m + node];
    double v = (r == c) ? (one ? 1.0 : -1.0) : 0.0;
    v -= h / 6 * (dfy[((size_t)r * n + c) * m + node] + 2 * dfym[((size_t)r * n + c) * (m - 1) + i]);
    if (one)
        v += h * h / 12 * mm;
    else
        v -= h * h / 12 * mm;
    return v;
}

/* The CSC arrays: data and indices hold at most nnz_max entries; returns the number stored, or
 * -1 if nnz_max is too small.  scratch: (m - 1) n k doubles (the parameters' midpoint terms). */
long membrane_collocation_jac(int n, int m, int k, const double *h, const double *dfy,
                              const double *dfym, const double *dfp, const double *dfpm,
                              const double *dbca, const double *dbcb, const double *dbcp,
                              int nb, const int *blocks, long nnz_max, double *data, int *indices,
                              int *indptr, double *scratch) {
    long nz = 0;
    int nbc = n + k;
    int col = 0;
    indptr[0] = 0;
#define PUT(row, val)                     \
    do {                                  \
        double v_ = (val);                \
        if (v_ != 0.0) {                  \
            if (nz >= nnz_max)            \
                return -1;                \
            data[nz] = v_;                \
            indices[nz] = (row);          \
            nz++;                         \
        }                                 \
    } while (0)
    for (int node = 0; node < m; node++) {
        for (int g = 0; g < nb; g++) {
            int a = blocks[2 * g], b = blocks[2 * g + 1];
            for (int c = a; c < b; c++) {
                if (node > 0) { /* interval node - 1, its d1 block */
                    int i = node - 1;
                    for (int r = a; r < b; r++)
                        PUT(i * n + r, block(dfy, dfym, n, m, a, b, i, node, r, c, h[i], 1));
                }
                if (node < m - 1) { /* interval node, its d0 block */
                    int i = node;
                    for (int r = a; r < b; r++)
                        PUT(i * n + r, block(dfy, dfym, n, m, a, b, i, node, r, c, h[i], 0));
                }
                if (node == 0)
                    for (int j = 0; j < nbc; j++)
                        PUT((m - 1) * n + j, dbca[(size_t)j * n + c]);
                if (node == m - 1)
                    for (int j = 0; j < nbc; j++)
                        PUT((m - 1) * n + j, dbcb[(size_t)j * n + c]);
                indptr[++col] = (int)nz;
            }
        }
    }
    if (k > 0) {
        /* scipy: dp_middle = df_dp_middle + h/8 Jm (df_dp_i - df_dp_i+1) (region by region),
         * dPhi_dp = -h/6 (df_dp_i + df_dp_i+1 + 4 dp_middle) */
        for (int g = 0; g < nb; g++) {
            int a = blocks[2 * g], b = blocks[2 * g + 1];
            for (int i = 0; i < m - 1; i++)
                for (int r = a; r < b; r++)
                    for (int c = 0; c < k; c++) {
                        double mm = 0.0;
                        for (int t = a; t < b; t++)
                            mm += dfym[((size_t)r * n + t) * (m - 1) + i] *
                                  (dfp[((size_t)t * k + c) * m + i] - dfp[((size_t)t * k + c) * m + i + 1]);
                        scratch[((size_t)i * n + r) * k + c] =
                            dfpm[((size_t)r * k + c) * (m - 1) + i] + 0.125 * h[i] * mm;
                    }
        }
        for (int c = 0; c < k; c++) {
            for (int i = 0; i < m - 1; i++)
                for (int r = 0; r < n; r++) {
                    double v = -h[i] / 6 * (dfp[((size_t)r * k + c) * m + i] +
                                            dfp[((size_t)r * k + c) * m + i + 1] +
                                            4 * scratch[((size_t)i * n + r) * k + c]);
                    PUT(i * n + r, v);
                }
            for (int j = 0; j < nbc; j++)
                PUT((m - 1) * n + j, dbcp[(size_t)j * k + c]);
            indptr[++col] = (int)nz;
        }
    }
#undef PUT
    return nz;
}
