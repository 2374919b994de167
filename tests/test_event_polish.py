"""An event's first state at the reporting tolerance, from a path state (issue 12): on the path
state's mesh refined for the tolerance (bvp.refined_mesh), in as few solve_bvp calls as it needs."""

from __future__ import annotations

import pytest

from membrane_cli.core import bvp_swaps
from membrane_cli.core.bvp import refined_mesh
from membrane_cli.core.continuation import Continuation, full_params
from membrane_cli.core.materials import Varga

#: slack meridian d/(2 r0) of barely inflated spheres (volume), by runs at tol 1e-8 and path tol
#: 1e-6 (11-12 s each); runs at tol 1e-6 and path tol 1e-3 to 5e-3 agree within 4e-9
SLACK_J2_RHO02_R1001 = 0.0118128786
SLACK_J5_RHO005_R1001 = 0.0077249680


@pytest.fixture(scope="module")
def path_state():
    """The main case at d/(2 r0) = 0.3 solved at the path tolerance 1e-3, and its Continuation."""
    P = Continuation(Varga(15.0), 1.5, 0.5, "volume", 1e-3, 20000)
    pt = P.first_contact(1e-3)
    for d in (0.01, 0.05, 0.15, 0.3):
        pt = P.solve("d", d, pt.state.x, pt.state.y, full_params(pt))
    return P, pt


def _tight(P, pt, x, monkeypatch):
    """The state at pt's d at tol 1e-6 from pt interpolated onto mesh x; (point, solve_bvp calls)."""
    calls = []
    real = bvp_swaps.solve_bvp

    def counted(*args, **kw):
        calls.append(kw.get("max_nodes"))
        return real(*args, **kw)

    monkeypatch.setattr(bvp_swaps, "solve_bvp", counted)
    got = P.solve("d", pt.d_bar, x, pt.state.sol(x), full_params(pt), tol=1e-6)
    return got, len(calls)


def test_an_event_state_converges_on_its_refined_mesh_in_one_call(path_state, monkeypatch):
    """The refined mesh resolves the tighter tolerance (margin 16 on the h^4 estimate): one
    solve_bvp call, no node added (at margin 4 the mesh was short and a refining round followed)."""
    P, pt = path_state
    x = refined_mesh(pt.state, 1e-6)
    got, n = _tight(P, pt, x, monkeypatch)
    assert n == 1
    assert got.state.x.size == x.size
    assert got.state.rms_max <= 1e-6


def test_a_mesh_short_of_the_tolerance_is_refined_after_one_newton_pass(path_state, monkeypatch):
    """On a mesh too coarse for 1e-6 (refined for a residual 4 times the tolerance), Newton alone
    converges to within 10 tol, and the mesh is refined at once: two calls (a second Newton pass
    on the same mesh only repeated the first), the same state as from the finer mesh."""
    P, pt = path_state
    fine, _ = _tight(P, pt, refined_mesh(pt.state, 1e-6), monkeypatch)
    got, n = _tight(P, pt, refined_mesh(pt.state, 1e-6, margin=0.25), monkeypatch)
    assert n == 2
    assert got.state.rms_max <= 1e-6
    for key in ("p", "F_bar", "phi_c1_bar", "lambda_0_bar"):
        assert got.row[key] == pytest.approx(fine.row[key], rel=1e-6), key


def test_an_event_the_new_models_first_state_crossed_is_located_and_polished():
    """The main case at a failure map's path tolerance 1e-2: the shank model's first state lies
    past local failure (3.3e-5 after shank contact).  The failure is located between that state
    and one of the shank model nearer the switch and polished at tol 1e-6; it was reported at
    the first state itself, at the path tolerance, 3.5e-6 past the failure (0.6640346441)."""
    from membrane_cli.core.continuation import run_indentation

    res = run_indentation(Varga(15.0), r0=1.5, rho=0.5, tol=1e-6, path_tol=1e-2, dense=False)
    assert res.stop.reason == "local_failure"
    assert res.stop.d_bar == pytest.approx(0.6640311770234, abs=5e-9)  # the tight reference
    assert res.stop.row["tol"] == 1e-6
    kinds = [e.kind for e in res.events]
    assert kinds[-2:] == ["shank_contact", "local_failure"]
    assert res.events[-2].d_bar < res.stop.d_bar


def test_a_polish_whose_root_lies_past_the_bracket_fails_instead_of_reporting_its_end():
    """The path tolerance's root of g = 0.5 - x (seen as 0.2 at 0 and -0.01 at 0.4) is 0.39, but
    at the reporting tolerance g is still 0.1 at the bracket's end: the secant, clamped to the
    bracket, stood still at its end, which was taken for convergence and returned (J0 5,
    rho 0.05, r0 1.001 at path tol 5e-3 reported its slack meridian 1e-5 early so)."""
    from membrane_cli.core.bvp import SolveFailure
    from membrane_cli.core.locate import _polish

    with pytest.raises(SolveFailure, match="not bracketed"):
        _polish(lambda x: 0.5 - x, 0.39, 0.0, 0.2, 0.4, -0.01, 1e-14, "slack_meridian", 1e-6)
    # a root inside the bracket is polished as before
    assert _polish(lambda x: 0.35 - x, 0.39, 0.0, 0.2, 0.4, -0.01, 1e-14, "slack_meridian",
                   1e-6) == pytest.approx(0.35, abs=1e-12)


def test_an_event_not_bracketed_at_the_reporting_tolerance_repeats_the_run_tighter(monkeypatch):
    """J0 5, rho 0.05, r0 1.001 (volume) at path tol 5e-3 (the path tolerance cap lifted): the
    slack meridian at tol 1e-6 lies past the step that crossed it at 5e-3, so its polish fails
    and the run is repeated at path tol 5e-4, which finds it where a tol 1e-8 run does."""
    from membrane_cli.core import continuation

    monkeypatch.setattr(continuation, "PATH_TOL_PER_STRAIN", 10.0)
    res = continuation.run_indentation(Varga(5.0), r0=1.001, rho=0.05, tol=1e-6, path_tol=5e-3,
                                       dense=False)
    assert res.stop.reason == "slack_meridian", res.stop.message
    assert res.stop.d_bar == pytest.approx(SLACK_J5_RHO005_R1001, abs=1e-8)
    assert res.params["path_tol"] == pytest.approx(5e-4)
    assert "not bracketed at tol 1e-06" in res.warnings[0]


def test_a_barely_inflated_sphere_caps_the_path_tolerance_at_its_strain():
    """J0 2, rho 0.2, r0 1.001 at a failure map's path tol 1e-2 ended at a wrinkled_contact at
    d/(2 r0) 0.00726 (the zone model's steps failed at that tolerance): the path tolerance is at
    most r0 - 1 = 1e-3, and the run reaches the slack meridian of a tol 1e-8 run."""
    from membrane_cli.core.continuation import run_indentation

    res = run_indentation(Varga(2.0), r0=1.001, rho=0.2, tol=1e-6, path_tol=1e-2, dense=False)
    assert res.params["path_tol"] == pytest.approx(1e-3)
    assert res.stop.reason == "slack_meridian", res.stop.message
    assert res.stop.d_bar == pytest.approx(SLACK_J2_RHO02_R1001, abs=1e-8)


def test_the_tip_at_the_support_is_located_on_its_height_not_on_the_flat_gap_slack():
    """Bottoming out by the indenter's tip: the event function min(h_d, min_gap + slack)/r0 is
    flat at the slack (1e-5/r0) until the tip is that near the support, and the Illinois search
    crept along it (J0 5, rho 1, r0 1.05 at path tol 1e-2: 37 solves in one polish, 107 in the
    run).  The search uses the tip's height, of the same sign: the same root in a few solves."""
    from membrane_cli.core.continuation import run_indentation

    res = run_indentation(Varga(5.0), r0=1.05, rho=1.0, tol=1e-6, path_tol=1e-2, dense=False)
    assert res.stop.reason == "bottomed_out"
    assert res.stop.d_bar == pytest.approx(1.0, abs=1e-9)
    assert abs(res.stop.row["h_d"]) <= 1e-9
    assert res.timings["n_solves"] <= 80  # 46 now


def _tip_case(**kw):
    from membrane_cli.core.continuation import run_indentation

    return run_indentation(Varga(15.0), r0=1.2, rho=1.0, tol=1e-6, path_tol=1e-2, dense=False, **kw)


def test_the_tip_at_the_support_is_landed_on_in_d_at_exactly_one():
    """The tip's height is linear in d, h_d = 2 r0 (1 - d/(2 r0)), so its root is d/(2 r0) = 1
    exactly: one solve at the reporting tolerance under d control.  The path reaches the
    support under lam(0) control (J0 15, rho 1, r0 1.2), where the search took four
    path-tolerance solves and the polish three, and stopped at 1 + 2.4e-15."""
    res = _tip_case()
    assert res.stop.reason == "bottomed_out"
    assert res.stop.d_bar == 1.0
    assert res.stop.row["h_d"] == 0.0
    assert res.events[0].kind == "energy_failure"
    assert res.events[0].d_bar == pytest.approx(0.76878057, abs=1e-7)
    assert res.timings["n_solves"] <= 51  # 49 now, 55 in lam(0)


def test_the_tip_is_searched_in_the_steps_control_where_its_solve_at_one_fails(monkeypatch):
    """If the state at d/(2 r0) = 1 does not converge, the root of the tip's height is searched
    in lam(0) as before: the same stop within the search's tolerance."""
    from membrane_cli.core import path_state
    from membrane_cli.core.bvp import SolveFailure

    real = path_state.Continuation.solve
    refused = []

    def no_state_at_one(self, control, value, *args, **kw):
        if control == "d" and value == 1.0:
            refused.append(value)
            raise SolveFailure(3, "refused by the test")
        return real(self, control, value, *args, **kw)

    monkeypatch.setattr(path_state.Continuation, "solve", no_state_at_one)
    res = _tip_case()
    assert refused
    assert res.stop.reason == "bottomed_out"
    assert res.stop.d_bar != 1.0 and res.stop.d_bar == pytest.approx(1.0, abs=1e-9)
    assert abs(res.stop.row["h_d"]) <= 1e-9


def test_solver_failure_repeat_never_runs_at_the_same_path_tolerance_again(monkeypatch):
    """r0 - 1 = 1e-5 caps the path tolerance at 1.0000000000065512e-05; its tenth rounds above
    tol 1e-6, and a second repeat said it ran "at path tol 1e-06" after a run at 1e-06.  Every
    repeat must be at a path tolerance below the one before, and none at tol twice."""
    from membrane_cli.core import continuation as C
    from membrane_cli.core import results as R
    from membrane_cli.core.materials import Varga
    from membrane_cli.core.results import Stop

    seen = []

    def failing(P, rec, **kw):
        seen.append(P.tol)
        return Stop(R.SOLVER_FAILURE, 0.0, "first contact: forced")

    monkeypatch.setattr(C, "_follow", failing)
    res = C.run_indentation(Varga(15.0), r0=1.00001, rho=0.5, tol=1e-6, path_tol=1e-3)
    assert res.stop.reason == R.SOLVER_FAILURE
    assert len(seen) == 2 and seen[0] == pytest.approx(1e-5) and seen[1] == 1e-6
    repeats = [w for w in res.warnings if "so the run was repeated" in w]
    assert len(repeats) == 1 and "repeated at path tol 1e-06" in repeats[0]


def test_least_finds_the_minimum_of_a_function_along_the_control():
    """locate.least (successive parabolas, one solve each): a parabola's vertex from its three
    states at once; a non-parabolic dip (the slack meridian's is steeper on one side) to its
    LEAST_STEP, its value within curvature x step^2; three states with no minimum between them
    step beyond the lower end until there is one."""
    import math

    from membrane_cli.core.locate import LEAST_STEP, least

    solves = []

    def solve(x, near):
        solves.append(x)
        return x  # a "state" is its control value here

    def parabola(x):
        return 3.0 * (x - 0.331) ** 2 - 6e-4

    x, g, _ = least(parabola, solve, {0.30: 0.30, 0.36: 0.36, 0.42: 0.42}, 0.33)
    assert x == pytest.approx(0.331, abs=1e-12) and g == pytest.approx(-6e-4, abs=1e-12)
    assert len(solves) <= 2

    def dip(x):
        return math.exp(8.0 * (x - 0.334)) - 8.0 * (x - 0.334) - 1.0 - 6.4e-4

    solves.clear()
    x, g, _ = least(dip, solve, {0.30: 0.30, 0.37: 0.37, 0.44: 0.44}, 0.33)
    assert abs(x - 0.334) < 10 * LEAST_STEP * 0.33 and g == pytest.approx(-6.4e-4, abs=1e-6)
    solves.clear()
    x, g, _ = least(parabola, solve, {0.40: 0.40, 0.45: 0.45, 0.50: 0.50}, 0.45)
    assert x == pytest.approx(0.331, abs=1e-9) and solves and min(solves) < 0.40
