"""The faster helpers swapped into scipy's solve_bvp for the core's solves (core/bvp_swaps.py).

They must give the same matrix and products, be in place during the core's solves only, and
leave the solve what it is: the same mesh and solution as scipy's own solve_bvp.
"""

import numpy as np
import pytest
from scipy.integrate import _bvp as scipy_bvp
from scipy.integrate import solve_bvp
from scipy.sparse import coo_matrix, csc_matrix

from membrane_cli.core import bvp_swaps as bvp
from membrane_cli.core import kernel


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
        got = bvp.structural_csc(m)
        assert got.shape == (n, n)
        assert got.format == "csc"
        np.testing.assert_array_equal(got.toarray(), want)
        assert got.nnz == np.count_nonzero(want)
        assert csc_matrix(m).nnz > got.nnz  # scipy's keeps the zeros


def test_stacked_matmul_swap_equals_scipys():
    rng = np.random.default_rng(2)
    a, b, c = rng.normal(size=(50, 20, 20)), rng.normal(size=(50, 20, 20)), rng.normal(size=(50, 20, 3))
    for u, v in ((a, b), (a, c)):
        np.testing.assert_allclose(bvp.SWAPS["stacked_matmul"](u, v),
                                   scipy_bvp.stacked_matmul(u, v), rtol=0, atol=1e-12)


def _helpers():
    return {name: getattr(scipy_bvp, name) for name in bvp.SWAPS}


def test_the_swaps_are_in_place_during_the_solve_only():
    fun, bc, x, y, p = _mathieu()
    seen = []

    def watched(x, y, p):
        seen.append(all(getattr(scipy_bvp, name) is fast for name, fast in bvp.SWAPS.items()))
        return fun(x, y, p)

    before = _helpers()
    res = bvp.solve_bvp_swapped(watched, bc, x, y, p=p, tol=1e-6)
    assert res.status == 0
    assert seen and all(seen)
    assert _helpers() == before and all(f is not bvp.SWAPS[n] for n, f in before.items())
    assert bvp._LAST.key is None  # no array of the solve is held after it


def test_the_swaps_are_undone_when_the_solve_raises():
    fun, bc, x, y, p = _mathieu()
    before = _helpers()

    def broken(x, y, p):
        raise ValueError("model error")

    with pytest.raises(ValueError, match="model error"):
        bvp.solve_bvp_swapped(broken, bc, x, y, p=p)
    assert _helpers() == before


@pytest.fixture(scope="module")
def core_state():
    """A converged state of the core's model (the main case past shank contact) and its problem."""
    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import Varga

    res = run_indentation(Varga(15.0), r0=1.5, rho=0.5, path_tol=1e-3, keep_states=True)
    states = [s for s in res.states if s is not None]
    shank = [s for s in states if s.problem.shank]
    assert shank, "the main case reaches the shank before it fails"
    return shank[len(shank) // 2]


def test_the_model_is_pointwise_so_one_call_on_both_point_sets_is_two(core_state):
    """What the fused helpers rely on: each column of the right-hand side and of its Jacobian
    depends on its own s and y only (exactly, not to rounding)."""
    st = core_state
    pr, x, y, p = st.problem, st.x, st.y, st.params
    xm = x[:-1] + 0.5 * np.diff(x)
    ym = st.sol(xm) * (1 + 1e-3)  # off the solution: any state, not just the converged one
    both = pr.fun(np.r_[x, xm], np.c_[y, ym], p)
    np.testing.assert_array_equal(both[:, :x.size], pr.fun(x, y, p))
    np.testing.assert_array_equal(both[:, x.size:], pr.fun(xm, ym, p))
    (J, P) = pr.jac(np.r_[x, xm], np.c_[y, ym], p)
    for part, (Jr, Pr) in ((slice(0, x.size), pr.jac(x, y, p)), (slice(x.size, None), pr.jac(xm, ym, p))):
        np.testing.assert_array_equal(J[:, :, part], Jr)
        np.testing.assert_array_equal(P[:, :, part], Pr)


def _scipys_csc(n, m, k, h, *blocks):
    """scipy's construct_global_jac as the swaps run it (np.matmul for its stacked products),
    its COO made CSC by structural_csc."""
    saved = scipy_bvp.stacked_matmul, scipy_bvp.csc_matrix
    scipy_bvp.stacked_matmul, scipy_bvp.csc_matrix = np.matmul, bvp.structural_csc
    try:
        i_jac, j_jac = scipy_bvp.compute_jac_indices(n, m, k)
        return scipy_bvp.construct_global_jac(n, m, k, i_jac, j_jac, h, *[np.copy(b) for b in blocks])
    finally:
        scipy_bvp.stacked_matmul, scipy_bvp.csc_matrix = saved


def _same_csc(A, B):
    assert A.format == B.format == "csc" and A.shape == B.shape
    np.testing.assert_array_equal(A.indptr, B.indptr)
    np.testing.assert_array_equal(A.indices, B.indices)
    np.testing.assert_array_equal(A.data, B.data)


def test_fused_prepare_sys_builds_scipys_matrix(core_state):
    """The swapped prepare_sys's Jacobian is scipy's (with the swaps' matmul), array for array."""
    st = core_state
    pr, x, y, p = st.problem, st.x, st.y, st.params
    n, m, k = y.shape[0], x.size, p.size
    h = np.diff(x)
    args = (n, m, k, pr.fun, pr.bc, pr.jac, pr.bc_jac, x, h)
    col_a, _ = scipy_bvp.prepare_sys(*args)
    col_b, jac_b = bvp.fused_prepare_sys(*args)
    col_res, y_mid, f, f_mid = col_a(y, p)
    for got, want in zip(col_b(y, p), (col_res, y_mid, f, f_mid)):
        np.testing.assert_array_equal(got, want)
    bc0 = pr.bc(y[:, 0], y[:, -1], p)
    df_dy, df_dp = pr.jac(x, y, p)
    dm_dy, dm_dp = pr.jac(x[:-1] + 0.5 * h, y_mid, p)
    want = _scipys_csc(n, m, k, h, df_dy, dm_dy, df_dp, dm_dp, *pr.bc_jac(y[:, 0], y[:, -1], p))
    _same_csc(jac_b(y, p, y_mid, f, f_mid, bc0), want)
    assert want.nnz < 0.5 * (2 * (m - 1) * n * n)  # the regions' blocks are mostly zeros


def _random_jacobians(n, m, k, blocks, seed, zero_column=None):
    """Mesh steps h and random (df_dy, df_dy_middle, df_dp, df_dp_middle, dbc_dya, dbc_dyb,
    dbc_dp) with the model's kind of sparsity: df_dy block-diagonal in ``blocks`` (separate
    systems on one mesh) and sparse within them, a column of zeros (``zero_column``: a state no
    right-hand side depends on), a diagonal entry of the collocation blocks that cancels the
    identity exactly, sparse parameter and boundary-condition columns."""
    rng = np.random.default_rng(seed)
    mask = np.zeros((n, n), bool)
    for a, b in blocks:
        mask[a:b, a:b] = True
    mask &= rng.random((n, n)) < 0.7
    if zero_column is not None:
        mask[:, zero_column] = False
    df_dy = rng.normal(size=(n, n, m)) * mask[:, :, None]
    df_dy_middle = rng.normal(size=(n, n, m - 1)) * mask[:, :, None]
    # dPhi_dy_0[0, 0, 0] = -1 - h/6 (f + 2 f_mid) - h^2/12 (f_mid f)_00: exactly 0 for h = 0.75
    # (h/6 exact), f = 0 and f_mid = -4 on row 0 (so the product term vanishes too)
    h = rng.uniform(0.01, 0.2, m - 1)
    h[0] = 0.75
    df_dy[0, :, 0] = 0.0
    df_dy_middle[0, :, 0] = 0.0
    df_dy_middle[0, 0, 0] = -4.0
    df_dp = rng.normal(size=(n, k, m)) * (rng.random((n, k, 1)) < 0.5) if k else None
    df_dp_middle = rng.normal(size=(n, k, m - 1)) * (df_dp[:, :, :1] != 0) if k else None
    dbc_dya = rng.normal(size=(n + k, n)) * (rng.random((n + k, n)) < 0.3)
    dbc_dyb = rng.normal(size=(n + k, n)) * (rng.random((n + k, n)) < 0.3)
    dbc_dp = rng.normal(size=(n + k, k)) * (rng.random((n + k, k)) < 0.5) if k else None
    return h, (df_dy, df_dy_middle, df_dp, df_dp_middle, dbc_dya, dbc_dyb, dbc_dp)


@pytest.mark.parametrize("n, m, k", [(4, 2, 0), (6, 9, 0), (7, 12, 3), (11, 30, 5)])
def test_direct_global_jac_is_scipys_matrix_without_its_zeros(n, m, k):
    """On random blocks with the model's kind of sparsity (separate systems on one mesh, zero
    columns, a diagonal entry cancelling the identity exactly), the smallest meshes and no
    parameters: the same CSC arrays as scipy's COO after structural_csc."""
    half = n // 2
    h, blocks = _random_jacobians(n, m, k, ((0, half), (half, n)), n * 100 + m * 10 + k,
                                  zero_column=1)
    want = _scipys_csc(n, m, k, h, *blocks)
    got = bvp.direct_global_jac(n, m, k, h, *[None if b is None else np.copy(b) for b in blocks])
    _same_csc(got, want)
    assert got.shape == (n * m + k,) * 2
    assert 0.0 not in got.data
    assert got[0, 0] == 0.0  # the cancelled diagonal entry is not stored


def _compiled_collocation_jac(*args):
    if not kernel.AVAILABLE:
        pytest.skip("the compiled collocation Jacobian is not built")
    return kernel.collocation_jac(*args)


@pytest.mark.parametrize("build", [bvp.block_global_jac, _compiled_collocation_jac],
                         ids=["numpy", "C"])
@pytest.mark.parametrize("n, m, k", [(4, 2, 0), (6, 9, 0), (7, 12, 3), (11, 30, 5), (14, 70, 4)])
def test_block_global_jac_is_scipys_matrix_region_by_region(n, m, k, build):
    """The right-hand side's Jacobian in three regions (rows 0..2, 2..half, half..n; a diagonal
    entry cancelling the identity exactly): scipy's CSC arrays after structural_csc,
    the pattern exactly and the values to rounding (the matrix products run over a region's
    rows, not all n), built by block_global_jac and by its C version (_collocation.c)."""
    half = n // 2
    blocks = ((0, 2), (2, half), (half, n))
    h, arrays = _random_jacobians(n, m, k, blocks, n * 100 + m * 10 + k + 1)
    want = _scipys_csc(n, m, k, h, *arrays)
    got = build(n, m, k, h, *[None if b is None else np.copy(b) for b in arrays], blocks)
    assert got.format == "csc" and got.shape == want.shape == (n * m + k,) * 2
    np.testing.assert_array_equal(got.indptr, want.indptr)
    np.testing.assert_array_equal(got.indices, want.indices)
    # to rounding of the terms (an entry can be a small difference of larger ones)
    np.testing.assert_allclose(got.data, want.data, rtol=1e-13, atol=1e-15 * np.abs(want.data).max())
    assert 0.0 not in got.data
    assert got[0, 0] == 0.0


def test_the_core_builds_its_large_jacobians_region_by_region(core_state):
    """A state refined past BLOCK_MIN_NODES: prepare_sys with the problem's blocks (as the core
    solves) builds the matrix scipy's does, the same pattern and values to rounding, and a
    solve from a perturbed guess converges to the same state with and without them."""
    st = core_state
    pr = st.problem
    x = np.linspace(0.0, 1.0, 4 * bvp.BLOCK_MIN_NODES)
    y, p = st.sol(x), st.params
    n, m, k = y.shape[0], x.size, p.size
    h = np.diff(x)
    bvp._BLOCKS[0] = pr.layout.blocks
    try:
        col, jac = bvp.fused_prepare_sys(n, m, k, pr.fun, pr.bc, pr.jac, pr.bc_jac, x, h)
    finally:
        bvp._BLOCKS[0] = None
    col_res, y_mid, f, f_mid = col(y, p)
    got = jac(y, p, y_mid, f, f_mid, pr.bc(y[:, 0], y[:, -1], p))
    df_dy, df_dp = pr.jac(x, y, p)
    dm_dy, dm_dp = pr.jac(x[:-1] + 0.5 * h, y_mid, p)
    want = _scipys_csc(n, m, k, h, df_dy, dm_dy, df_dp, dm_dp, *pr.bc_jac(y[:, 0], y[:, -1], p))
    np.testing.assert_array_equal(got.indices, want.indices)
    np.testing.assert_allclose(got.data, want.data, rtol=1e-13, atol=1e-15 * np.abs(want.data).max())
    y0 = y * (1.0 + 1e-4 * np.sin(7.0 * x))
    kw = dict(p=p, tol=1e-6, fun_jac=pr.jac, bc_jac=pr.bc_jac, max_nodes=5000)
    a = bvp.solve_bvp_swapped(pr.fun, pr.bc, x, y0, blocks=pr.layout.blocks, **kw)
    b = bvp.solve_bvp_swapped(pr.fun, pr.bc, x, y0, **kw)
    assert a.status == b.status == 0 and a.x.size == b.x.size
    np.testing.assert_allclose(a.p, b.p, rtol=1e-10, atol=1e-12)
    assert bvp._BLOCKS[0] is None  # nothing of the solve is left for the next one


def test_natural_splu_solves_as_scipys_ordering_does(core_state):
    """The LU in the matrix's own column order: the solution of scipy's COLAMD-ordered LU to
    rounding, with no more fill than twice COLAMD's."""
    from scipy.sparse.linalg import splu

    st = core_state
    pr, x, y, p = st.problem, st.x, st.y, st.params
    n, m, k = y.shape[0], x.size, p.size
    h = np.diff(x)
    col, jac = bvp.fused_prepare_sys(n, m, k, pr.fun, pr.bc, pr.jac, pr.bc_jac, x, h)
    col_res, y_mid, f, f_mid = col(y, p)
    J = jac(y, p, y_mid, f, f_mid, pr.bc(y[:, 0], y[:, -1], p))
    b = np.random.default_rng(3).normal(size=J.shape[0])
    ours, theirs = bvp.natural_splu(J), splu(J)
    xo, xt = ours.solve(b), theirs.solve(b)
    np.testing.assert_allclose(xo, xt, rtol=0, atol=1e-10 * np.abs(xt).max())
    assert np.abs(J @ xo - b).max() < 1e-10 * np.abs(b).max()
    np.testing.assert_array_equal(ours.perm_c, np.arange(J.shape[0]))
    assert ours.L.nnz + ours.U.nnz < 2 * (theirs.L.nnz + theirs.U.nnz)


def test_fused_rms_residuals_equal_scipys(core_state):
    st = core_state
    pr, x, y, p = st.problem, st.x, st.y, st.params
    h = np.diff(x)
    col_res, y_mid, f, f_mid = scipy_bvp.collocation_fun(pr.fun, y, p, x, h)
    sol = scipy_bvp.create_spline(y, f, x, h)
    want = scipy_bvp.estimate_rms_residuals(pr.fun, sol, x, h, p, 1.5 * col_res / h, f_mid)
    got = bvp.fused_rms_residuals(pr.fun, sol, x, h, p, 1.5 * col_res / h, f_mid)
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=0)
    assert np.max(got) > 0


def test_a_repeated_collocation_is_handed_back_once_and_only_for_the_same_arrays(core_state):
    st = core_state
    pr, x, y, p = st.problem, st.x, st.y, st.params
    h = np.diff(x)
    calls = []

    def fun(s, yy, pp):
        calls.append(s.size)
        return pr.fun(s, yy, pp)

    last = bvp._LastCollocation()
    first = last(fun, y, p, x, h)
    assert len(calls) == 2  # the nodes, then the midpoints
    again = last(fun, y, p, x, h)
    assert len(calls) == 2 and all(a is b for a, b in zip(first, again))
    last(fun, y, p, x, h)  # handed back once: a third call evaluates again
    assert len(calls) == 4
    last(fun, y.copy(), p, x, h)  # equal arrays, other objects: evaluated
    assert len(calls) == 6
    for got, want in zip(first, scipy_bvp.collocation_fun(pr.fun, y, p, x, h)):
        np.testing.assert_array_equal(got, want)


def test_a_core_solve_is_scipys_own_solve(core_state):
    """From a perturbed guess, the swapped solve and scipy's own: same mesh, same solution (to
    rounding of another pivot order), with fewer right-hand side and Jacobian calls."""
    st = core_state
    pr = st.problem
    y0 = st.y * (1 + 1e-4 * np.sin(np.arange(st.y.size)).reshape(st.y.shape))
    counts = {}

    def counted(name, f):
        def g(*a):
            counts[name] = counts.get(name, 0) + 1
            return f(*a)
        return g

    kw = dict(p=st.params, tol=1e-6, max_nodes=5000)
    counts.clear()
    theirs = solve_bvp(counted("fun", pr.fun), pr.bc, st.x, y0, fun_jac=counted("jac", pr.jac),
                       bc_jac=pr.bc_jac, **kw)
    plain = dict(counts)
    counts.clear()
    ours = bvp.solve_bvp_swapped(counted("fun", pr.fun), pr.bc, st.x, y0, fun_jac=counted("jac", pr.jac),
                                 bc_jac=pr.bc_jac, **kw)
    assert ours.status == theirs.status == 0
    np.testing.assert_array_equal(ours.x, theirs.x)
    np.testing.assert_allclose(ours.y, theirs.y, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.p, theirs.p, rtol=1e-10, atol=1e-12)
    assert counts["jac"] * 2 == plain["jac"]
    assert counts["fun"] < plain["fun"]


def test_a_scipy_helper_with_another_signature_gets_plain_solve_bvp(monkeypatch):
    monkeypatch.setitem(bvp._ORIGINAL, "prepare_sys", lambda n, m, k, fun, bc, fun_jac, bc_jac, x, h, extra: None)
    assert not bvp._scipy_has_the_helpers()


def test_the_solve_is_scipys_own():
    """Same mesh, same solution, same eigenvalue as plain solve_bvp (to rounding)."""
    fun, bc, x, y, p = _mathieu()
    ours = bvp.solve_bvp_swapped(fun, bc, x, y, p=p, tol=1e-7, max_nodes=50000)
    theirs = solve_bvp(fun, bc, x, y, p=p, tol=1e-7, max_nodes=50000)
    assert ours.status == theirs.status == 0
    np.testing.assert_array_equal(ours.x, theirs.x)
    np.testing.assert_allclose(ours.y, theirs.y, rtol=0, atol=1e-10)
    np.testing.assert_allclose(ours.p, theirs.p, rtol=1e-12)
    assert ours.p[0] == pytest.approx(1.8582, abs=1e-4)  # scipy's documented eigenvalue


def test_a_scipy_without_the_helpers_gets_plain_solve_bvp(monkeypatch):
    """A helper scipy no longer has: nothing is swapped, the solve is scipy's as it is."""
    fun, bc, x, y, p = _mathieu()
    monkeypatch.setitem(bvp.SWAPS, "a_helper_scipy_renamed", lambda *a: None)
    seen = []

    def watched(x, y, p):
        seen.append(scipy_bvp.csc_matrix is csc_matrix)
        return fun(x, y, p)

    res = bvp.solve_bvp_swapped(watched, bc, x, y, p=p, tol=1e-6)
    assert res.status == 0
    assert seen and all(seen)
    assert not hasattr(scipy_bvp, "a_helper_scipy_renamed")


def test_the_core_solves_with_the_structural_lu():
    """A core solve goes through the swap: the LU sees far fewer entries than scipy stores."""
    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import Varga

    sizes = []
    # the builder the core's solves use: the compiled one where it is built
    owner, name = (kernel, "collocation_jac") if kernel.AVAILABLE else (bvp, "direct_global_jac")
    real = getattr(owner, name)

    def counting(n, m, k, *args):
        out = real(n, m, k, *args)
        stored = 2 * (m - 1) * n * n + 2 * (n + k) * n + (m - 1) * n * k + (n + k) * k  # scipy's COO
        sizes.append((stored, out.nnz))
        return out

    setattr(owner, name, counting)
    try:
        res = run_indentation(Varga(15.0), r0=1.5, rho=0.5, until=0.05, path_tol=1e-3)
    finally:
        setattr(owner, name, real)
    assert res.stop.reason == "end_reached"
    assert sizes
    stored, kept = np.array(sizes).sum(axis=0)
    assert kept < 0.5 * stored


def test_the_cubic_pieces_are_scipys_spline_to_the_bit(core_state):
    """create_spline's swap evaluates as scipy's PPoly, bit for bit: inside, at the nodes, beyond
    the ends, scalar and array points, values and first derivatives; on random splines of
    every scale and on a core state's (its nodes and right-hand side)."""
    rng = np.random.default_rng(7)
    st = core_state
    f = st.problem.fun(st.x, st.y, st.params)
    cases = [(st.y, f, st.x)]
    for _ in range(100):
        x = np.unique(rng.random(int(rng.integers(2, 60))) * rng.uniform(0.1, 5.0))
        if x.size < 2:
            continue
        n = int(rng.integers(1, 20))
        scale = 10.0 ** rng.uniform(-8, 3)
        cases.append((rng.standard_normal((n, x.size)) * scale, rng.standard_normal((n, x.size)), x))
    for y, yp, x in cases:
        h = np.diff(x)
        theirs, ours = scipy_bvp.create_spline(y, yp, x, h), bvp.cubic_spline(y, yp, x, h)
        pts = np.concatenate([rng.uniform(x[0] - 0.1, x[-1] + 0.1, 40), x, [x[0] - 1.0, x[-1] + 1.0]])
        for nu in (0, 1):
            np.testing.assert_array_equal(ours(pts, nu), theirs(pts, nu))
        for p in (float(pts[0]), float(x[-1])):
            assert ours(p).shape == theirs(p).shape == (y.shape[0],)
            np.testing.assert_array_equal(ours(p), theirs(p))
        np.testing.assert_array_equal(ours.to_ppoly()(pts, 2), theirs(pts, 2))


def test_a_swapped_solve_hands_back_the_cubic_pieces():
    fun, bc, x, y, p = _mathieu()
    ours = bvp.solve_bvp_swapped(fun, bc, x, y, p=p, tol=1e-7)
    theirs = solve_bvp(fun, bc, x, y, p=p, tol=1e-7)
    assert isinstance(ours.sol, bvp.CubicPieces)
    pts = np.linspace(0.0, np.pi, 101)
    np.testing.assert_allclose(ours.sol(pts), theirs.sol(pts), rtol=0, atol=1e-10)
