"""The faster helpers swapped into scipy's solve_bvp for the core's solves (core/bvp.py).

They must give the same matrix and products, be in place during the core's solves only, and
leave the solve what it is: the same mesh and solution as scipy's own solve_bvp.
"""

import numpy as np
import pytest
from scipy.integrate import _bvp as scipy_bvp
from scipy.integrate import solve_bvp
from scipy.sparse import coo_matrix, csc_matrix

from membrane_cli.core import bvp


def _mathieu():
    """scipy's documented eigenvalue example: y'' + (k - 2 q cos 2x) y = 0, k unknown."""
    q = 5.0

    def fun(x, y, p):
        return np.vstack((y[1], -(p[0] - 2 * q * np.cos(2 * x)) * y[0]))

    def bc(ya, yb, p):
        return np.array([ya[1], yb[1], ya[0] - 1])

    x = np.linspace(0, np.pi, 5)
    y = np.zeros((2, x.size))
    y[0, 1], y[0, 3] = 1, -1
    return fun, bc, x, y, np.array([6.0])


def test_structural_csc_is_the_same_matrix_without_its_stored_zeros():
    rng = np.random.default_rng(1)
    n = 30
    dense = rng.normal(size=(n, n)) * (rng.random((n, n)) < 0.2)
    dense[-1, :] = 0.0  # the last row and column stored, but zero: the shape must survive
    dense[:, -1] = 0.0
    dense[-1, -1] = 0.0
    rows, cols = np.indices((n, n))
    full = coo_matrix((dense.ravel(), (rows.ravel(), cols.ravel())))  # every entry stored
    # a duplicate entry, summed as construct_global_jac's COO is
    dup = coo_matrix((np.r_[full.data, 2.5], (np.r_[full.row, 3], np.r_[full.col, 4])))
    for m, want in ((full, dense), (dup, dense + np.where(np.indices((n, n))[0] == 3, 1, 0)
                                    * np.where(np.indices((n, n))[1] == 4, 2.5, 0))):
        got = bvp._structural_csc(m)
        assert got.shape == (n, n)
        assert got.format == "csc"
        np.testing.assert_array_equal(got.toarray(), want)
        assert got.nnz == np.count_nonzero(want)
        assert csc_matrix(m).nnz > got.nnz  # scipy's keeps the zeros


def test_stacked_matmul_swap_equals_scipys():
    rng = np.random.default_rng(2)
    a, b, c = rng.normal(size=(50, 20, 20)), rng.normal(size=(50, 20, 20)), rng.normal(size=(50, 20, 3))
    for u, v in ((a, b), (a, c)):
        np.testing.assert_allclose(bvp._SWAPS["stacked_matmul"](u, v),
                                   scipy_bvp.stacked_matmul(u, v), rtol=0, atol=1e-12)


def test_the_swaps_are_in_place_during_the_solve_only():
    fun, bc, x, y, p = _mathieu()
    seen = []

    def watched(x, y, p):
        seen.append(scipy_bvp.csc_matrix is bvp._structural_csc
                    and scipy_bvp.stacked_matmul is np.matmul)
        return fun(x, y, p)

    before = (scipy_bvp.csc_matrix, scipy_bvp.stacked_matmul)
    res = bvp._solve_bvp_structural(watched, bc, x, y, p=p, tol=1e-6)
    assert res.status == 0
    assert seen and all(seen)
    assert (scipy_bvp.csc_matrix, scipy_bvp.stacked_matmul) == before


def test_the_swaps_are_undone_when_the_solve_raises():
    fun, bc, x, y, p = _mathieu()
    before = (scipy_bvp.csc_matrix, scipy_bvp.stacked_matmul)

    def broken(x, y, p):
        raise ValueError("model error")

    with pytest.raises(ValueError, match="model error"):
        bvp._solve_bvp_structural(broken, bc, x, y, p=p)
    assert (scipy_bvp.csc_matrix, scipy_bvp.stacked_matmul) == before


def test_the_solve_is_scipys_own():
    """Same mesh, same solution, same eigenvalue as plain solve_bvp (to rounding)."""
    fun, bc, x, y, p = _mathieu()
    ours = bvp._solve_bvp_structural(fun, bc, x, y, p=p, tol=1e-7, max_nodes=50000)
    theirs = solve_bvp(fun, bc, x, y, p=p, tol=1e-7, max_nodes=50000)
    assert ours.status == theirs.status == 0
    np.testing.assert_array_equal(ours.x, theirs.x)
    np.testing.assert_allclose(ours.y, theirs.y, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.p, theirs.p, rtol=1e-12)
    assert ours.p[0] == pytest.approx(1.8582, abs=1e-4)  # scipy's documented eigenvalue


def test_a_scipy_without_the_helpers_gets_plain_solve_bvp(monkeypatch):
    """A helper scipy no longer has: nothing is swapped, the solve is scipy's as it is."""
    fun, bc, x, y, p = _mathieu()
    monkeypatch.setitem(bvp._SWAPS, "a_helper_scipy_renamed", lambda *a: None)
    seen = []

    def watched(x, y, p):
        seen.append(scipy_bvp.csc_matrix is csc_matrix)
        return fun(x, y, p)

    res = bvp._solve_bvp_structural(watched, bc, x, y, p=p, tol=1e-6)
    assert res.status == 0
    assert seen and all(seen)
    assert not hasattr(scipy_bvp, "a_helper_scipy_renamed")


def test_the_core_solves_with_the_structural_lu():
    """A core solve goes through the swap: the LU sees far fewer entries than scipy stores."""
    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import Varga

    sizes = []
    real = bvp._structural_csc

    def counting(J):
        out = real(J)
        sizes.append((J.nnz, out.nnz))
        return out

    bvp._SWAPS["csc_matrix"] = counting
    try:
        res = run_indentation(Varga(15.0), r0=1.5, rho=0.5, until=0.05, path_tol=1e-3)
    finally:
        bvp._SWAPS["csc_matrix"] = real
    assert res.stop.reason == "end_reached"
    assert sizes
    stored, kept = np.array(sizes).sum(axis=0)
    assert kept < 0.5 * stored
