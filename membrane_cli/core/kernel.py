"""The compiled parts of the solver, loaded with ctypes: what a numpy call's fixed cost made slow.

- ``_rhs.c``: the BVP's right-hand side and its analytic Jacobian (:class:`CompiledRHS`, which
  :meth:`~membrane_cli.core.model.Problem.fun` and ``.jac`` call), the free-region map
  (:func:`free_map`) and the stored energy's quadrature (``CompiledRHS.stored_energy``);
- ``_collocation.c``: solve_bvp's collocation Jacobian as CSC, region by region
  (:func:`collocation_jac`, which :func:`~membrane_cli.core.bvp_swaps.fused_prepare_sys` calls);
- ``_cubic.c``: the solution spline's values and slopes (:func:`cubic`, for
  :class:`~membrane_cli.core.cubic.CubicPieces`).

Each is the numpy code's formulas in the same order (compiled without fused multiply-adds), and
that numpy code stays as the reference and the fallback: the tests hold the two to each other,
to rounding and the spline to the bit (``tests/test_rhs_kernel.py``, ``test_bvp_helpers.py``).

Why: a numpy call costs about 1 us whatever its length, and these functions are dozens to
hundreds of such calls on a solve's 20-300 nodes, so their time went to overhead, not
arithmetic.  On the thesis grid, in one process before this (29.7 s): 41,000 right-hand sides
8.3 s, 5,300 Jacobians 3.1 s; the collocation Jacobians, spline evaluations and energies
another ~6 s.  Measured on a 264-node state of the main case (best of 5 x 500 in one
process): the right-hand side 126 -> 42 us, its Jacobians 345 -> 65 us, the stored energy 314
-> 204 us (its 1,056 quadrature points' sines and logarithms are most of it now), the spline
at 70 points 32 -> 12 us.

The library is built by ``pip install`` (``[[tool.setuptools.ext-modules]]`` in
``pyproject.toml``: plain C and libm, no Python headers, so ctypes loads it and importing it
costs 0.3 ms).  It is optional: without a C compiler the install goes on, and the
numpy code runs with the same results to rounding; :data:`AVAILABLE` says which.
``MEMBRANE_NUMPY_RHS=1`` in the environment makes a process use the numpy code (the
benchmarks' A/B runs in one checkout).  Only the materials of :data:`MATERIAL_IDS` are compiled;
any other material (a subclass too) runs on numpy.
"""

from __future__ import annotations

import ctypes
import importlib.machinery
import os
from pathlib import Path

import numpy as np

from .materials import NeoHookean, Varga

#: the materials the C knows (a subclass, or any other material, runs on numpy)
MATERIAL_IDS = {Varga: 0, NeoHookean: 1}


def _load():
    if os.environ.get("MEMBRANE_NUMPY_RHS", "") not in ("", "0"):
        return None
    here = Path(__file__).resolve().parent
    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = here / f"_compiled{suffix}"
        if path.exists():
            try:
                lib = ctypes.CDLL(str(path))
            except OSError:  # built for another platform: numpy is the fallback
                return None
            p, i, d = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
            lib.membrane_rhs.restype = lib.membrane_free_map.restype = ctypes.c_int
            lib.membrane_rhs.argtypes = [p, p, i, p, p, p, p, p, i, p, p, p, p]
            lib.membrane_free_map.argtypes = [i, p, d, d, p, p, i, p, p, p]
            lib.membrane_collocation.restype = ctypes.c_int
            lib.membrane_collocation.argtypes = [p, p, i, p, p, p, p, p, p, i, p, p, p, p, p]
            lib.membrane_stored_energy.restype = ctypes.c_double
            lib.membrane_stored_energy.argtypes = [p, p, i, p, p, p, i, p, p, p, p, i, p]
            lib.membrane_cubic.restype = ctypes.c_int
            lib.membrane_cubic.argtypes = [i, i, p, p, i, p, i, p]
            lib.membrane_collocation_jac.restype = ctypes.c_long
            lib.membrane_collocation_jac.argtypes = [i, i, i] + [p] * 8 + [
                i, p, ctypes.c_long, p, p, p, p]
            return lib
    return None


_LIB = _load()
AVAILABLE = _LIB is not None


def cubic(c, x, xp, nu):
    """``CubicPieces(c, x)(xp, nu)`` for nu 0 or 1 in C (``_cubic.c``; :mod:`.cubic`'s numpy
    code is the reference): scipy's PPoly values, bit for bit."""
    c = np.ascontiguousarray(c, dtype=float)
    x = np.ascontiguousarray(x, dtype=float)
    pts = np.asarray(xp, dtype=float)
    shape = pts.shape
    pts = np.ascontiguousarray(pts)  # (a 0-d array comes back 1-d: the shape is kept above)
    ncomp = 1 if c.ndim == 2 else c.shape[1]
    out = np.empty((ncomp,) + shape) if c.ndim == 3 else np.empty(shape)
    _LIB.membrane_cubic(ncomp, x.size - 1, x.ctypes.data, c.ctypes.data, pts.size,
                        pts.ctypes.data, nu, out.ctypes.data)
    return out


def free_map(s, a, b, tables):
    """``(phi, dphi/ds)`` of the free-region map on [a, b] at the points s, in C
    (:func:`~membrane_cli.core.model._free_map` is the numpy reference); ``tables``: the
    model's tabulated inverse ``(z, w)`` that starts its Newton iterations."""
    z_table, w_table = tables
    shape = np.shape(s)  # (ascontiguousarray makes a 0-d array 1-d)
    s = np.ascontiguousarray(s, dtype=float)
    phi, D, w = np.empty(shape), np.empty(shape), np.empty(shape)
    _LIB.membrane_free_map(s.size, s.ctypes.data, a, b, z_table.ctypes.data,
                           w_table.ctypes.data, z_table.size, phi.ctypes.data, D.ctypes.data,
                           w.ctypes.data)
    return phi, D


class CompiledRHS:
    """The compiled ``fun`` and ``jac`` of one problem (its configuration packed once)."""

    __slots__ = ("icfg", "dcfg", "n", "k", "wrinkled", "_ptrs", "_tables")

    def __init__(self, problem, material_id: int, tables):
        z_table, w_table = tables
        lay = problem.layout

        def first(rows):
            return -1 if rows is None else rows[0]

        self.n, self.k, self.wrinkled = problem.n_states, problem.n_params, problem.wrinkled
        self.icfg = np.array([
            material_id, int(problem.shank), int(problem.wrinkled), self.n, self.k,
            problem.n_edges, -1 if problem.i_p is None else problem.i_p,
            first(lay.cap), first(lay.shank), first(lay.free), first(lay.zone),
            first(lay.outer), first(lay.base)], dtype=np.intc)
        J0 = getattr(problem.material, "J0", 0.0)
        self.dcfg = np.array([J0, problem.rho, problem.V0, problem.p_fixed], dtype=float)
        self._tables = tables  # held: the pointers below are into them
        self._ptrs = self._pointers()

    def _pointers(self):
        z_table, w_table = self._tables
        return (self.icfg.ctypes.data, self.dcfg.ctypes.data, z_table.ctypes.data,
                w_table.ctypes.data, z_table.size)

    # pickled with its problem (a State's, an IndentResult's): the arrays travel, the addresses
    # into them are taken anew where they land (a copied address would point anywhere)
    def __getstate__(self):
        return self.icfg, self.dcfg, self.n, self.k, self.wrinkled, self._tables

    def __setstate__(self, state):
        self.icfg, self.dcfg, self.n, self.k, self.wrinkled, self._tables = state
        self._ptrs = self._pointers()

    def _check(self, array, shape, params):
        """The C reads exactly these sizes: anything else is refused, not read past its end."""
        if array.shape != shape:
            raise ValueError(f"an array of shape {array.shape}, expected {shape}")
        if params.shape != (self.k,):
            raise ValueError(f"{params.size} parameters, expected {self.k}")

    def _call(self, s, y, params, jac):
        s = np.ascontiguousarray(s, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        params = np.ascontiguousarray(params, dtype=float)
        n, k, m = self.n, self.k, s.size
        self._check(y, (n, m), params)
        f = np.empty((n, m))
        ic, dc, zt, wt, nt = self._ptrs
        if jac:
            J = np.empty((n, n, m))
            P = np.empty((n, k, m))
            scratch = np.empty(3 * m + (2 * n * m if self.wrinkled else 0))
            _LIB.membrane_rhs(ic, dc, m, s.ctypes.data, y.ctypes.data, params.ctypes.data, zt,
                              wt, nt, f.ctypes.data, J.ctypes.data, P.ctypes.data,
                              scratch.ctypes.data)
            return J, P
        scratch = np.empty(3 * m)
        _LIB.membrane_rhs(ic, dc, m, s.ctypes.data, y.ctypes.data, params.ctypes.data, zt, wt,
                          nt, f.ctypes.data, None, None, scratch.ctypes.data)
        return f

    def collocation(self, y, p, x, h):
        """scipy's ``collocation_fun(self.fun, y, p, x, h)`` in one C call: ``(col_res,
        y_middle, f, f_middle)``, the same values (scipy's arithmetic in its order)."""
        y = np.ascontiguousarray(y, dtype=float)
        x = np.ascontiguousarray(x, dtype=float)
        h = np.ascontiguousarray(h, dtype=float)
        p = np.ascontiguousarray(p, dtype=float)
        n, m = self.n, x.size
        self._check(y, (n, m), p)
        if h.shape != (m - 1,):
            raise ValueError(f"{h.size} mesh steps for {m} nodes")
        col_res, y_middle = np.empty((n, m - 1)), np.empty((n, m - 1))
        f, f_middle = np.empty((n, m)), np.empty((n, m - 1))
        scratch = np.empty(4 * m)
        ic, dc, zt, wt, nt = self._ptrs
        _LIB.membrane_collocation(ic, dc, m, x.ctypes.data, h.ctypes.data, y.ctypes.data,
                                  p.ctypes.data, zt, wt, nt, col_res.ctypes.data,
                                  y_middle.ctypes.data, f.ctypes.data, f_middle.ctypes.data,
                                  scratch.ctypes.data)
        return col_res, y_middle, f, f_middle

    def stored_energy(self, x, c, params, gx, gw) -> float:
        """E / (A G) of the solution whose cubic ``c`` (4, n, m - 1) lies on the nodes ``x``,
        by Gauss-Legendre (nodes ``gx``, weights ``gw`` on [0, 1]) on every interval
        (:func:`~membrane_cli.core.measures.stored_energy` is the numpy reference)."""
        x = np.ascontiguousarray(x, dtype=float)
        c = np.ascontiguousarray(c, dtype=float)
        params = np.ascontiguousarray(params, dtype=float)
        self._check(c, (4, self.n, x.size - 1), params)
        ic, dc, zt, wt, nt = self._ptrs
        scratch = np.empty(4 * gx.size * (x.size - 1))
        return _LIB.membrane_stored_energy(ic, dc, x.size, x.ctypes.data, c.ctypes.data,
                                           params.ctypes.data, gx.size, gx.ctypes.data,
                                           gw.ctypes.data, zt, wt, nt, scratch.ctypes.data)

    def fun(self, s, y, params):
        return self._call(s, y, params, False)

    def jac(self, s, y, params):
        return self._call(s, y, params, True)


def compiled_rhs(problem, tables) -> CompiledRHS | None:
    """The compiled right-hand side of ``problem``, None where numpy must serve (no library,
    or a material the C does not know); ``tables``: the free-region map's ``(z, w)`` table."""
    if _LIB is None:
        return None
    material_id = MATERIAL_IDS.get(type(problem.material))
    if material_id is None:
        return None
    return CompiledRHS(problem, material_id, tables)


def collocation_jac(n, m, k, h, df_dy, df_dy_middle, df_dp, df_dp_middle, dbc_dya, dbc_dyb,
                    dbc_dp, blocks):
    """The collocation Jacobian as CSC, region by region, in C (``_collocation.c``):
    :func:`~membrane_cli.core.bvp_swaps.block_global_jac`'s matrix (the numpy reference), the
    same pattern and the values to rounding, with ``blocks`` the (start, stop) row ranges of
    the right-hand side's block-diagonal Jacobian."""
    from scipy.sparse import csc_matrix

    def c(a):
        return np.ascontiguousarray(a, dtype=float)

    df_dy, df_dy_middle, h = c(df_dy), c(df_dy_middle), c(h)
    dbc_dya, dbc_dyb = c(dbc_dya), c(dbc_dyb)
    if k > 0:
        df_dp, df_dp_middle, dbc_dp = c(df_dp), c(df_dp_middle), c(dbc_dp)
        pp = (df_dp.ctypes.data, df_dp_middle.ctypes.data, dbc_dp.ctypes.data)
    else:
        pp = (None, None, None)
    blk = np.array(blocks, dtype=np.intc).ravel()
    qmax = max(b - a for a, b in blocks)
    N = n * m + k
    nnz_max = 2 * qmax * n * m + 2 * n * (n + k) + k * N
    data = np.empty(nnz_max)
    indices = np.empty(nnz_max, dtype=np.intc)
    indptr = np.empty(N + 1, dtype=np.intc)
    scratch = np.empty(max(1, (m - 1) * n * k))
    nz = _LIB.membrane_collocation_jac(
        n, m, k, h.ctypes.data, df_dy.ctypes.data, df_dy_middle.ctypes.data, pp[0], pp[1],
        dbc_dya.ctypes.data, dbc_dyb.ctypes.data, pp[2], len(blocks), blk.ctypes.data, nnz_max,
        data.ctypes.data, indices.ctypes.data, indptr.ctypes.data, scratch.ctypes.data)
    if nz < 0:  # cannot happen with the bound above; a clear error rather than a short matrix
        raise RuntimeError("collocation Jacobian: more entries than its bound")
    return csc_matrix((data[:nz], indices[:nz], indptr), shape=(N, N))
