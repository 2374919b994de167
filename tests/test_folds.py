"""A fold in d (``limit_point``) checked against an independent computation (issue 16).

A path that reaches a maximum of the indenter displacement d before any event stops there: under
displacement control no equilibrium lies nearby at a larger d, and the membrane would snap.  The
fold is located by the ``solve_bvp`` core alone, so it is checked here with the DOP853 shooting
reference (:mod:`membrane_cli.baselines.dop853`, which shares nothing with the core but the
material): next to the fold, on the path's side, DOP853 reproduces the core's state at the core's
d; just above the located d_max Newton finds no state from the fold state or from that one.

Cases: J0 15, rho 0.01, r0 1.2 (a nearly point indenter on the thesis's failure-map grid, whose
fold the failure map reports in place of the local failure the path reached before the stop
existed); J0 200, rho 0.9, r0 2 (a fold value that moved under heuristic changes, 0.6291 against
0.6187); J0 50, rho 0.9, r0 2 (a dense run whose long step passed the fold at 0.6676 onto another
branch that folded at 0.8125); J0 15, rho 0.2, r0 1.3 (a dense step that passed the fold at 0.43024 and came down
the far side, still above its start, to local failure at 0.42995, which was reported).
"""

from __future__ import annotations

import math

import pytest

from membrane_cli.baselines.dop853 import ivp_state
from membrane_cli.core.continuation import Continuation, Point, full_params, run_indentation
from membrane_cli.core.materials import Varga
from membrane_cli.errors import SolverError

#: relative distance in d above the located fold at which DOP853 is asked for a state
ABOVE = 2e-4

#: (J0, rho, r0, d_max/(2 r0) of a tight run (tol 1e-8, path tol 1e-6), tol, dense, next, tol_next):
#: the run at ``tol`` must find d_max within D_MAX_ERR[tol] of it.  ``next`` is the distance in
#: lam(0)/r0 from the fold (towards the path's side) of the core's state that DOP853 must
#: reproduce, solved at ``tol_next``.  Far enough from the fold for a regular Newton problem (at
#: the fold its Jacobian is singular; the fold of rho 0.01 is flat, and at 0.02 from it Newton
#: still stalls at a residual of 1e-9, so 0.1 at tol 1e-8), and short of the turn of lam(0) that
#: J0 200, rho 0.9 has 0.05 before its fold
CASES = [(15.0, 0.01, 1.2, 0.0505697177, 1e-6, False, 0.1, 1e-8),
         (200.0, 0.9, 2.0, 0.6291097323, 1e-3, True, 0.01, 1e-6),
         (50.0, 0.9, 2.0, 0.6676466192, 1e-3, True, 0.02, 1e-6),
         (15.0, 0.2, 1.3, 0.4302360618, 1e-6, True, 0.1, 1e-8)]
#: how far a fold located on states at the tolerance lies from the tight one: at tol 1e-6 1.1e-9
#: at most here, at tol 1e-3 2.7e-6 and 4.6e-6 (J0 50 and 200)
D_MAX_ERR = {1e-6: 1e-8, 1e-3: 1e-5}


def shooting_x(row: dict, r0: float):
    """DOP853 unknowns (phi_c1, phi_c2, lam0, lampi, p) of a core row (volume control)."""
    return [row["phi_c1_bar"] * math.pi, row["phi_c2_bar"] * math.pi, row["lambda_0_bar"] * r0,
            row["lambda_pi_bar"] * r0, row["p"]]


@pytest.mark.parametrize("J0, rho, r0, d_max, tol, dense, step, tol_next", CASES)
def test_a_located_fold_is_a_maximum_of_d_for_an_independent_solver(J0, rho, r0, d_max, tol, dense, step,
                                                                     tol_next):
    """DOP853 shooting agrees with the core's state next to its fold and finds none just above d_max."""
    mat = Varga(J0)
    res = run_indentation(mat, r0=r0, rho=rho, pressure="volume", tol=tol, path_tol=1e-3, dense=dense,
                          keep_states=True)
    assert res.stop.reason == "limit_point", res.stop.message
    assert res.stop.d_bar == pytest.approx(d_max, abs=D_MAX_ERR[tol])
    if J0 == 50.0:  # the long dense step that jumped to another branch did so without a warning
        assert not res.warnings, res.warnings
    fold, st = res.rows[-1], res.states[-1]
    side = math.copysign(1.0, res.rows[-2]["lambda_0_bar"] - fold["lambda_0_bar"])
    P = Continuation(mat, r0, rho, "volume", tol_next, 20000)
    pt = Point(st, fold, fold["d_bar"], fold["lambda_0_bar"])
    near = P.solve("lambda_0", pt.l_bar + side * step, st.x, st.y, full_params(pt), max_nodes=20000)
    assert near.d_bar < d_max
    got = ivp_state(mat, r0=r0, rho=rho, d_bar=near.d_bar, guess=shooting_x(near.row, r0), tol=1e-10)
    assert got.lam0 / r0 == pytest.approx(near.l_bar, abs=1e-5)
    assert got.F / r0 == pytest.approx(near.row["F_bar"], abs=1e-5)
    for row in (fold, near.row):
        with pytest.raises(SolverError):
            ivp_state(mat, r0=r0, rho=rho, d_bar=d_max * (1 + ABOVE), guess=shooting_x(row, r0), tol=1e-10)


def test_an_event_crossed_and_back_within_a_long_step_is_seen_at_its_middle():
    """PathRun.crossed_and_back: a function at or below zero at the middle state of a step and
    above zero at both ends means an event the step passed twice (the step is then cut); an
    energy event already recorded, or one below zero at an end, is not that."""
    from types import SimpleNamespace

    from membrane_cli.core.path_run import PathRun

    run = PathRun(SimpleNamespace(), SimpleNamespace(recorded_energy={"energy_failure:corrected"}),
                  tol=1e-6, dense=True, stop_on_energy=False, stop_at_shank=False, max_steps=10)
    run.g_cur = {"wrinkling": 0.2, "local_failure": 0.5, "energy_failure:corrected": 0.1}
    end = {"wrinkling": 0.1, "local_failure": 0.4, "energy_failure:corrected": 0.3}
    assert not run.crossed_and_back({"wrinkling": 0.05, "local_failure": 0.45}, end)
    assert run.crossed_and_back({"wrinkling": -1e-3, "local_failure": 0.45}, end)
    assert run.crossed_and_back({"wrinkling": 0.05, "local_failure": 0.0}, end)
    assert not run.crossed_and_back({"energy_failure:corrected": -0.2}, end)  # recorded already
    assert not run.crossed_and_back({"wrinkling": -1e-3}, {**end, "wrinkling": -2e-3})  # crossed


def test_a_fold_before_local_failure_under_constant_pressure_is_the_stop():
    """J0 15, rho 0.05, r0 1.5, constant pressure: the path folds at d/(2 r0) 0.184942619 with
    max J/J0 0.953 and fails locally only on the far side (0.18491), which a dense step over the
    fold reported at every tolerance.  The fold must be the stop, and a maximum of d: states
    solved directly at lam(0) 0.02 either side of it (tol 1e-8) lie lower in d."""
    mat = Varga(15.0)
    res = run_indentation(mat, r0=1.5, rho=0.05, pressure="constant", tol=1e-6, path_tol=1e-3,
                          keep_states=True)
    assert res.stop.reason == "limit_point", res.stop.message
    assert res.stop.d_bar == pytest.approx(0.184942619, abs=1e-8)  # tol 1e-8, path tol 1e-6
    fold, st = res.rows[-1], res.states[-1]
    assert fold["J_max_over_J0"] == pytest.approx(0.953, abs=1e-3)
    assert all(e.kind != "local_failure" for e in res.events)
    P = Continuation(mat, 1.5, 0.05, "constant", 1e-8, 20000)
    pt = Point(st, fold, fold["d_bar"], fold["lambda_0_bar"])
    for side in (-1.0, 1.0):
        q = P.solve("lambda_0", pt.l_bar + side * 0.02, st.x, st.y, full_params(pt), cold=True)
        assert q.d_bar < res.stop.d_bar - 1e-6


def test_a_step_in_lam0_whose_d_peaks_inside_it_passed_a_fold():
    """PathRun.folds_within: the quadratic through the state before the step, its start and its
    end peaks inside the step above both ends (J0 15, rho 0.2, r0 1.3, the dense step that
    passed the fold: lam(0)/r0 2.356, 2.495, 2.979 at d/(2 r0) 0.426563, 0.428620, 0.429952);
    a concave rise that peaks beyond the step, a step in d and a fall of d are not that."""
    from types import SimpleNamespace

    from membrane_cli.core.path_run import PathRun

    def pt(l_bar, d_bar):
        return SimpleNamespace(l_bar=l_bar, d_bar=d_bar)

    run = PathRun(SimpleNamespace(tol=1e-6), SimpleNamespace(), tol=1e-6, dense=True,
                  stop_on_energy=False, stop_at_shank=False, max_steps=10)
    run.prev, run.cur = pt(2.356252, 0.426563020), pt(2.494546, 0.428620258)
    assert run.folds_within(pt(2.979218, 0.429952315), "lambda_0")
    assert not run.folds_within(pt(2.979218, 0.429952315), "d")
    assert not run.folds_within(pt(2.6, 0.4297), "lambda_0")  # still rising at its end
    assert not run.folds_within(pt(2.979218, 0.4280), "lambda_0")  # a fall: falls_back's
    run.mid = pt(2.7369, 0.4301500)  # a long step's middle state decides where it exists
    assert run.folds_within(pt(2.979218, 0.429952315), "lambda_0")
    run.mid = pt(2.7369, 0.4293)
    assert not run.folds_within(pt(2.979218, 0.429952315), "lambda_0")


def test_a_step_onto_the_mirror_branch_next_to_the_neutral_sphere_is_no_fold():
    """Varga J0 1000, rho 0.001, r0 1.5 (3.7e-4 below the inflation-pressure maximum), constant
    pressure: the path leaves first contact with lam(0) - r0 ~ d^2, and at the same lam(0) lies
    a mirror state with d < 0.  Steps in lam(0) converged there, and a "limit point" was
    located between the branches wherever the step happened to land: d/(2 r0) 0.00061, 0.00167,
    0.00109 at tol 1e-3, 1e-6, 1e-8.  The path goes on rising to its fold at 0.0134712538 (tol
    1e-6 and 1e-8 agree to 4e-10); DOP853 shooting, which shares nothing with the core but the
    material, reproduces the core's state at d/(2 r0) 0.005, far past the old stops."""
    mat = Varga(1000.0)
    res = run_indentation(mat, r0=1.5, rho=0.001, pressure="constant", tol=1e-3)
    assert res.stop.reason == "limit_point", res.stop.message
    assert res.stop.d_bar == pytest.approx(0.0134712538, abs=5e-6)
    d = [row["d_bar"] for row in res.rows]
    assert min(d) >= 0.0 and all(b >= a for a, b in zip(d, d[1:]))
    row = min(res.rows, key=lambda r: abs(r["d_bar"] - 0.005))
    assert abs(row["d_bar"] - 0.005) < 1e-3
    x = [row["phi_c1_bar"] * math.pi, row["phi_c2_bar"] * math.pi, row["lambda_0_bar"] * 1.5,
         row["lambda_pi_bar"] * 1.5]
    got = ivp_state(mat, r0=1.5, rho=0.001, d_bar=row["d_bar"], pressure="constant", guess=x, tol=1e-10)
    assert got.lam0 / 1.5 == pytest.approx(row["lambda_0_bar"], abs=1e-4)
    assert got.F / 1.5 == pytest.approx(row["F_bar"], rel=5e-3)


def test_a_bottoming_out_the_tolerance_does_not_resolve_repeats_the_run_tighter():
    """Varga J0 5, rho 0.001, constant pressure at the inflation-pressure maximum (a neutral
    sphere): at tol 1e-3 the states next to first contact scatter by 1e-5 R, and the free
    membrane "touched" the support at d/(2 r0) 0.000214.  Solved again at tol 1e-5 the same
    state clears it, so the run is repeated at tol 1e-4 and ends where tol 1e-6 and 1e-8 do
    (local failure at 0.013372, the stress matrix), saying why."""
    from membrane_cli.core.sphere import inflation_pressure_maximum

    mat = Varga(5.0)
    res = run_indentation(mat, r0=float(inflation_pressure_maximum(mat)), rho=0.001, pressure="constant",
                          tol=1e-3)
    assert res.stop.reason == "local_failure", res.stop.message
    assert res.stop.d_bar == pytest.approx(0.0133724, abs=2e-5)
    assert res.params["tol"] == 1e-4 and res.params["path_tol"] == 1e-4
    assert any("repeated at tol 0.0001" in w and "clears it" in w for w in res.warnings)


def test_a_repeated_run_tightens_the_tolerance_whose_state_was_noise():
    """Unresolved.tightened: a noisy path state (solved at the path tolerance) tightens the path
    a decade and the reporting tolerance only down to it; a noisy reported state (solved at the
    reporting tolerance, below the path's) tightens both a decade."""
    from membrane_cli.core.path_run import Unresolved

    def at(tol):
        return Unresolved.overlap(2e-4, -1e-5, 1e-12, tol, tol * 1e-2)

    assert at(1e-3).tightened(1e-6, 1e-3) == pytest.approx((1e-6, 1e-4))
    assert at(1e-3).tightened(1e-3, 1e-3) == pytest.approx((1e-4, 1e-4))
    assert at(1e-6).tightened(1e-6, 1e-3) == pytest.approx((1e-7, 1e-4))


def test_a_solver_failure_at_a_loose_path_tolerance_repeats_the_run_tighter():
    """J0 15, rho 0.001, r0 1.01 (volume) at a failure map's path tol 1e-2 failed (a singular
    Jacobian at d/(2 r0) 0.0387); the run is repeated at path tol 1e-3, which reaches the fold
    that the dense run at path tol 1e-6 finds (0.0395298511), and says so."""
    res = run_indentation(Varga(15.0), r0=1.01, rho=0.001, pressure="volume", tol=1e-6, path_tol=1e-2,
                          dense=False)
    assert res.stop.reason == "limit_point", res.stop.message
    assert res.stop.d_bar == pytest.approx(0.0395298511, abs=1e-8)
    assert res.params["path_tol"] == 1e-3
    assert "solver failure" in res.warnings[0] and "repeated at path tol 0.001" in res.warnings[0]


def test_a_fall_of_d_with_no_maximum_at_the_reporting_tolerance_is_no_fold():
    """The neo-Hookean membrane, rho 0.01, r0 1.1 (volume) at a failure map's path tol 1e-2:
    the path stepped back in lam(0) just after first contact (its states' lam(0) that noisy),
    so d fell, and tight solves confirmed the fall (d rises with lam(0)); the fold search then
    walked outward to its step limit and reported its last state as a limit point at d/(2 r0)
    0.00038.  A search that brackets no maximum now fails, and the run is repeated at path tol
    1e-3, which reaches the stretch limit of a tol 1e-8 run (0.0811538967)."""
    from membrane_cli.core.materials import NeoHookean

    res = run_indentation(NeoHookean(), r0=1.1, rho=0.01, pressure="volume", tol=1e-6, path_tol=1e-2,
                          dense=False)
    assert res.stop.reason == "stretch_limit", res.stop.message
    assert res.stop.d_bar == pytest.approx(0.0811538967, abs=1e-8)
    assert "no fold found at tol 1e-06" in res.warnings[0]


@pytest.mark.parametrize("J0, rho, r0, pressure, reason, d_bar", [
    # the zone model's first states fell by 1.7e-5 within a step, and rise at tol 1e-5
    (50.0, 0.01, 1.001, "constant", "slack_meridian", 0.00641415),
    # a fall the tighter solves confirm, but d rises beyond it: no fold that tol 1e-3 resolves
    (15.0, 0.2, 1.1, "volume", "limit_point", 0.6159354),
])
def test_a_fall_of_d_next_to_wrinkling_onset_that_tol_1e3_does_not_resolve_repeats_the_run(
        J0, rho, r0, pressure, reason, d_bar):
    """At tol 1e-3 (path tol the same) the wrinkled zone's first states fell back in d within a
    step next to its onset, and the run stopped at a "limit point" there (0.00351, 0.43473) or
    failed to locate one; tol 1e-6 runs reach a slack meridian at 0.00641415 and a fold at
    0.6159354.  Such a fall is weighed by solving its states at a hundredth of the tolerance,
    and where it is not resolved the run is repeated at tol 1e-4, which a warning says."""
    res = run_indentation(Varga(J0), r0=r0, rho=rho, pressure=pressure, tol=1e-3, path_tol=1e-3,
                          dense=True)
    assert res.stop.reason == reason, res.stop.message
    assert res.stop.d_bar == pytest.approx(d_bar, abs=1e-6)
    assert res.params["tol"] == pytest.approx(1e-4) and res.params["path_tol"] == pytest.approx(1e-4)
    assert any("the path fell back in d" in w and "repeated at tol 0.0001" in w for w in res.warnings)


@pytest.mark.parametrize("r0, d_max", [(1.315, 0.0390073472), (1.32, 0.0386462683)])
def test_a_fold_whose_fall_of_d_is_within_the_path_tolerances_noise_is_the_stop(r0, d_max):
    """J0 15, rho 0.01 at a failure map's path tol 1e-2: the loose states' d fell by 7.4e-6 over
    the step that crossed local failure (FOLD_NOISE x 1e-2 = 1e-5 is taken as noise), and local
    failure was reported at 0.0389967, past the fold (lam(0)/r0 2.945 against 2.858).  The fall
    is weighed at the reporting tolerance (PathRun.turned_unseen) and the fold is the stop.
    d_max: the curve method's fold on the step-0.005 grid; the path at path tol 1e-3 and 1e-4
    gives the same to 1e-9."""
    res = run_indentation(Varga(15.0), r0=r0, rho=0.01, tol=1e-6, path_tol=1e-2, dense=False)
    assert res.stop.reason == "limit_point", res.stop.message
    assert res.stop.d_bar == pytest.approx(d_max, abs=1e-8)
    tighter = run_indentation(Varga(15.0), r0=r0, rho=0.01, tol=1e-6, path_tol=1e-4, dense=False)
    assert tighter.stop.reason == "limit_point"
    assert res.stop.d_bar == pytest.approx(tighter.stop.d_bar, abs=1e-8)


def test_a_fold_whose_peak_inside_a_rising_step_is_within_the_noise_is_the_stop():
    """J0 12, rho 0.15, r0 1.1 at a failure map's path tol 1e-2 (found by the curve method's
    cross-check): the step in lam(0) from lam(0)/r0 3.008 to 3.158 rose in d, its quadratic
    peaked at 3.134 only 8e-6 above its ends (below FOLD_NOISE x 1e-2), and local failure was
    reported at 3.149, past the fold at 3.143, d 3.8e-7 below d_max.  The peak is weighed at the
    reporting tolerance (PathRun.turned_unseen): the fold is the stop, as at path tol 1e-4 and
    for the curves (0.5278884690)."""
    res = run_indentation(Varga(12.0), r0=1.1, rho=0.15, tol=1e-6, path_tol=1e-2, dense=False)
    assert res.stop.reason == "limit_point", res.stop.message
    tighter = run_indentation(Varga(12.0), r0=1.1, rho=0.15, tol=1e-6, path_tol=1e-4, dense=False)
    assert tighter.stop.reason == "limit_point"
    assert res.stop.d_bar == pytest.approx(tighter.stop.d_bar, abs=1e-8)
    assert res.stop.d_bar == pytest.approx(0.5278884690, abs=1e-8)
    assert not any(e.kind == "local_failure" for e in res.events)


def test_constant_pressure_at_the_pressure_maximum_keeps_the_wide_node_cap():
    """Varga J0 1000, rho 0.001, constant pressure at the inflation-pressure maximum, tol 1e-3:
    next to the neutral sphere the steps near first contact grow their meshes more than
    fourfold, and with the failure maps' node cap (4 times the guess, ``NODE_GROWTH_VOLUME``)
    the path took other steps and located a "fold" at d/(2 r0) 4.8e-4 (J0 50, rho 0.2: a
    bottoming out at 3e-4 instead of the fold at 0.547).  Under constant pressure the cap is
    NODE_GROWTH, and the path rises to the fold where tol 1e-6 puts it (0.01372)."""
    from membrane_cli.core import path_state
    from membrane_cli.core.sphere import inflation_pressure_maximum

    assert path_state.NODE_GROWTH_VOLUME < path_state.NODE_GROWTH
    mat = Varga(1000.0)
    res = run_indentation(mat, r0=float(inflation_pressure_maximum(mat)), rho=0.001, pressure="constant",
                          tol=1e-3)
    assert res.stop.reason == "limit_point", res.stop.message
    assert res.stop.d_bar == pytest.approx(0.013716, abs=5e-5)
