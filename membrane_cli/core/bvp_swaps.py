"""scipy's ``solve_bvp`` with some of its helpers swapped, for the core's solves, for faster
equivalents: the same Newton steps and meshes, to rounding.

The helpers are module globals of ``scipy.integrate._bvp``, looked up when solve_bvp calls them;
:func:`solve_bvp_swapped` puts them in place for one call and back when it returns (or raises),
so a solve_bvp the user calls is scipy's own.  A scipy release without one of them, or with
another signature, gets the plain solve_bvp (``tests/test_bvp_helpers.py``).

- ``csc_matrix`` (how construct_global_jac makes the collocation Jacobian CSC) by
  :func:`structural_csc`, which drops its stored zeros first.  solve_bvp stores every n x n
  block whole, but the problem's regions are separate ODE systems on one mesh (coupled only
  through the boundary conditions and the parameters), so most stored entries are exact zeros,
  and SuperLU orders and factorises them all.  The matrix is the same, so are Newton's steps up
  to the rounding of another pivot order.  Measured (J0 50, rho 0.05, r0 1.001, constant
  pressure, a wrinkled state on 590 nodes, 11,786 unknowns): 554,000 stored entries, 108,000
  nonzero; one LU 33 -> 7 ms.  The core's solves (analytic Jacobians) now get that matrix from
  :func:`direct_global_jac` below; this swap serves scipy's own prepare_sys, where a Jacobian
  is estimated by differences.
- ``stacked_matmul`` (the n x n products at every node in the Jacobian) by ``np.matmul``: scipy
  takes an einsum for n <= 50, 6.4 ms for 590 nodes of n = 20 against matmul's 0.8 ms (equal to
  4e-15).
- ``collocation_fun`` by :func:`remembered_collocation`: solve_bvp evaluates the collocation
  residuals at Newton's last iterate again right after its Newton has done so (two right-hand
  sides per solve_bvp round, the same arrays); the last evaluation is handed back instead.
  Where the problem's right-hand side is compiled, the residuals are its one C call
  (:meth:`~membrane_cli.core.kernel.CompiledRHS.collocation`, scipy's arithmetic).
- ``prepare_sys`` by :func:`fused_prepare_sys`: the Jacobian of the right-hand side at the nodes
  and at the interval midpoints in one call on both point sets, where scipy makes two calls,
  and the collocation Jacobian put together by :func:`direct_global_jac`: scipy's blocks by
  scipy's arithmetic, straight into the CSC arrays structural_csc makes of scipy's COO (the
  same arrays; no COO index arrays to make, no COO to filter and sort).  Measured on 1,312
  Jacobians of three thesis-grid units (best of 5 in one process): 0.28 -> 0.16 ms each for
  the 757 of up to 40 nodes, 2.5 -> 1.3 ms for the 509 of more than 100; the blocks' own
  arithmetic is 0.09 and 0.57 ms of that.  On meshes of BLOCK_MIN_NODES or more the core's
  solves get it region by region (:func:`block_global_jac`: the regions' right-hand-side
  Jacobians are separate blocks, so are the collocation blocks): measured on the thesis grid's
  5,295 Jacobians, each call timed both ways on the same arguments in one process, 4.30 ->
  3.15 s.
- ``splu`` by :func:`natural_splu`: SuperLU in the matrix's own column order, not COLAMD's
  (the collocation matrix is nearly block-bidiagonal already: as little fill, no ordering).
- ``estimate_rms_residuals`` by :func:`fused_rms_residuals`: the right-hand side at the two
  Lobatto points of every interval in one call, where scipy makes two.
- ``create_spline`` by :func:`cubic_spline`: the solution's piecewise cubic as
  :class:`~.cubic.CubicPieces`, which evaluates ``sol(x)`` and ``sol(x, 1)`` as scipy's PPoly
  does, to the bit, without importing ``scipy.interpolate`` (0.03 s of each command that solves) or
  building and checking a PPoly at each of a solve's iterations.  ``State.sol`` is then a
  CubicPieces; ``to_ppoly()`` gives scipy's object.

The last three need a right-hand side and Jacobian evaluated point by point (a column of the
result depends on its own s and y only), which :class:`~membrane_cli.core.model.Problem`'s are:
each region's equations are pointwise in s (tests/test_bvp_helpers.py checks the fused calls
column for column).  Per call the model costs mostly its fixed overhead (the main case's
three-region state on 35 nodes: the right-hand side 138 us, on twice the points 145 us; the
Jacobian 436 and 450 us), so one call on both point sets costs little more than one of them.
"""

from __future__ import annotations

import inspect

import numpy as np
from scipy.integrate import _bvp as _scipy_bvp  # private: the helpers swapped are its globals
from scipy.integrate import solve_bvp
from scipy.sparse import coo_matrix, csc_matrix
from scipy.sparse.linalg import splu

from . import kernel
from .cubic import CubicPieces, hermite  # noqa: F401 - CubicPieces: what State.sol is


def direct_global_jac(n, m, k, h, df_dy, df_dy_middle, df_dp, df_dp_middle, dbc_dya, dbc_dyb,
                      dbc_dp):
    """scipy's ``construct_global_jac`` (its blocks, by its arithmetic) put straight into CSC
    without the stored zeros: the matrix :func:`structural_csc` makes of scipy's COO, array for
    array, without building the COO, filtering it and sorting it into columns.

    Column ``i n + c`` (component c of node i) holds, by increasing row, the off-diagonal block
    of the collocation residuals i - 1, the diagonal block of residuals i, and at i = 0 and
    i = m - 1 the boundary conditions; a parameter's column holds every row.  The arguments are
    construct_global_jac's but for its COO indices ``i_jac``, ``j_jac``, which are not needed.
    """
    df_dy = np.transpose(df_dy, (2, 0, 1))
    df_dy_middle = np.transpose(df_dy_middle, (2, 0, 1))
    h = h[:, np.newaxis, np.newaxis]
    dtype = df_dy.dtype
    # the blocks as scipy computes them (construct_global_jac, scipy 1.17), bit for bit
    dPhi_dy_0 = np.empty((m - 1, n, n), dtype=dtype)
    dPhi_dy_0[:] = -np.identity(n)
    dPhi_dy_0 -= h / 6 * (df_dy[:-1] + 2 * df_dy_middle)
    dPhi_dy_0 -= h**2 / 12 * np.matmul(df_dy_middle, df_dy[:-1])
    dPhi_dy_1 = np.empty((m - 1, n, n), dtype=dtype)
    dPhi_dy_1[:] = np.identity(n)
    dPhi_dy_1 -= h / 6 * (df_dy[1:] + 2 * df_dy_middle)
    dPhi_dy_1 += h**2 / 12 * np.matmul(df_dy_middle, df_dy[1:])
    # the y columns: V[i, c, slot], slots [residuals i - 1 | residuals i | boundary conditions]
    V = np.zeros((m, n, 3 * n + k), dtype=dtype)
    V[1:, :, :n] = dPhi_dy_1.transpose(0, 2, 1)
    V[:-1, :, n:2 * n] = dPhi_dy_0.transpose(0, 2, 1)
    V[0, :, 2 * n:] = dbc_dya.T
    V[-1, :, 2 * n:] = dbc_dyb.T
    keep = V != 0.0
    data, rows, counts = [V[keep]], [_slot_rows(n, m, k)[keep]], [keep.sum(axis=2).ravel()]
    dPhi_dp = None
    if k > 0:
        df_dp = np.transpose(df_dp, (2, 0, 1))
        df_dp_middle = np.transpose(df_dp_middle, (2, 0, 1))
        df_dp_middle += 0.125 * h * np.matmul(df_dy_middle, df_dp[:-1] - df_dp[1:])
        dPhi_dp = -h / 6 * (df_dp[:-1] + df_dp[1:] + 4 * df_dp_middle)
    return _csc(n, m, k, data, rows, counts, dPhi_dp, dbc_dp)


def _csc(n, m, k, data, rows, counts, dPhi_dp, dbc_dp):
    """The collocation Jacobian as CSC from its y columns (their stored values ``data`` and
    rows ``rows`` in column order, ``counts`` entries per column) and its k parameter columns
    (the collocation residuals' ``dPhi_dp``, shape (m - 1, n, k), then the boundary
    conditions' ``dbc_dp``), their zeros left out."""
    N = n * m + k
    if k > 0:
        P = np.concatenate((dPhi_dp.reshape((m - 1) * n, k), dbc_dp), axis=0).T  # (k, N)
        keep = P != 0.0
        data.append(P[keep])
        rows.append(np.broadcast_to(np.arange(N, dtype=np.int32), P.shape)[keep])
        counts.append(keep.sum(axis=1))
    indptr = np.zeros(N + 1, dtype=np.int32)
    np.cumsum(np.concatenate(counts), out=indptr[1:])
    return csc_matrix((np.concatenate(data), np.concatenate(rows), indptr), shape=(N, N))


def block_global_jac(n, m, k, h, df_dy, df_dy_middle, df_dp, df_dp_middle, dbc_dya, dbc_dyb,
                     dbc_dp, blocks):
    """:func:`direct_global_jac` for a right-hand side whose Jacobian is block-diagonal, the
    blocks the row ranges ``blocks`` ((start, stop) pairs, in order, covering 0..n): the
    problem's regions, separate ODE systems on one mesh (coupled only through the boundary
    conditions and the parameters).  The blocks of the collocation Jacobian are then
    block-diagonal too, and they are computed region by region, by scipy's arithmetic on each
    region's (q, q) blocks, where scipy's covers all n x n (the entries between regions are
    exact zeros, never stored).  The same matrix, the matrix products' entries to rounding (a
    dot product of the region's q terms, not of all n with zeros among them).

    Each column ``i n + c`` holds at most the q rows of its region in residuals i - 1 and i
    (and the boundary conditions at i = 0, m - 1): ``V[i, c]`` has 2 q_max slots, where
    direct_global_jac's has 3 n + k, so there is that much less to filter for zeros.  Measured
    on 106 Jacobians sampled from three thesis-grid units (n 11-24, m 13-400, best of 5 in one
    process): the same CSC arrays, bit for bit, in 0.75 ms on average against 1.07 ms, with
    the small meshes left to direct_global_jac (:data:`BLOCK_MIN_NODES`).
    """
    qmax = max(b - a for a, b in blocks)
    hm = h[:, np.newaxis, np.newaxis]
    dtype = df_dy.dtype
    V = np.zeros((m, n, 2 * qmax), dtype=dtype)
    dp_middle = None
    if k > 0:
        df_dp = np.transpose(df_dp, (2, 0, 1))
        dp_middle = np.transpose(df_dp_middle, (2, 0, 1)).copy()
        dp_diff = df_dp[:-1] - df_dp[1:]
    for a, b in blocks:
        q = b - a
        J = np.transpose(df_dy[a:b, a:b], (2, 0, 1))
        Jm = np.transpose(df_dy_middle[a:b, a:b], (2, 0, 1))
        # the blocks as scipy computes them (construct_global_jac, scipy 1.17), on the region
        d0 = np.empty((m - 1, q, q), dtype=dtype)
        d0[:] = -np.identity(q)
        d0 -= hm / 6 * (J[:-1] + 2 * Jm)
        d0 -= hm**2 / 12 * np.matmul(Jm, J[:-1])
        d1 = np.empty((m - 1, q, q), dtype=dtype)
        d1[:] = np.identity(q)
        d1 -= hm / 6 * (J[1:] + 2 * Jm)
        d1 += hm**2 / 12 * np.matmul(Jm, J[1:])
        V[1:, a:b, :q] = d1.transpose(0, 2, 1)
        V[:-1, a:b, qmax:qmax + q] = d0.transpose(0, 2, 1)
        if k > 0:
            dp_middle[:, a:b] += 0.125 * hm * np.matmul(Jm, dp_diff[:, a:b])
    rows_first, rows_mid, rows_last = _block_rows(n, m, k, blocks)
    first = np.concatenate((V[0], dbc_dya.T), axis=1)
    last = np.concatenate((V[-1], dbc_dyb.T), axis=1)
    data, rows, counts = [], [], []
    for vals, idx in ((first, rows_first), (V[1:-1], rows_mid), (last, rows_last)):
        keep = vals != 0.0
        data.append(vals[keep])
        rows.append(idx[keep])
        counts.append(keep.sum(axis=-1).ravel())
    dPhi_dp = -hm / 6 * (df_dp[:-1] + df_dp[1:] + 4 * dp_middle) if k > 0 else None
    return _csc(n, m, k, data, rows, counts, dPhi_dp, dbc_dp)


_BLOCK_ROWS: dict = {}


def _block_rows(n, m, k, blocks):
    """The row of every slot of :func:`block_global_jac`'s columns: of node 0 (its V slots and
    the boundary conditions), of nodes 1..m-2, of node m - 1; one set per layout and mesh size,
    a few kept.  Slot j < q_max of column (i, c) is row a + j of residuals i - 1, slot q_max + j
    row a + j of residuals i (a: the first row of c's region); slots past the region's q hold
    zeros and are never kept."""
    key = (n, m, k, blocks)
    out = _BLOCK_ROWS.get(key)
    if out is None:
        if len(_BLOCK_ROWS) > 32:
            _BLOCK_ROWS.clear()
        qmax = max(b - a for a, b in blocks)
        start = np.empty(n, dtype=np.int32)
        for a, b in blocks:
            start[a:b] = a
        j = np.arange(2 * qmax, dtype=np.int32)
        within = start[:, None] + np.where(j < qmax, j, j - qmax)[None, :]  # (n, 2 qmax)
        node = np.arange(m, dtype=np.int32)[:, None, None]
        rows = (node - 1 + (j >= qmax)[None, None, :]) * n + within[None]
        bc = np.broadcast_to((m - 1) * n + np.arange(n + k, dtype=np.int32), (n, n + k))
        out = _BLOCK_ROWS[key] = (np.concatenate((rows[0], bc), axis=1), rows[1:-1].copy(),
                                  np.concatenate((rows[-1], bc), axis=1))
    return out


_SLOT_ROWS: dict = {}


def _slot_rows(n, m, k):
    """The row of every slot of :func:`direct_global_jac`'s ``V`` (slots outside the matrix
    hold zeros and are never kept); one array per mesh size, a few kept."""
    key = (n, m, k)
    rows = _SLOT_ROWS.get(key)
    if rows is None:
        if len(_SLOT_ROWS) > 32:
            _SLOT_ROWS.clear()
        node = np.arange(m, dtype=np.int32)[:, None, None]
        r = np.arange(3 * n + k, dtype=np.int32)[None, None, :]
        rows = np.where(r < n, (node - 1) * n + r, np.where(r < 2 * n, node * n + r - n,
                                                             (m - 1) * n + r - 2 * n))
        rows = _SLOT_ROWS[key] = np.broadcast_to(rows, (m, n, 3 * n + k)).astype(np.int32)
    return rows


def natural_splu(J):
    """SuperLU of the collocation Jacobian in its own column order, where scipy's splu first
    orders the columns by COLAMD.  The matrix is nearly block-bidiagonal already (one block
    row per mesh interval, the boundary conditions last), so the natural order fills in about
    as much (measured over the 721 LUs of the thesis grid's J0 15, rho 0.2: 20,900 against
    19,700 entries of L and U) without the ordering's cost: factor 1.63 -> 0.76 s, solve 0.20
    -> 0.11 s.  Threshold partial pivoting is SuperLU's default either way."""
    return splu(J, permc_spec="NATURAL")


def structural_csc(J):
    """The collocation Jacobian as CSC without its stored zeros."""
    if isinstance(J, coo_matrix):
        keep = J.data != 0.0
        J = coo_matrix((J.data[keep], (J.row[keep], J.col[keep])), shape=J.shape)
    return csc_matrix(J)


class _LastCollocation:
    """The last collocation evaluation, handed back once when asked again for the same arrays.

    solve_newton's last trial evaluates ``collocation_fun(fun, y_new, p_new, x, h)`` and returns
    those very ``y_new``, ``p_new`` objects; solve_bvp then evaluates them again.  The inputs
    are held (so their ids cannot be reused) and compared by identity: the same objects, not
    equal copies, and nothing writes into them between the two calls.
    """

    def __init__(self):
        self.key = None
        self.value = None

    def __call__(self, fun, y, p, x, h):
        key = self.key
        if key is not None and key[0] is fun and key[1] is y and key[2] is p and key[3] is x \
                and key[4] is h:
            value, self.key, self.value = self.value, None, None
            return value
        compiled = _COLLOCATION[0]
        if compiled is not None:  # fun is this solve's problem's: its residuals in one C call
            value = compiled.collocation(y, p, x, h)
        else:
            value = _ORIGINAL["collocation_fun"](fun, y, p, x, h)
        self.key, self.value = (fun, y, p, x, h), value
        return value


def remembered_collocation(fun, y, p, x, h):
    """scipy's ``collocation_fun``, but an evaluation repeated at once is not redone."""
    return _LAST(fun, y, p, x, h)


def fused_prepare_sys(n, m, k, fun, bc, fun_jac, bc_jac, x, h):
    """scipy's ``prepare_sys`` with the right-hand side's Jacobian at the nodes and at the
    midpoints in one call (scipy's own where a Jacobian is estimated by differences)."""
    if fun_jac is None or bc_jac is None:
        return _ORIGINAL["prepare_sys"](n, m, k, fun, bc, fun_jac, bc_jac, x, h)
    both = np.concatenate((x, x[:-1] + 0.5 * h))
    blocks = _BLOCKS[0]

    def col_fun(y, p):
        return _scipy_bvp.collocation_fun(fun, y, p, x, h)

    def sys_jac(y, p, y_middle, f, f_middle, bc0):
        df_dy, df_dp = fun_jac(both, np.concatenate((y, y_middle), axis=1), p)
        dp_nodes = dp_middle = None
        if df_dp is not None:
            dp_nodes, dp_middle = df_dp[:, :, :m], df_dp[:, :, m:]
        dbc_dya, dbc_dyb, dbc_dp = bc_jac(y[:, 0], y[:, -1], p)
        if blocks is not None and kernel.AVAILABLE:
            return kernel.collocation_jac(n, m, k, h, df_dy[:, :, :m], df_dy[:, :, m:],
                                          dp_nodes, dp_middle, dbc_dya, dbc_dyb, dbc_dp, blocks)
        if blocks is not None and m >= BLOCK_MIN_NODES:
            return block_global_jac(n, m, k, h, df_dy[:, :, :m], df_dy[:, :, m:], dp_nodes,
                                    dp_middle, dbc_dya, dbc_dyb, dbc_dp, blocks)
        return direct_global_jac(n, m, k, h, df_dy[:, :, :m], df_dy[:, :, m:], dp_nodes, dp_middle,
                                 dbc_dya, dbc_dyb, dbc_dp)

    return col_fun, sys_jac


def fused_rms_residuals(fun, sol, x, h, p, r_middle, f_middle):
    """scipy's ``estimate_rms_residuals`` (5-point Lobatto quadrature of the squared relative
    residuals), with the right-hand side at both inner Lobatto points in one call."""
    x_middle = x[:-1] + 0.5 * h
    s = 0.5 * h * (3 / 7) ** 0.5
    m1 = x_middle.size
    pts = np.concatenate((x_middle + s, x_middle - s))
    y12, y12_prime = sol(pts), sol(pts, 1)
    f12 = fun(pts, y12, p)
    r12 = (y12_prime - f12) / (1 + np.abs(f12))
    r_middle /= 1 + np.abs(f_middle)
    r12 = np.sum(np.real(r12 * np.conj(r12)), axis=0)
    r1, r2 = r12[:m1], r12[m1:]
    r_middle = np.sum(np.real(r_middle * np.conj(r_middle)), axis=0)
    return (0.5 * (32 / 45 * r_middle + 49 / 90 * (r1 + r2))) ** 0.5


def cubic_spline(y, yp, x, h):
    """scipy's ``create_spline`` (its coefficients, the same arithmetic) as :class:`CubicPieces`:
    no ``scipy.interpolate`` to import (0.03 s of each command) and no PPoly to build and check
    for each of a solve's few evaluations."""
    return hermite(x, y, yp, h)


#: scipy.integrate._bvp's helpers -> their faster equivalents (module docstring)
SWAPS = {"csc_matrix": structural_csc, "stacked_matmul": np.matmul,
         "collocation_fun": remembered_collocation, "prepare_sys": fused_prepare_sys,
         "estimate_rms_residuals": fused_rms_residuals, "create_spline": cubic_spline,
         "splu": natural_splu}
#: the parameters scipy's helpers must have for the swapped ones to stand in for them
_SIGNATURES = {"collocation_fun": ["fun", "y", "p", "x", "h"], "create_spline": ["y", "yp", "x", "h"],
               "prepare_sys": ["n", "m", "k", "fun", "bc", "fun_jac", "bc_jac", "x", "h"],
               "estimate_rms_residuals": ["fun", "sol", "x", "h", "p", "r_middle", "f_middle"]}
_ORIGINAL = {name: getattr(_scipy_bvp, name, None) for name in SWAPS}
_LAST = _LastCollocation()
#: the row blocks of the right-hand side's Jacobian for the solve under way (solve_bvp_swapped's
#: ``blocks``), or None: prepare_sys is called inside solve_bvp, which does not pass them on
_BLOCKS: list = [None]
#: the compiled right-hand side of the solve under way (solve_bvp_swapped's ``collocation``),
#: whose collocation residuals replace scipy's collocation_fun of the same function, or None
_COLLOCATION: list = [None]
#: meshes from this many nodes get their collocation Jacobian region by region
#: (:func:`block_global_jac`).  Repeated on the same arguments (106 Jacobians of three
#: thesis-grid units, best of 5), the per-region loop costs more than it saves on small meshes
#: (0.29-0.46 ms against 0.19-0.34 ms at 13-21 nodes) and wins from ~60 nodes on (1.5 -> 1.2 ms
#: at 283 nodes of n = 11, 3.7 -> 1.8 ms at 160 nodes of the wrinkled four-region problem,
#: n = 24).  On the thesis grid's own 5,295 calls, each timed both ways in the run, any
#: threshold from 0 to 100 nodes gives 3.13-3.17 s (4.30 s without the blocks)
BLOCK_MIN_NODES = 60


def _scipy_has_the_helpers() -> bool:
    for name in SWAPS:
        if _ORIGINAL[name] is None:
            return False
    for name, params in _SIGNATURES.items():
        try:
            if list(inspect.signature(_ORIGINAL[name]).parameters) != params:
                return False
        except (TypeError, ValueError):
            return False
    return hasattr(_scipy_bvp, "compute_jac_indices") and hasattr(_scipy_bvp, "construct_global_jac")


_USABLE = _scipy_has_the_helpers()


def solve_bvp_swapped(*args, blocks: tuple | None = None, collocation=None, **kw):
    """scipy's solve_bvp with the helpers of :data:`SWAPS` swapped in for this call.

    ``blocks``: where the right-hand side's Jacobian is block-diagonal, its blocks' row ranges
    ((start, stop) pairs in order, covering every row): the collocation Jacobian is then put
    together region by region on larger meshes (:func:`block_global_jac`).  An entry of
    ``fun_jac`` outside them would be dropped, so they must be the problem's own
    (:attr:`~membrane_cli.core.model.Layout.blocks`).

    ``collocation``: the compiled right-hand side (:class:`~membrane_cli.core.kernel.CompiledRHS`)
    of the function solved, whose ``collocation`` gives scipy's collocation residuals in one C
    call; it must compute the same function as the ``fun`` passed (the problem's own)."""
    if not _USABLE or any(not hasattr(_scipy_bvp, name) for name in SWAPS):
        return solve_bvp(*args, **kw)
    saved = {name: getattr(_scipy_bvp, name) for name in SWAPS}
    for name, fast in SWAPS.items():
        setattr(_scipy_bvp, name, fast)
    _BLOCKS[0], _COLLOCATION[0] = blocks, collocation
    try:
        return solve_bvp(*args, **kw)
    finally:
        _BLOCKS[0] = _COLLOCATION[0] = None
        _LAST.key = _LAST.value = None  # hold no arrays of this solve
        for name, orig in saved.items():
            setattr(_scipy_bvp, name, orig)
