"""The compiled right-hand side (membrane_cli/core/_rhs.c) against the model's numpy code.

The C is the numpy code's formulas in the same order, node by node, so the two agree to
rounding on every layout, material, pressure mode and control, at the poles and off them; the
finite-difference tests of test_core_model.py and test_tension_field.py then check the
compiled Jacobians (``Problem.jac`` is the compiled one wherever it is built).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from test_core_model import _random_guess, _random_shank_guess
from test_tension_field import _random_wrinkled_guess

from membrane_cli.core import kernel
from membrane_cli.core.materials import Material, NeoHookean, Varga
from membrane_cli.core.model import _W_TABLE, _Z_TABLE, Problem, _free_map



def test_the_compiled_library_is_built_where_there_is_a_c_compiler():
    """The library is optional at install, so a broken build would only skip the tests below
    and leave every solve on numpy: where a compiler is at hand, it must have been built."""
    import shutil

    if os.environ.get("MEMBRANE_NUMPY_RHS", "") not in ("", "0"):
        pytest.skip("the numpy code was asked for")
    if not (shutil.which("cc") or shutil.which("gcc")):
        pytest.skip("no C compiler: the numpy code serves")
    assert kernel.AVAILABLE


needs_library = pytest.mark.skipif(not kernel.AVAILABLE, reason="the C library is not built")


def _close(a, b):
    """Equal to rounding: 1e-13 of the array's scale (cancellation in L = N / (w_ll S) near the
    poles is the largest source; measured ~1e-15)."""
    scale = max(1.0, float(np.max(np.abs(b))))
    assert np.max(np.abs(a - b)) <= 1e-13 * scale, np.max(np.abs(a - b)) / scale


CASES = [(pressure, control, shank, wrinkled)
         for pressure in ("volume", "constant")
         for control, shank in (("d", False), ("d", True), ("lambda_0", False),
                                ("lambda_0", True), ("cap_equator", False))
         for wrinkled in (False, True)]


@needs_library
@pytest.mark.parametrize("pressure, control, shank, wrinkled", CASES)
@pytest.mark.parametrize("mat", [Varga(15.0), Varga(2.0), NeoHookean()], ids=lambda m: str(m))
def test_the_compiled_right_hand_side_and_jacobians_are_the_numpy_ones(
        pressure, control, shank, wrinkled, mat):
    pr = Problem(mat, 1.5, 0.5, pressure, control, h_d=2.6, lam0=1.45,
                 p_fixed=float(mat.inflation_pressure(1.5)), shank=shank, wrinkled=wrinkled)
    assert pr.compiled is not None
    for seed in (0, 1, 2):
        if wrinkled:
            s, y, p = _random_wrinkled_guess(pr, seed=seed)
        elif shank:
            s, y, p = _random_shank_guess(pr, seed=seed)
        else:
            s, y, p = _random_guess(pr, seed=seed)
        assert s[0] == 0.0 and s[-1] == 1.0  # the pole nodes and the map's end nodes
        _close(pr.fun(s, y, p), pr.fun_numpy(s, y, p))
        (J, P), (Jn, Pn) = pr.jac(s, y, p), pr.jac_numpy(s, y, p)
        assert J.shape == Jn.shape and P.shape == Pn.shape
        _close(J, Jn)
        _close(P, Pn)
        # midpoints only (no pole node): solve_bvp's other point set
        sm = 0.5 * (s[1:] + s[:-1])
        ym = 0.5 * (y[:, 1:] + y[:, :-1])
        _close(pr.fun(sm, ym, p), pr.fun_numpy(sm, ym, p))
        _close(pr.jac(sm, ym, p)[1], pr.jac_numpy(sm, ym, p)[1])


@needs_library
def test_the_free_map_of_the_c_code_is_the_numpy_map_near_both_poles():
    """The map's Newton iterations in C against model._free_map, at contact angles from 1e-9 to
    pi - 1e-9 (where the tabulated start and the clamping matter), relative to phi and to
    pi - phi, and through the free region's right-hand side."""
    rng = np.random.default_rng(4)
    s = np.concatenate([[0.0], np.sort(rng.random(60)), [1.0]])
    for a, b in ((1e-9, 0.5), (0.3, math.pi - 1e-9), (1e-6, math.pi - 1e-6), (1.0, 1.0 + 1e-7)):
        phi, D = kernel.free_map(s, a, b, (_Z_TABLE, _W_TABLE))
        phi_n, D_n, _ = _free_map(s, a, b)
        assert phi[0] == a and phi[-1] == b
        np.testing.assert_allclose(phi, phi_n, rtol=1e-14, atol=0)
        np.testing.assert_allclose(math.pi - phi, math.pi - phi_n, rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(D, D_n, rtol=1e-12, atol=0)
        pr = Problem(Varga(5.0), 1.05, 0.2)
        sg, y, _ = _random_guess(pr, seed=3, m=41)
        p = pr.pack(a, b, 1.2, 2.0)
        _close(pr.fun(sg, y, p), pr.fun_numpy(sg, y, p))
        _close(pr.jac(sg, y, p)[1], pr.jac_numpy(sg, y, p)[1])


@needs_library
def test_a_material_the_c_code_does_not_know_runs_on_numpy():
    class Softer(Varga):
        pass

    class Other(Material):
        pass

    assert Problem(Softer(15.0), 1.5, 0.5).compiled is None
    assert Problem(Other(), 1.5, 0.5).compiled is None
    assert Problem(Varga(15.0), 1.5, 0.5).compiled is not None
    assert Problem(NeoHookean(), 1.5, 0.5).compiled is not None


@needs_library
def test_a_wrongly_shaped_state_is_refused_not_read_past_its_end():
    pr = Problem(Varga(15.0), 1.5, 0.5)
    s, y, p = _random_guess(pr)
    with pytest.raises(ValueError, match="an array of shape"):
        pr.fun(s, y[:-1], p)
    with pytest.raises(ValueError, match="parameters, expected"):
        pr.jac(s, y, p[:-1])
    with pytest.raises(ValueError, match="mesh steps"):
        pr.compiled.collocation(y, p, s, np.diff(s)[:-1])


def test_the_numpy_code_serves_where_the_environment_asks_for_it():
    code = ("from membrane_cli.core import kernel; from membrane_cli.core.model import Problem;"
            "from membrane_cli.core.materials import Varga;"
            "print(kernel.AVAILABLE, Problem(Varga(15.0), 1.5, 0.5).compiled)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"MEMBRANE_NUMPY_RHS": "1", "PATH": ""}).stdout
    assert out.split() == ["False", "None"]


@needs_library
@pytest.mark.parametrize("ncomp", [None, 1, 7])
def test_the_compiled_spline_evaluation_is_the_numpy_one_bit_for_bit(ncomp):
    """CubicPieces(x)(xp, nu) in C against its numpy code: inside, at the nodes, beyond both
    ends, a scalar point and a 2-D array of points (scipy's PPoly is the reference of both:
    tests/test_bvp_helpers.py)."""
    from membrane_cli.core.cubic import hermite

    rng = np.random.default_rng(11)
    x = np.unique(rng.random(40)) * 3.0
    shape = (x.size,) if ncomp is None else (ncomp, x.size)
    sp = hermite(x, rng.standard_normal(shape), rng.standard_normal(shape))
    pts = np.concatenate([rng.uniform(x[0] - 0.5, x[-1] + 0.5, 50), x])
    for nu in (0, 1):
        for xp in (pts, pts.reshape(5, -1)[:, ::2], float(x[3]), float(x[-1]) + 1.0):
            got, want = sp(xp, nu), sp.evaluate_numpy(xp, nu)
            assert np.shape(got) == np.shape(want)
            np.testing.assert_array_equal(got, want)


@needs_library
@pytest.mark.parametrize("shank, wrinkled", [(False, False), (True, False), (False, True),
                                             (True, True)])
@pytest.mark.parametrize("mat", [Varga(15.0), NeoHookean()], ids=lambda m: str(m))
def test_the_compiled_stored_energy_is_the_numpy_quadrature(shank, wrinkled, mat):
    """measures.stored_energy in C against its numpy code on a perturbed state of every layout
    (the cubic through the guess with its right-hand side as slopes, as solve_bvp makes it),
    and the numpy code where the spline does not lie on the state's mesh."""
    from membrane_cli.core.bvp import State
    from membrane_cli.core.cubic import hermite
    from membrane_cli.core.measures import stored_energy, stored_energy_numpy

    pr = Problem(mat, 1.5, 0.5, shank=shank, wrinkled=wrinkled)
    if wrinkled:
        s, y, p = _random_wrinkled_guess(pr, seed=5)
    elif shank:
        s, y, p = _random_shank_guess(pr, seed=5)
    else:
        s, y, p = _random_guess(pr, seed=5)
    st = State(pr, s, y, p, hermite(s, y, pr.fun(s, y, p)), 0.0, 0.0)
    got, want = stored_energy(st), stored_energy_numpy(st)
    assert np.isfinite(want) and abs(got - want) <= 1e-13 * max(1.0, abs(want))
    off_mesh = State(pr, s[::2], y[:, ::2], p, st.sol, 0.0, 0.0)
    assert stored_energy(off_mesh) == stored_energy_numpy(off_mesh)


@needs_library
@pytest.mark.parametrize("shank, wrinkled", [(False, False), (True, True)])
def test_the_compiled_collocation_residuals_are_scipys(shank, wrinkled):
    """CompiledRHS.collocation against scipy's own collocation_fun of the same right-hand side:
    the residuals, the midpoint states and both right-hand sides, to rounding."""
    from scipy.integrate import _bvp as scipy_bvp

    pr = Problem(Varga(15.0), 1.5, 0.5, shank=shank, wrinkled=wrinkled)
    s, y, p = (_random_wrinkled_guess(pr, seed=6) if wrinkled else _random_guess(pr, seed=6))
    h = np.diff(s)
    got = pr.compiled.collocation(y, p, s, h)
    want = scipy_bvp.collocation_fun(pr.fun_numpy, y, p, s, h)
    for g, w in zip(got, want):
        assert g.shape == w.shape
        _close(g, w)


@needs_library
def test_a_core_solve_takes_its_collocation_residuals_from_the_c_code(monkeypatch):
    """The core's solves pass their compiled right-hand side on: scipy's collocation_fun is not
    called, and the solve converges as with scipy's residuals."""
    from scipy.integrate import _bvp as scipy_bvp

    from membrane_cli.core import bvp_swaps
    from membrane_cli.core.continuation import run_indentation

    calls = []
    real = bvp_swaps._ORIGINAL["collocation_fun"]
    monkeypatch.setitem(bvp_swaps._ORIGINAL, "collocation_fun",
                        lambda *a: calls.append(1) or real(*a))
    res = run_indentation(Varga(15.0), r0=1.5, rho=0.5, until=0.05, path_tol=1e-3)
    assert res.stop.reason == "end_reached" and not calls
    assert bvp_swaps._COLLOCATION[0] is None  # nothing of the last solve is left behind
    assert scipy_bvp.collocation_fun is real  # scipy's own again after the solve


@needs_library
def test_a_problem_pickled_with_its_compiled_right_hand_side_computes_the_same():
    """A Problem carries its CompiledRHS once used (a State's, a kept result's): pickled and
    loaded, the addresses into its arrays are taken anew, and it computes what it did."""
    import pickle

    pr = Problem(Varga(15.0), 1.5, 0.5, wrinkled=True)
    s, y, p = _random_wrinkled_guess(pr, seed=8)
    want = pr.fun(s, y, p)
    back = pickle.loads(pickle.dumps(pr))
    assert back.compiled is not None and back.compiled._ptrs != pr.compiled._ptrs
    np.testing.assert_array_equal(back.fun(s, y, p), want)
    np.testing.assert_array_equal(back.jac(s, y, p)[1], pr.jac(s, y, p)[1])
