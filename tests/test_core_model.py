"""The BVP core: materials, Jacobians, identities (first integral, dE/dd = F, volume), limits."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate._bvp import estimate_bc_jac, estimate_fun_jac

from membrane_cli.core.bvp import measure, solve_state
from membrane_cli.core.continuation import _Path, _full_params, run_indentation, sphere_guess
from membrane_cli.core.materials import NeoHookean, Varga
from membrane_cli.core.model import N_STATES, Problem, free_map

MAT = Varga(15.0)
R0, RHO = 1.5, 0.5


def _fd(f, x, h=1e-6):
    return (f(x + h) - f(x - h)) / (2 * h)


@pytest.mark.parametrize("mat", [Varga(15.0), Varga(1.3), NeoHookean()])
def test_material_derivatives_match_finite_differences(mat):
    """w_l, w_m, second and third derivatives of each material agree with central differences."""
    lam, mu = np.array([0.9, 1.4, 2.7]), np.array([1.1, 1.6, 0.8])
    w_l, w_m, w_ll, w_lm, w_mm = mat.second(lam, mu)
    np.testing.assert_allclose(w_l, _fd(lambda x: mat.w(x, mu), lam), rtol=1e-8)
    np.testing.assert_allclose(w_m, _fd(lambda x: mat.w(lam, x), mu), rtol=1e-8)
    np.testing.assert_allclose(w_ll, _fd(lambda x: mat.second(x, mu)[0], lam), rtol=1e-7)
    np.testing.assert_allclose(w_lm, _fd(lambda x: mat.second(lam, x)[0], mu), rtol=1e-7)
    np.testing.assert_allclose(w_mm, _fd(lambda x: mat.second(lam, x)[1], mu), rtol=1e-7)
    w_lll, w_llm, w_lmm, w_mmm = mat.third(lam, mu)
    np.testing.assert_allclose(w_lll, _fd(lambda x: mat.second(x, mu)[2], lam), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(w_llm, _fd(lambda x: mat.second(lam, x)[2], mu), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(w_lmm, _fd(lambda x: mat.second(lam, x)[3], mu), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(w_mmm, _fd(lambda x: mat.second(lam, x)[4], mu), rtol=1e-6, atol=1e-9)


def test_varga_reference_state_is_stress_free():
    """Varga (2.117): w(1, 1) = 0 and both tensions vanish (F'(1) = -1, F(1) = -2)."""
    w_l, w_m, *_ = MAT.second(1.0, 1.0)
    assert abs(MAT.w(1.0, 1.0)) < 1e-15 and abs(w_l) < 1e-15 and abs(w_m) < 1e-15


def test_inflation_pressures():
    """Inflated sphere pressure: 3.12 for Varga, 2(1/lam - 1/lam^7) for neo-Hookean."""
    for r0 in (1.1, 1.5, 2.3):
        J0 = 15.0
        p312 = 4.0 / r0**2 * (1.0 + (r0 - J0 / r0) / (J0 - 1.0))
        assert math.isclose(float(MAT.inflation_pressure(r0)), p312, rel_tol=1e-14)
        assert math.isclose(float(NeoHookean().inflation_pressure(r0)),
                            2.0 * (1.0 / r0 - 1.0 / r0**7), rel_tol=1e-14)


def _random_guess(pr, seed=0, m=23):
    rng = np.random.default_rng(seed)
    a, b = 0.4, math.pi - 0.6
    s = np.concatenate([[0.0], np.sort(rng.random(m - 2)), [1.0]])
    _, y = sphere_guess(pr.material, pr.r0, pr.rho, a, b, 2 * pr.r0 - 0.3, m=m)
    y = y * (1.0 + 0.05 * rng.standard_normal(y.shape))
    return s, y, pr.pack(a, b, 1.1 * float(pr.material.inflation_pressure(pr.r0)), 2.5)


@pytest.mark.parametrize("pressure", ["volume", "constant"])
@pytest.mark.parametrize("control", ["d", "lambda_0"])
@pytest.mark.parametrize("mat", [Varga(15.0), NeoHookean()])
def test_jacobians_match_finite_differences(pressure, control, mat):
    """Analytic ODE and boundary-condition Jacobians agree with scipy's finite differences."""
    pr = Problem(mat, R0, RHO, pressure, control, h_d=2.6, lam0=1.45,
                 p_fixed=float(mat.inflation_pressure(R0)))
    s, y, p = _random_guess(pr)
    J, P = pr.jac(s, y, p)
    Jf, Pf = estimate_fun_jac(pr.fun, s, y, p)
    assert np.max(np.abs(J - Jf)) <= 1e-5 * max(1.0, np.max(np.abs(Jf)))
    assert np.max(np.abs(P - Pf)) <= 1e-5 * max(1.0, np.max(np.abs(Pf)))
    A, B, Pb = pr.bc_jac(y[:, 0], y[:, -1], p)
    Af, Bf, Pbf = estimate_bc_jac(pr.bc, y[:, 0], y[:, -1], p)
    np.testing.assert_allclose(A, Af, atol=1e-7)
    np.testing.assert_allclose(B, Bf, atol=1e-7)
    np.testing.assert_allclose(Pb, Pbf, atol=1e-7)
    assert pr.bc(y[:, 0], y[:, -1], p).shape == (N_STATES + pr.n_params,)


@pytest.fixture(scope="module")
def path_state():
    """A converged state at d/(2 r0) = 0.3 (J0 = 15, rho = 0.5, r0 = 1.5) at tol 1e-8."""
    P = _Path(MAT, R0, RHO, "volume", 1e-8, 50000)
    pt = P.first_contact(1e-3)
    for d in (0.01, 0.05, 0.15, 0.3):
        st = pt.state
        pt = P.solve("d", d, st.x, st.y, _full_params(pt))
    return P, pt


def test_first_contact_converges():
    """A first state at d/(2 r0) = 1e-4 converges and is close to the inflated sphere."""
    P = _Path(MAT, R0, RHO, "volume", 1e-6, 20000)
    pt = P.first_contact(1e-4)
    assert abs(pt.row["p_bar"] - 1.0) < 1e-4
    assert abs(pt.row["lambda_0_bar"] - 1.0) < 1e-3
    assert 0.0 < pt.row["phi_c1_bar"] < 0.01 and 0.99 < pt.row["phi_c2_bar"] < 1.0
    assert pt.row["F_bar"] > 0.0


def test_first_integral_constant_in_free_region(path_state):
    """pi p u^2 - 2 pi w_lam sin(phi) sin(tau) is constant (= F) through the free region, tol 1e-8."""
    _, pt = path_state
    assert pt.row["first_integral_spread"] < 1e-8


def test_volume_constraint_and_residuals(path_state):
    """V = V0 to the boundary tolerance and the boundary residual is tiny."""
    _, pt = path_state
    assert pt.row["volume_error"] < 1e-10
    assert pt.row["bc_residual"] < 1e-10


def test_volume_quadrature_matches_disk_sum(path_state):
    """The volume state agrees with the thesis's disk sum (3.13) on the interpolated solution."""
    from membrane_cli.core.model import H2, MU1, MU2, TAU1

    _, pt = path_state
    # V = -int pi u^2 dh along the meridian (trapezoid on a fine resampling)
    s = np.linspace(0.0, 1.0, 40001)
    ys = pt.state.sol(s)
    a, b = pt.state.phi_c1, pt.state.phi_c2
    h_d = pt.state.h_d
    u1 = ys[MU1] * np.sin(s * a)
    h1 = h_d + RHO * (1 - np.cos(ys[TAU1]))
    u2 = ys[MU2] * np.sin(free_map(s, a, b)[0])
    h2 = ys[H2]
    V = -np.trapezoid(np.pi * u1**2, h1) - np.trapezoid(np.pi * u2**2, h2)
    V0 = 4 * np.pi * R0**3 / 3
    assert abs(V / V0 - 1.0) < 1e-7


@pytest.mark.parametrize("pressure", ["volume", "constant"])
def test_work_equals_energy_change(pressure):
    """dE/dd = F (volume) and dE/dd = F + p0 dV/dd (constant pressure), central differences."""
    P = _Path(MAT, R0, RHO, pressure, 1e-8, 50000)
    pt = P.first_contact(1e-3)
    for d_target in (0.05, 0.2, 0.4):
        d = pt.d_bar
        while d < d_target:
            d = min(d_target, d * 2.5 if d < 0.02 else d + 0.05)
            pt = P.solve("d", d, pt.state.x, pt.state.y, _full_params(pt))
        E, F, V = [], None, []
        h = 1e-3
        for k in (-2, -1, 1, 2):
            q = P.solve("d", d_target + k * h, pt.state.x, pt.state.y, _full_params(pt))
            E.append(4 * np.pi * q.row["E_over_AG"])
            V.append(q.row["V_over_V0"] * 4 * np.pi * R0**3 / 3)
        dd = 2 * R0 * h
        dE = (E[0] - 8 * E[1] + 8 * E[2] - E[3]) / (12 * dd)
        dV = (V[0] - 8 * V[1] + 8 * V[2] - V[3]) / (12 * dd)
        F = pt.row["F_bar"] * R0
        work = F + (P.p0 * dV if pressure == "constant" else 0.0)
        assert abs(dE - work) / abs(work) < 1e-6, (d_target, dE, work)


def test_outputs_converge_as_tolerance_tightens(path_state):
    """Outputs at d/(2 r0) = 0.3 settle as tol goes 1e-4 -> 1e-8; errors fall with tol."""
    P, ref = path_state
    st = ref.state
    x = np.linspace(0, 1, 30)
    errs = []
    for tol in (1e-4, 1e-5, 1e-6, 1e-7):
        s2 = solve_state(st.problem, x, st.sol(x), st.params, tol=tol)
        row = measure(s2, E_p=P.E_p, E_p_thesis=P.E_p_thesis, p0=P.p0, d_bar=0.3)
        errs.append(max(abs(row[k] / ref.row[k] - 1) for k in ("F_bar", "p_bar", "phi_c1_bar",
                                                                 "E_over_AG", "lambda_0_bar")))
    assert all(e2 < e1 for e1, e2 in zip(errs, errs[1:])), errs
    assert errs[-1] < 1e-8
    # the error falls by at least ~tol^0.8 per decade (4th-order collocation, residual control)
    slope = np.polyfit(np.log10([1e-4, 1e-5, 1e-6, 1e-7]), np.log10(errs), 1)[0]
    assert slope > 0.8, slope


def test_core_agrees_with_independent_ivp_integration(path_state):
    """The collocation state and an independent DOP853 shooting solution agree to 1e-7."""
    from membrane_cli.core.ivp_check import ivp_state

    _, pt = path_state
    r = pt.row
    guess = [pt.state.phi_c1, pt.state.phi_c2, pt.state.lam0, r["lambda_pi"], pt.state.p]
    iv = ivp_state(MAT, r0=R0, rho=RHO, d_bar=0.3, pressure="volume", guess=guess)
    row = iv.row()
    for k in ("phi_c1_bar", "phi_c2_bar", "lambda_0_bar", "lambda_pi_bar", "p_bar", "F_bar",
              "E_over_AG"):
        assert abs(row[k] - r[k]) <= 1e-7 * max(1.0, abs(r[k])), (k, row[k], r[k])


def test_core_import_is_pure():
    """Importing the core pulls in no CLI, plotting, table or file libraries."""
    code = ("import sys, membrane_cli.core.continuation, membrane_cli.core.critical; "
            "bad = [m for m in ('matplotlib', 'typer', 'rich', 'pandas', 'pydantic') "
            "if m in sys.modules]; print(bad); sys.exit(1 if bad else 0)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr


def test_neo_hookean_runs_without_failure_criteria():
    """The neo-Hookean membrane indents; it has no J0, so no local or energy events."""
    res = run_indentation(NeoHookean(), r0=1.3, rho=0.5, until=0.2, tol=1e-5)
    assert res.stop.reason == "end_reached"
    assert abs(res.stop.d_bar - 0.2) < 1e-12
    assert all(e.kind not in ("local_failure", "energy_failure") for e in res.events)
    assert res.E_p is None
