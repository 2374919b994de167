"""Stress subset of issue 7 (marker ``stress``): the corners of the matrix of membrane_cli/devtools/stress.py.

Corners: the smallest and largest J0 (1.05, 200), the smallest rho (0.01) and rho at its maximum
min(J0 - 1, 1), r0 near 1 (1.01) and at the inflation-pressure maximum, both pressure modes, at
the loose tolerance 1e-3; and the tight tolerance 1e-8 at the corners that reach far into the
path (rho at its maximum).  Cases run two at a time in forked processes with a wall-time cap, as
in the full matrix (``.venv/bin/python benchmarks/stress_matrix.py``), and are judged by the same
rules (imported from that module, so the rules are one):

* every case ends in a located physical stop or a named solver stop with a message: no exception,
  no timeout, no crashed worker;
* every converged row is checked (first-integral spread, volume error, boundary residual, the
  dE/dd balance with its neighbour) and either passes or is flagged in its row.

Issue 16 adds one case from each failure it reported, each asserted to end in its physical stop
(:data:`ISSUE16`), and a property checked on every case's table: the path is monotone (never
back in d, so monotone in arclength) and never has d < 0.

Run only these with ``.venv/bin/pytest -q -m stress``; CI runs them with the rest (under 5 min on
2 cores).
"""

from __future__ import annotations

import math

import pytest

from membrane_cli.core.results import STOP_REASONS
from membrane_cli.devtools import stress as sm

pytestmark = pytest.mark.stress

#: per-case wall-time cap of the subset, s (the slowest corner takes ~1 min on one core)
CAP_S = 240.0


#: one case from each failure issue 16 reported, and the physical stop it must end in:
#: first contact of a barely inflated sphere under a tiny indenter ("singular Jacobian" after
#: 15 s), a path that ran backwards to d < 0 (a fold in d), a time-out at the same corner, the
#: slow neo-Hookean main case, and a constant-pressure sphere past the pressure maximum
ISSUE16 = {
    sm.Case(200.0, 0.01, 1.01, "1.01", "volume", 1e-3): "slack_meridian",
    sm.Case(200.0, 1.0, 2.0, "2", "volume", 1e-3): "limit_point",
    sm.Case(200.0, 0.9, 2.0, "2", "volume", 1e-3): "limit_point",
    sm.Case(math.nan, 0.5, 1.5, "1.5", "volume", 1e-3, sm.NEO): "bottomed_out",
    sm.Case(200.0, 1.0, 2.0, "2", "constant", 1e-3): "unstable_sphere",
    # the pole of a neo-Hookean membrane under a tiny indenter stretched without bound until the
    # mesh exceeded its node cap (24 solver failures at tol 1e-3, 15 s each)
    sm.Case(math.nan, 0.01, 1.5, "1.5", "volume", 1e-3, sm.NEO): "stretch_limit",
    # the wrinkled zone of a barely inflated sphere under the tiniest indenter failed to open
    # ("singular Jacobian"): now it opens 1000 x 1e-4 of a step past onset
    sm.Case(200.0, 0.001, 1.01, "1.01", "volume", 1e-3): "limit_point",
    # a wrinkled step crossed shank contact, local failure and bottoming out; locating the shank
    # met a singular Jacobian, the free membrane already touching the support.  Then bottomed
    # out at 0.6127 (the free membrane grazes the support from 0.52); since dense runs step at
    # most MAX_STEP, local failure at 0.634528, as at tol 1e-6 and 1e-8 (0.6345253)
    sm.Case(1.5, 0.2, 1.01, "1.01", "volume", 1e-3): "local_failure",
    # a closing wrinkled zone whose steps converged to spurious zones, cut to 1e-7 for 37 s: now
    # the zone closes at the last state and the taut path goes on to its fold
    sm.Case(200.0, 0.5, 1.1, "1.1", "volume", 1e-3): "limit_point",
}


def _pmax_constant(material: str, J0: float, rho: float, tol: float) -> sm.Case:
    """The case at r0 of the inflation-pressure maximum under constant pressure (the neutral
    sphere)."""
    return next(c for c in sm.matrix_cases(J0s=(J0,), rhos=(rho,), r0s=("pmax",), pressures=("constant",),
                                           tols=(tol,), materials=(material,)))


ISSUE16.update({
    # rows densify solved between two path states went back in d by 1.3e-5 (d's own error at
    # the path tolerance next to the neutral sphere): the table is monotone now.  Its "limit
    # point" at 0.0019 was a step onto the mirror branch (path_run.MIRROR); the path goes on to
    # the stretch limit at 0.01718, as at tol 1e-6 and 1e-8
    _pmax_constant(sm.NEO, math.nan, 0.001, 1e-3): "stretch_limit",
    # first contact at tol 1e-6 next to the neutral sphere did not converge (solver_failure,
    # "the tolerance is unreachable here", 24 s): now it is reached from a deeper state
    _pmax_constant("varga", 5.0, 0.2, 1e-6): "local_failure",
    # a step crossed local failure (0.6345) and bottoming out, whose gap had been ~0 since 0.52;
    # bottoming out, first by interpolation, failed to locate and the run stopped there at 0.7168
    sm.Case(1.5, 0.2, 1.01, "1.01", "volume", 1e-8): "local_failure",
})


def subset_cases():
    """The corners (see the module docstring), in the matrix's own case objects, then ISSUE16."""
    from membrane_cli.core.penetration import rho_max

    varga = dict(materials=("varga",))
    loose = []
    for J0 in (1.05, 200.0):
        loose += sm.matrix_cases(J0s=(J0,), rhos=(0.01, float(rho_max(J0))), r0s=(1.01, "pmax"), tols=(1e-3,),
                                 **varga)
    tight = []
    for J0 in (1.05, 200.0):
        tight += [c for c in sm.matrix_cases(J0s=(J0,), rhos=(float(rho_max(J0)),), r0s=(1.01, "pmax"),
                                             tols=(1e-8,), **varga)
                  if not c.prefailed]
    return loose + tight + list(ISSUE16)


@pytest.fixture(scope="module")
def stress_results():
    """Run the subset once for the module: {case id: (case, summary, row records)}."""
    cases = subset_cases()
    out = {}

    def done(case, summary, recs):
        out[case.id] = (case, summary, recs)

    sm.run_pool(cases, workers=2, timeout=CAP_S, on_done=done)
    assert set(out) == {c.id for c in cases}
    return out


def test_subset_covers_the_corners():
    """Both extreme J0, both extreme rho, r0 near 1 and at the pressure maximum, both modes and tols."""
    cases = [c for c in subset_cases() if c not in ISSUE16]
    assert {c.J0 for c in cases} == {1.05, 200.0}
    assert {c.rho for c in cases} >= {0.01, 0.05, 1.0}
    assert {c.r0_label for c in cases} == {"1.01", "pmax"}
    assert {c.pressure for c in cases} == {"volume", "constant"}
    assert {c.tol for c in cases} == {1e-3, 1e-8}


def test_every_case_ends_in_a_named_stop(stress_results):
    """No exception, timeout or crash; a solver stop names its reason in a message."""
    defects = {cid: s for cid, (_, s, _) in stress_results.items() if s["outcome"] not in STOP_REASONS}
    assert not defects, "\n".join(
        f"{cid}: {s['outcome']} {s.get('error_type', '')} {s.get('error', '')} ({s.get('time_s', 0):.0f} s)"
        for cid, s in defects.items())
    for cid, (case, s, _) in stress_results.items():
        assert s["stop_reason"] in STOP_REASONS, cid
        assert s["message"], f"{cid}: stop {s['stop_reason']} without a message"
        assert math.isfinite(s["stop_d_bar"]) and -1e-12 <= s["stop_d_bar"] <= 1.0 + 1e-12, (cid, s["stop_d_bar"])
        if case.prefailed:  # r0 >= sqrt(J0): local failure of the inflated sphere, at d = 0
            assert (s["stop_reason"], s["stop_d_bar"]) == ("local_failure", 0.0), cid


def test_every_converged_row_passes_or_is_flagged(stress_results):
    """Each row is checked against the rules; a row that breaks one carries the rule's name."""
    for cid, (case, s, recs) in stress_results.items():
        assert len(recs) == s["n_rows"], cid
        for rec in recs:
            flags = set(filter(None, rec["flags"].split(";")))
            assert flags <= set(sm.FLAGS), (cid, rec["k"], flags)
            if rec["continuation"] == "exact":
                continue
            # what "passes" means, restated from the row itself: an unflagged row meets every rule
            if "bc" not in flags:
                assert rec["bc_residual"] <= sm.BC_SLACK * case.tol, (cid, rec["k"])
            if "volume" not in flags and case.pressure == "volume":
                assert rec["volume_error"] <= sm.BC_SLACK * case.tol, (cid, rec["k"])
            if "spread" not in flags:
                assert rec["first_integral_spread"] <= sm.SPREAD_K * case.tol, (cid, rec["k"])
            if "dEdd" not in flags and rec["dEdd_rel"] is not None:
                assert rec["dEdd_rel"] <= rec["dEdd_allowed"] * (1 + 1e-12), (cid, rec["k"])
        n_flag = sum(bool(r["flags"]) for r in recs)
        assert n_flag == s["n_flagged_rows"], cid


def test_tight_tolerance_rows_meet_the_work_balance(stress_results):
    """At tol 1e-8 the dE/dd residual is resolved on most segments and no row is flagged."""
    tight = [(c, s) for c, s, _ in stress_results.values() if c.tol == 1e-8 and s["outcome"] in STOP_REASONS]
    assert tight
    for case, s in tight:
        if s["n_segments"]:
            assert s["n_segments_resolved"] >= 0.5 * s["n_segments"], case.id
        assert s["n_flagged_rows"] == 0, (case.id, {k: s[k] for k in s if k.startswith("n_flag")})


def test_work_check_flags_a_corrupted_state():
    """The dE/dd check is not vacuous: one state's energy off by 1e-4 relative is flagged."""
    case = sm.Case(15.0, 0.5, 1.5, "1.5", "volume", 1e-8)
    # an exact work balance: F = 2 d (so E = E0 + d^2), states along d with lambda_0 fixed
    rows = []
    for i in range(12):
        d = 2 * case.r0 * (0.02 * i)
        rows.append(dict(d_bar=0.02 * i, lambda_0_bar=1.0, F_bar=2 * d / case.r0, V_over_V0=1.0, p=1.0, p_bar=1.0,
                         E_over_AG=(0.5 + d * d) / (4 * math.pi)))
    assert not any(w["flagged"] for w in sm.work_check(rows, case))
    rows[6]["E_over_AG"] *= 1 + 1e-4
    flagged = [w["k"] for w in sm.work_check(rows, case) if w["flagged"]]
    assert flagged == [6, 7]
    # and at the path's ends, where each end segment's allowance also takes the triple next in
    rows[6]["E_over_AG"] /= 1 + 1e-4
    for k, segment in ((len(rows) - 1, len(rows) - 1), (0, 1)):
        rows[k]["E_over_AG"] *= 1 + 1e-4
        assert [w["k"] for w in sm.work_check(rows, case) if w["flagged"]] == [segment], k
        rows[k]["E_over_AG"] /= 1 + 1e-4


def test_an_end_segment_allowance_takes_the_curvature_next_in():
    """The work balance's allowance of the last segment: F's curvature on the triple next in
    counts too (its own triple can be nearly straight where F turns, J0 15, rho 1, r0 1.1)."""
    case = sm.Case(15.0, 0.5, 1.5, "1.5", "volume", 1e-8)
    # F = d^2 up to d_bar 0.2, then straight on with its slope there; E its integral
    rows = []
    for i in range(8):
        db = 0.04 * i
        d = 2 * case.r0 * db
        dk = 2 * case.r0 * 0.2
        F = d * d if db <= 0.2 else dk * dk + 2 * dk * (d - dk)
        E = d**3 / 3 if db <= 0.2 else dk**3 / 3 + dk * dk * (d - dk) + dk * (d - dk) ** 2
        rows.append(dict(d_bar=db, lambda_0_bar=1.0, F_bar=F / case.r0, V_over_V0=1.0, p=1.0, p_bar=1.0,
                         E_over_AG=E / (4 * math.pi)))
    checks = sm.work_check(rows, case)
    last = checks[-1]
    # the trapezoid rule's error on the last segment is zero (F linear there), but the segment
    # before the kink has one; the last allowance is not smaller than its inner neighbour's trap
    assert last["trap"] >= checks[-2]["trap"] * 0.5
    assert not any(w["flagged"] for w in checks)


def test_issue16_cases_end_in_their_physical_stop(stress_results):
    """Each failure issue 16 reported now ends in its physical stop, located, with no flagged row."""
    for case, stop in ISSUE16.items():
        _, s, _ = stress_results[case.id]
        assert s["stop_reason"] == stop, (case.id, s["stop_reason"], s["message"])
        assert s["n_flagged_rows"] == 0, (case.id, {k: s[k] for k in s if k.startswith("n_flag")})
    fold = stress_results[sm.Case(200.0, 1.0, 2.0, "2", "volume", 1e-3).id][1]
    assert "d_max/(2 r0) = " in fold["message"] and "F/(G r0) = " in fold["message"]
    assert fold["events"].split(";")[-1].startswith("limit_point@")


def test_every_path_is_monotone_and_never_below_d_0(stress_results):
    """On every case's table d never falls (a fold ends the run) and never goes below 0."""
    for cid, (case, s, recs) in stress_results.items():
        d = [rec["d_bar"] for rec in recs]
        assert min(d) >= 0.0, (cid, min(d))
        back = [k for k in range(1, len(d)) if d[k] < max(d[:k]) - sm.BACKWARD_SLACK * case.tol]
        assert not back, (cid, back[:5], [d[k] for k in back[:5]])
        assert s["n_flag_backward"] == s["n_flag_negative_d"] == 0, cid


def test_path_flags_catch_a_path_that_goes_back():
    """The path rule is not vacuous: a row below 0 and a row back in d are flagged."""
    rows = [dict(d_bar=v) for v in (0.0, 0.1, 0.2, 0.2 - 1e-6, 0.15, 0.3, -0.01)]
    assert sm.path_flags(rows, 1e-3) == [[], [], [], [], ["backward"], [], ["negative_d", "backward"]]


def test_a_row_is_checked_at_the_tolerance_it_was_solved_at():
    """A run repeated at a looser path tolerance (continuation.LOOSER_PATH_TOL) has rows at that
    one: their residuals are judged by it, not by the case's tighter tol (a row at path tol 1e-3
    with a first-integral spread of 2.4e-5 was flagged in a tol 1e-6 case)."""
    case = sm.Case(1.5, 0.5, 1.1, "1.1", "constant", 1e-6)
    row = dict(continuation="d", bc_residual=0.0, volume_error=0.0, first_integral_spread=2.4e-5,
               d_bar=0.9, F_bar=3.1, E_over_AG=0.05, V_over_V0=0.5, p=1.0, lambda_0_bar=1.01)
    assert sm.row_flags(dict(row, tol=1e-3), case) == []
    assert sm.row_flags(dict(row, tol=1e-6), case) == ["spread"]
    assert sm.row_flags(row, case) == ["spread"]  # no tol column: the case's


@pytest.mark.stress
def test_a_jump_of_the_gap_at_the_neutral_sphere_is_not_a_bottoming_out():
    """Neo-Hookean, rho 1, r0 at the pressure maximum, constant pressure, tol 1e-3: the sphere is
    neutral there, and a state 1e-4 past first contact "overlapped" the support by the
    tolerance's noise; the bottoming out was then located at d/(2 r0) 2.06e-4 on a gap of 4e-22
    (a bracket shrunk onto the jump) and the run stopped there.  Its overlap is now confirmed at
    a tighter tolerance first, and the run ends where it does at tol 1e-6: slack at 0.945."""
    (case,) = [c for c in sm.matrix_cases() if c.id == "neo_rho1_rpmax_constant_tol0.001"]
    summary, _ = sm.run_case(case)
    assert summary["outcome"] == "slack_meridian"
    assert abs(summary["stop_d_bar"] - 0.9450352) < 1e-5
