"""The BVP core: materials, Jacobians, identities (first integral, dE/dd = F, volume), limits."""

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate._bvp import estimate_bc_jac, estimate_fun_jac

from membrane_cli.core.bvp import solve_state
from membrane_cli.core.measures import measure
from membrane_cli.core.continuation import Continuation, full_params, run_indentation
from membrane_cli.core.sphere import sphere_guess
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
    _, y = sphere_guess(pr.r0, pr.rho, a, b, 2 * pr.r0 - 0.3, m=m)
    y = y * (1.0 + 0.05 * rng.standard_normal(y.shape))
    return s, y, pr.pack(a, b, 1.1 * float(pr.material.inflation_pressure(pr.r0)), 2.5)


def _random_shank_guess(pr, seed=0, m=23):
    """A perturbed four-region guess (cap, shank, free, support)."""
    from membrane_cli.core.model import LAYOUT3, LAYOUT4

    s, y3, _ = _random_guess(Problem(pr.material, pr.r0, pr.rho), seed, m)
    y = np.empty((LAYOUT4.n, m))
    for r3, r4 in ((LAYOUT3.cap, LAYOUT4.cap), (LAYOUT3.free, LAYOUT4.free),
                   (LAYOUT3.base, LAYOUT4.base)):
        y[list(r4)] = y3[list(r3)]
    y[list(LAYOUT4.shank)] = np.array([1.6, 2.9, 0.01])[:, None] * (1 + 0.01 * s)
    return s, y, pr.pack(0.45, math.pi - 0.6, 0.8, 2.5, phi_s=0.3)


@pytest.mark.parametrize("pressure", ["volume", "constant"])
@pytest.mark.parametrize("control, shank", [("d", False), ("d", True), ("lambda_0", False),
                                            ("lambda_0", True), ("cap_equator", False)])
@pytest.mark.parametrize("mat", [Varga(15.0), NeoHookean()])
def test_jacobians_match_finite_differences(pressure, control, mat, shank):
    """Analytic ODE and boundary-condition Jacobians agree with scipy's finite differences."""
    pr = Problem(mat, R0, RHO, pressure, control, h_d=2.6, lam0=1.45,
                 p_fixed=float(mat.inflation_pressure(R0)), shank=shank)
    s, y, p = _random_shank_guess(pr) if shank else _random_guess(pr)
    J, P = pr.jac(s, y, p)
    Jf, Pf = estimate_fun_jac(pr.fun, s, y, p)
    assert np.max(np.abs(J - Jf)) <= 1e-5 * max(1.0, np.max(np.abs(Jf)))
    assert np.max(np.abs(P - Pf)) <= 1e-5 * max(1.0, np.max(np.abs(Pf)))
    A, B, Pb = pr.bc_jac(y[:, 0], y[:, -1], p)
    Af, Bf, Pbf = estimate_bc_jac(pr.bc, y[:, 0], y[:, -1], p)
    np.testing.assert_allclose(A, Af, atol=1e-7)
    np.testing.assert_allclose(B, Bf, atol=1e-7)
    np.testing.assert_allclose(Pb, Pbf, atol=1e-7)
    assert pr.bc(y[:, 0], y[:, -1], p).shape == (pr.n_states + pr.n_params,)


@pytest.fixture(scope="module")
def path_state():
    """A converged state at d/(2 r0) = 0.3 (J0 = 15, rho = 0.5, r0 = 1.5) at tol 1e-8."""
    P = Continuation(MAT, R0, RHO, "volume", 1e-8, 50000)
    pt = P.first_contact(1e-3)
    for d in (0.01, 0.05, 0.15, 0.3):
        st = pt.state
        pt = P.solve("d", d, st.x, st.y, full_params(pt))
    return P, pt


def test_first_contact_converges():
    """A first state at d/(2 r0) = 1e-4 converges and is close to the inflated sphere."""
    P = Continuation(MAT, R0, RHO, "volume", 1e-6, 20000)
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
    trapezoid = getattr(np, "trapezoid", None) or np.trapz  # numpy < 2 has only trapz
    V = -trapezoid(np.pi * u1**2, h1) - trapezoid(np.pi * u2**2, h2)
    V0 = 4 * np.pi * R0**3 / 3
    assert abs(V / V0 - 1.0) < 1e-7


@pytest.mark.parametrize("pressure", ["volume", "constant"])
def test_work_equals_energy_change(pressure):
    """dE/dd = F (volume) and dE/dd = F + p0 dV/dd (constant pressure), central differences."""
    P = Continuation(MAT, R0, RHO, pressure, 1e-5, 50000)  # loose path; identity checked at 1e-8
    pt = P.first_contact(1e-3)
    for d_target in (0.05, 0.2, 0.4):
        d = pt.d_bar
        while d < d_target:
            d = min(d_target, d * 3 if d < 0.02 else d + 0.1)
            pt = P.solve("d", d, pt.state.x, pt.state.y, full_params(pt))
        pt = P.solve("d", d_target, pt.state.x, pt.state.y, full_params(pt), tol=1e-8)
        E, V = [], []
        h = 1e-3
        for k in (-2, -1, 1, 2):
            q = P.solve("d", d_target + k * h, pt.state.x, pt.state.y, full_params(pt), tol=1e-8)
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
    from membrane_cli.baselines.dop853 import ivp_state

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


@pytest.fixture(scope="module")
def main_case():
    """The thesis's main case J0 = 15, rho = 0.5, r0 = 1.5 (Figs. 4.2-4.12), default settings."""
    return run_indentation(MAT, r0=R0, rho=RHO)


def test_main_case_reaches_located_local_failure(main_case):
    """The main case runs from first contact to local failure with max J/J0 = 1 within 1e-9."""
    res = main_case
    assert res.stop.reason == "local_failure"
    assert abs(res.stop.row["J_max_over_J0"] - 1.0) < 1e-9
    assert res.rows[0]["d_bar"] == 0.0 and res.rows[1]["d_bar"] == pytest.approx(1e-4, rel=1e-9)
    # the contact reaches the cylinder just before: the four-region model carries it on
    kinds = [e.kind for e in res.events]
    assert "shank_contact" in kinds
    shank = next(e for e in res.events if e.kind == "shank_contact")
    assert shank.d_bar < res.stop.d_bar and abs(shank.row["tau_c1"] + math.pi / 2) < 1e-9
    assert res.stop.row["phi_s_bar"] < res.stop.row["phi_c1_bar"]


def test_main_case_energy_ratios_under_both_formulas(main_case):
    """Printed E_p: E/E_p stays below 1 to the stop; corrected E_p: met before indentation."""
    res = main_case
    assert max(r["E_over_Ep_thesis"] for r in res.rows) < 1.0
    energy = [e for e in res.events if e.kind == "energy_failure"]
    assert [(e.formula, e.before_indentation, e.d_bar) for e in energy] == [("corrected", True, 0.0)]
    assert res.rows[0]["E_over_Ep"] > 1.0


def test_main_case_stops_at_shank_when_asked():
    """With stop_at_shank the run ends where the three-region model stops holding."""
    res = run_indentation(MAT, r0=R0, rho=RHO, stop_at_shank=True, dense=False, path_tol=1e-4)
    assert res.stop.reason == "shank_contact"
    assert abs(res.stop.row["tau_c1"] + math.pi / 2) < 1e-9
    assert res.stop.row["J_max_over_J0"] < 1.0


def test_small_indenter_permeable_case_tight_tolerance():
    """J0 = 10, rho = 0.1, r0 = 1.5, p = p0 (Figs. 4.13-4.15) runs to its located stop at tol 1e-8."""
    res = run_indentation(Varga(10.0), r0=1.5, rho=0.1, pressure="constant", tol=1e-8,
                          path_tol=1e-5, dense=False)
    assert res.stop.reason == "local_failure"
    assert abs(res.stop.row["J_max_over_J0"] - 1.0) < 1e-9
    assert res.stop.row["V_over_V0"] < 1.0  # the permeable membrane loses volume (Fig. 4.13)
    # the located displacement agrees with the default-tolerance dense run
    loose = run_indentation(Varga(10.0), r0=1.5, rho=0.1, pressure="constant", dense=False,
                            path_tol=1e-4)
    assert abs(loose.stop.d_bar - res.stop.d_bar) < 1e-6


def test_until_and_profiles_are_exact_states():
    """--until and --profiles-at rows are states computed exactly at those displacements."""
    res = run_indentation(MAT, r0=R0, rho=RHO, until=0.25, profiles_at=(0.1, 0.9), tol=1e-5)
    assert res.stop.reason == "end_reached" and res.stop.d_bar == pytest.approx(0.25, abs=1e-12)
    prof = [r for r in res.rows if r["event"] == "profile"]
    assert len(prof) == 1 and prof[0]["d_bar"] == pytest.approx(0.1, abs=1e-12)
    assert set(res.profiles) == {0.1}
    p = res.profiles[0.1]
    assert np.all(np.diff(p["phi"]) >= -1e-15) and p["phi"][0] == 0.0
    assert any("0.9" in w for w in res.warnings)


def test_a_profile_at_the_end_is_the_end_state():
    """--profiles-at equal to --until: the profile is the end's state, with no warning that it
    "lies beyond the end of the run" (it was lost to the stop, crossed in the same step)."""
    res = run_indentation(MAT, r0=R0, rho=RHO, until=0.1, profiles_at=(0.1,), tol=1e-4)
    assert res.stop.reason == "end_reached" and set(res.profiles) == {0.1}
    assert not any("beyond the end" in w for w in res.warnings)
    last = res.rows[-1]
    p = res.profiles[0.1]
    assert last["d_bar"] == 0.1 and p["phi"][0] == 0.0 and np.all(np.diff(p["phi"]) >= -1e-15)


def test_until_lands_exactly_on_values_that_do_not_round_trip():
    """--until 0.1 ends the run at d/(2 r0) = 0.1 exactly (1 - h_d/(2 r0) would round it)."""
    res = run_indentation(MAT, r0=R0, rho=RHO, until=0.1, tol=1e-4)
    assert res.stop.reason == "end_reached"
    assert res.stop.d_bar == 0.1 and res.rows[-1]["d_bar"] == 0.1


@pytest.mark.parametrize("J0, rho, r0", [(5.0, 0.01, 1.2), (1.05, 0.05, 1.01)])
def test_small_indenters_start_and_reach_a_physical_stop(J0, rho, r0):
    """Small indenters and barely inflated spheres get past first contact to a located stop."""
    res = run_indentation(Varga(J0), r0=r0, rho=rho, dense=False, path_tol=1e-4)
    assert res.stop.reason in ("local_failure", "wrinkling"), res.stop
    assert 0.0 < res.stop.d_bar < 1.0


def test_wrinkling_location_does_not_depend_on_the_path_tolerance():
    """Event functions are refined on the interpolant, so located events do not jitter with
    the mesh: wrinkling of J0 = 1.5, rho = 0.5, r0 = 1.1 (permeable) at two path tolerances."""
    d = [run_indentation(Varga(1.5), r0=1.1, rho=0.5, pressure="constant", dense=False,
                         path_tol=pt, wrinkling="stop").stop for pt in (1e-3, 1e-5)]
    assert [s.reason for s in d] == ["wrinkling", "wrinkling"]
    assert abs(d[0].d_bar - d[1].d_bar) < 1e-7
    assert abs(d[0].row["min_tension"]) < 1e-9


@pytest.mark.parametrize("J0, rho, r0, path_tol, stop", [
    (2.0, 0.01, 1.1, 1e-4, "local_failure"),  # first contact from a rough guess at a loose tol
    (5.0, 0.5, 1.1, 1e-3, "local_failure"),  # no spurious bottomed_out from edge clearances
])
def test_failure_map_corner_cases_reach_their_physical_stop(J0, rho, r0, path_tol, stop):
    """Cases the failure-map measurement found ending wrongly now reach their physical stop."""
    res = run_indentation(Varga(J0), r0=r0, rho=rho, dense=False, path_tol=path_tol)
    assert res.stop.reason == stop, res.stop
    assert all(e.kind != "bottomed_out" for e in res.events)


def test_a_fall_of_d_within_the_path_tolerance_is_no_fold():
    """J0 10, rho 0.01, r0 1.1 at a failure map's path tolerance 1e-2: just after first contact
    the path's states gave d/(2 r0) 3.0e-4 and then 2.4e-4 at a larger lam(0), a "limit point"
    at 2.7e-4; solved at the reporting tolerance d rises, and the path goes on to the local
    failure the dense path at 1e-3 finds.  A real fold (J0 200, rho 1, r0 2) stays one."""
    loose = run_indentation(Varga(10.0), r0=1.1, rho=0.01, dense=False, path_tol=1e-2)
    tight = run_indentation(Varga(10.0), r0=1.1, rho=0.01, dense=False, path_tol=1e-3)
    assert loose.stop.reason == tight.stop.reason == "local_failure"
    assert abs(loose.stop.d_bar - tight.stop.d_bar) < 1e-6
    fold = run_indentation(Varga(200.0), r0=2.0, rho=1.0, dense=False, path_tol=1e-2)
    assert fold.stop.reason == "limit_point" and abs(fold.stop.d_bar - 0.62042) < 1e-4


@pytest.mark.parametrize("J0, rho, r0", [(15.0, 0.1, 1.15), (200.0, 0.9, 2.0)])
def test_a_fold_is_located_alike_at_every_path_tolerance(J0, rho, r0):
    """d_max of a limit point is searched again on states solved at the reporting tolerance:
    from the path's states at a failure map's path tolerance 1e-2 the parabola's vertex was off
    in lam(0) (J0 15, rho 0.1, r0 1.15: 1.3e-6 below the fold; J0 200, rho 0.9, r0 2: 7.5e-6),
    or the largest d sat at the end of the bracket and the search stopped there."""
    loose, tight = (run_indentation(Varga(J0), r0=r0, rho=rho, dense=False, path_tol=pt).stop
                    for pt in (1e-2, 1e-3))
    assert loose.reason == tight.reason == "limit_point"
    assert abs(loose.d_bar - tight.d_bar) < 2e-8


def test_constant_pressure_beyond_the_pressure_maximum_says_why():
    """A permeable sphere inflated past the pressure maximum is flagged: warning, and any solver
    stop names the limit point (J0 = 15: r0* = 1.524)."""
    res = run_indentation(MAT, r0=1.53, rho=0.5, pressure="constant", until=0.01, tol=1e-4)
    assert any("inflation-pressure maximum" in w for w in res.warnings)
    if res.stop.reason == "solver_failure":
        assert "inflation-pressure maximum" in res.stop.message


def test_governing_failure_per_formula():
    """The failure under each formula is the first of local and energy failure (tie: local)."""
    from membrane_cli.core.results import Event, Stop, governing_failure

    stop = Stop("local_failure", 0.66, "")
    events = [Event("energy_failure", 0.0, "corrected", False, True),
              Event("shank_contact", 0.6, None), Event("local_failure", 0.66, None, True)]
    assert governing_failure(events, stop, "corrected") == {"mode": "energy", "d_bar": 0.0}
    assert governing_failure(events, stop, "thesis") == {"mode": "local", "d_bar": 0.66}
    tie = [Event("energy_failure", 0.3, "thesis"), Event("local_failure", 0.3, None, True)]
    assert governing_failure(tie, stop, "thesis")["mode"] == "local"
    assert governing_failure([], Stop("bottomed_out", 0.9), "thesis") == {"mode": "none", "d_bar": None}
    assert governing_failure([], Stop("solver_failure", 0.1), "corrected")["mode"] == "unknown"


def test_main_case_failure_says_what_governs():
    """Main case: the corrected E_p is met by the inflated sphere, the printed one never; local
    failure at 0.66403118 governs under the printed formula (the thesis's reading)."""
    res = run_indentation(MAT, r0=1.5, rho=0.5, dense=False, path_tol=1e-3, tol=1e-6)
    assert res.failure["corrected"] == {"mode": "energy", "d_bar": 0.0}
    assert res.failure["thesis"]["mode"] == "local"
    assert abs(res.failure["thesis"]["d_bar"] - 0.6640311770234) < 1e-6


def test_first_contact_at_the_pressure_maximum_refines_a_decade_at_a_time(monkeypatch):
    """Constant pressure at the inflation-pressure maximum (J0 200: r0 1.50187), where the sphere
    is nearly neutral: the first state at tol 1e-6 straight from the coarse one overshot the node
    cap (a solver failure at first contact); refined 1e-4, 1e-5, 1e-6 in turn it converges.  J0
    15, rho 0.5 does not even so; it converges from a deeper state (``from_above``), and where
    that fails too the message says that the tolerance, not the state, is unreachable."""
    from membrane_cli.core.bvp import SolveFailure
    from membrane_cli.core.path_state import Continuation
    from membrane_cli.core.sphere import inflation_pressure_maximum as r0_pmax

    P = Continuation(Varga(200.0), r0_pmax(Varga(200.0)), 0.05, "constant", 1e-6, 20000)
    pt = P.first_contact(1e-4)
    assert pt.state.tol == 1e-6 and pt.d_bar == pytest.approx(1e-4, rel=1e-9)
    assert pt.row["rms_residual"] < 1e-6
    P = Continuation(Varga(15.0), r0_pmax(Varga(15.0)), 0.5, "constant", 1e-6, 20000)
    pt = P.first_contact(1e-4)
    assert pt.state.tol == 1e-6 and pt.d_bar == pytest.approx(1e-4, rel=1e-9)
    assert pt.row["rms_residual"] < 1e-6

    def fails(*a, **k):
        raise SolveFailure(1, "no way from above")

    monkeypatch.setattr(P, "from_above", fails)
    with pytest.raises(SolveFailure, match="converges at tol 0.001 but not at 1e-06"):
        P.first_contact(1e-4)


def test_every_layout_is_contiguous_regions_that_cover_its_rows_once():
    """The regions read their rows as slices (model._rows): each layout's regions must be runs
    of consecutive rows that together hold every state exactly once; a run that is not one is
    refused."""
    from membrane_cli.core import model as M

    for lay in (M.LAYOUT3, M.LAYOUT4, M.LAYOUT3W, M.LAYOUT4W):
        regions = [r for r in (lay.cap, lay.shank, lay.free, lay.zone, lay.outer, lay.base) if r]
        rows = sorted(i for r in regions for i in r)
        assert rows == list(range(lay.n))
        y = np.arange(lay.n * 3.0).reshape(lay.n, 3)
        for r in regions:
            np.testing.assert_array_equal(y[M._rows(r)], y[list(r)])
    with pytest.raises(ValueError, match="contiguous"):
        M._rows((0, 2, 3))
