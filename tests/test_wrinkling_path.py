"""Runs past wrinkling onset (wrinkling="relax"): identical to "stop" before onset, continuous
through it, the work identity under both pressure modes, tension-field profiles, and cases of the
thesis grid that used to stop at wrinkling (docs/formulation.md, "Past wrinkling")."""

import math

import numpy as np
import pytest

from membrane_cli.core import results as R
from membrane_cli.core.continuation import Continuation, full_params, run_indentation
from membrane_cli.core.materials import Varga

EX = dict(J0=5.0, rho=0.2, r0=1.05)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.fixture(scope="module")
def runs():
    """The example with wrinkling="stop" and "relax" (to d/(2 r0) = 0.3), dense rows (path
    tolerance 1e-3, located events at 1e-6)."""
    kw = dict(r0=EX["r0"], rho=EX["rho"], tol=1e-6, path_tol=1e-3)
    stop = run_indentation(Varga(EX["J0"]), wrinkling="stop", **kw)
    relax = run_indentation(Varga(EX["J0"]), wrinkling="relax", until=0.3, **kw)
    return stop, relax


def test_before_onset_identical_to_stop(runs):
    """Every row up to and including the located onset is the same in both modes (all columns
    but the wall time), and the onset is the same recorded event."""
    stop, relax = runs
    assert stop.stop.reason == R.WRINKLING
    assert abs(stop.stop.d_bar - 0.248886) < 1e-6
    n = len(stop.rows)
    assert len(relax.rows) > n
    for r_s, r_r in zip(stop.rows, relax.rows[:n]):
        for k in R.ALL_COLUMNS:
            if k != "solve_time_s":
                assert _same(r_s[k], r_r[k]), (k, r_s[k], r_r[k])
    onset = [e for e in relax.events if e.kind == R.WRINKLING]
    assert len(onset) == 1 and not onset[0].terminal
    assert onset[0].d_bar == stop.stop.d_bar
    assert relax.stop.reason == R.END_REACHED
    assert all(math.isnan(r["wrinkle_phi1_bar"]) for r in relax.rows[:n])


def test_zone_grows_continuously_from_onset(runs):
    """The zone opens with zero width at the onset and widens monotonically; no output jumps
    across the switch of models (each change is of the order of the displacement step)."""
    _, relax = runs
    rows = relax.rows
    i0 = next(i for i, r in enumerate(rows) if r["event"] == R.WRINKLING)
    wr = [r for r in rows[i0 + 1:] if r["event"] != R.END_REACHED]
    width = np.array([r["wrinkle_phi2_bar"] - r["wrinkle_phi1_bar"] for r in wr])
    d = np.array([r["d_bar"] for r in wr])
    assert width[0] < 1e-3 and np.all(np.diff(width) > 0) and width[-1] > 0.02
    # width ~ sqrt(d - d_w): the zone is born with zero width
    slope = np.polyfit(np.log(d[:6] - rows[i0]["d_bar"]), np.log(width[:6]), 1)[0]
    assert 0.35 < slope < 0.65, slope
    before, at, after = rows[i0 - 1], rows[i0], wr[0]
    for k in ("F_bar", "E_over_AG", "p_bar", "lambda_0_bar", "lambda_pi_bar", "phi_c1_bar",
              "phi_c2_bar", "J_max_over_J0", "V_over_V0"):
        rate = abs(at[k] - before[k]) / (at["d_bar"] - before["d_bar"])
        jump = abs(after[k] - at[k])
        assert jump <= 10 * rate * (after["d_bar"] - at["d_bar"]) + 1e-6, (k, jump, rate)
    assert all(r["wrinkled_area_pct"] > 0 for r in wr)


@pytest.mark.parametrize("pressure, ds", [("volume", (0.27, 0.33)), ("constant", (0.24, 0.3))])
def test_work_equals_energy_change_past_onset(pressure, ds):
    """dE/dd = F (volume) and dE/dd = F + p0 dV/dd (constant pressure) with the relaxed energy,
    by central differences at two wrinkled displacements, tol 1e-8."""
    r0 = EX["r0"]
    P = Continuation(Varga(EX["J0"]), r0, EX["rho"], pressure, 1e-6, 100000)
    pt = P.first_contact(1e-3)
    d = 1e-3
    while d < 0.19:
        d = min(0.19, d * 3 if d < 0.02 else d + 0.03)
        pt = P.solve("d", d, pt.state.x, pt.state.y, full_params(pt))
    assert not P.wrinkled and pt.row["min_tension"] > 0.0
    pt = P.to_wrinkled(pt, "d", ds[0])  # onset lies below ds[0] in both modes
    for d_target in ds:
        pt = P.solve("d", d_target, pt.state.x, pt.state.y, full_params(pt), tol=1e-8)
        assert pt.row["wrinkled_area_pct"] > 0.1
        E, V = [], []
        h = 1e-3
        for k in (-2, -1, 1, 2):
            q = P.solve("d", d_target + k * h, pt.state.x, pt.state.y, full_params(pt), tol=1e-8)
            E.append(4 * np.pi * q.row["E_over_AG"])
            V.append(q.row["V_over_V0"] * 4 * np.pi * r0**3 / 3)
        dd = 2 * r0 * h
        dE = (E[0] - 8 * E[1] + 8 * E[2] - E[3]) / (12 * dd)
        dV = (V[0] - 8 * V[1] + 8 * V[2] - V[3]) / (12 * dd)
        F = pt.row["F_bar"] * r0
        work = F + (P.p0 * dV if pressure == "constant" else 0.0)
        assert abs(dE - work) / abs(work) < 1e-6, (d_target, dE, work)


def test_profiles_past_onset_mark_the_zone_and_meet_tension_field_theory():
    """Profiles of a relaxed run: T2 >= 0 and T1 > 0 everywhere, the zone flagged (region 5)
    with u/sin(phi) <= mu*(lam) inside and = at its edges; the run reaches local failure."""
    res = run_indentation(Varga(EX["J0"]), r0=EX["r0"], rho=EX["rho"], dense=False,
                          path_tol=1e-3, tol=1e-7, profiles_at=(0.2, 0.4, 0.7))
    assert res.stop.reason == R.LOCAL_FAILURE and abs(res.stop.d_bar - 0.718418) < 1e-5
    assert not res.profiles[0.2]["wrinkled"].any()
    for dp in (0.4, 0.7):
        prof = res.profiles[dp]
        zone = prof["wrinkled"]
        assert zone.any() and np.all(prof["region"][zone] == 5)
        assert np.all(prof["T1"] > 0.0) and np.min(prof["T2"]) >= -1e-9
        ratio = prof["mu"][zone] / prof["mu_star"][zone]
        assert np.max(ratio) <= 1 + 1e-9 and abs(ratio[0] - 1) < 1e-9 and abs(ratio[-1] - 1) < 1e-9
    row = next(r for r in res.rows if r["event"] == "profile" and abs(r["d_bar"] - 0.7) < 1e-9)
    assert row["first_integral_spread"] < 1e-7 and row["wrinkle_margin"] <= 1e-9


@pytest.mark.parametrize("J0, rho, r0, reason", [
    (5.0, 0.2, 1.05, R.LOCAL_FAILURE),  # the example
    (10.0, 0.1, 1.05, R.LOCAL_FAILURE),
    (15.0, 0.5, 1.05, R.BOTTOMED_OUT),  # wrinkled on the shank down to the support
])
def test_thesis_grid_wrinkling_cases_reach_a_failure(J0, rho, r0, reason):
    """Cases of the thesis's failure-map grid that stopped at wrinkling (failure-map path
    method: tol 1e-6, path_tol 1e-2, events only) now reach a named stop past it.
    benchmarks/wrinkling_grid.py checks all 12."""
    kw = dict(r0=r0, rho=rho, tol=1e-6, path_tol=1e-2, dense=False)
    assert run_indentation(Varga(J0), wrinkling="stop", **kw).stop.reason == R.WRINKLING
    res = run_indentation(Varga(J0), **kw)
    assert res.stop.reason == reason, res.stop
    assert [e.kind for e in res.events].count(R.WRINKLING) == 1
    assert res.stop.row["wrinkled_area_pct"] > 0.0


def test_zone_reaching_the_contact_edge_is_a_named_stop():
    """A zone that grows to the indenter's contact edge (J0 = 5, rho = 0.5, r0 = 1.05, constant
    pressure) ends the run as wrinkled_contact, located where the taut part is 1e-5 wide."""
    res = run_indentation(Varga(5.0), r0=1.05, rho=0.5, pressure="constant", dense=False,
                          path_tol=1e-2)
    assert res.stop.reason == R.WRINKLED_CONTACT, res.stop
    row = res.stop.row
    gap = (row["wrinkle_phi1_bar"] - row["phi_c1_bar"]) / (row["phi_c2_bar"] - row["phi_c1_bar"])
    assert abs(gap - 1e-5) < 1e-8


def test_a_second_try_at_opening_the_zone_starts_from_the_taut_model():
    """J0 8, rho 0.3, r0 1.1 (volume) at tol 1e-2 (a failure map's coarse check): the zone
    model's first state, one offset past onset, lay below the onset in d, so the next offset was
    tried; that try found the zone model's flags still set and solved the taut state with the
    zone model (an IndexError, which ended the failure map's whole (J0, rho) group).  Each try
    now starts from the taut model, and the run reaches the local failure of a tol 1e-6 run
    (0.78326564) to the coarse tolerance's accuracy."""
    res = run_indentation(Varga(8.0), r0=1.1, rho=0.3, tol=1e-2, path_tol=1e-2, dense=False)
    assert res.stop.reason == R.LOCAL_FAILURE, res.stop.message
    assert res.stop.d_bar == pytest.approx(0.78326564, abs=1e-4)
    assert R.WRINKLING in [e.kind for e in res.events]


def _stop_runs(monkeypatch, stops):
    """run_indentation with its path replaced by ``stops``, one per run; returns (result, the
    path tolerances the runs had)."""
    from membrane_cli.core import continuation as C
    from membrane_cli.core.materials import Varga

    seen = []

    def path(P, rec, **kw):
        seen.append(P.tol)
        rec.warnings.append(f"run {len(seen)}")
        return stops[len(seen) - 1]

    monkeypatch.setattr(C, "_follow", path)
    return C.run_indentation(Varga(5.0), r0=1.1, rho=0.05, tol=1e-8), seen


def test_a_zone_that_converges_no_closer_is_tried_at_a_looser_path_tolerance(monkeypatch):
    """A wrinkled_contact where no step converged any more (PathRun.stuck) is run once more at
    continuation.LOOSER_PATH_TOL; the run that gets farther is kept, and a warning says so."""
    from membrane_cli.core import events as ev
    from membrane_cli.core import results as R
    from membrane_cli.core.results import Stop

    stuck = Stop(R.WRINKLED_CONTACT, 0.4, "the wrinkled zone reached ..." + ev.NO_CLOSER_FROM_ONSET)
    farther = Stop(R.SLACK_MERIDIAN, 0.5, "slack")
    res, seen = _stop_runs(monkeypatch, [stuck, farther])
    assert seen == [1e-8, 1e-3]
    assert res.stop is farther and "run 2" in res.warnings and "run 1" not in res.warnings
    assert any("converged no farther than d/(2 r0) = 0.4" in w for w in res.warnings)
    # the looser run gets less far, or as far but no closer either: the first run stands, its
    # rows and warnings (J0 1.5, rho 0.5, r0 1.1, constant: 0.94621 tight, 0.94659 loose)
    for other in (Stop(R.SLACK_MERIDIAN, 0.39, "slack"), Stop(R.WRINKLED_CONTACT, 0.41, "x" + ev.NO_CLOSER)):
        res, seen = _stop_runs(monkeypatch, [stuck, other])
        assert seen == [1e-8, 1e-3] and res.stop is stuck and "run 1" in res.warnings
    # a located wrinkled_contact is a stop, not a solver limit, and a zone that came to the
    # contact from afar is at it (J0 1.5-1000, rho 0.5, constant pressure): no second run
    for first in (Stop(R.WRINKLED_CONTACT, 0.4, "located"), Stop(R.WRINKLED_CONTACT, 0.4, "x" + ev.NO_CLOSER)):
        res, seen = _stop_runs(monkeypatch, [first, farther])
        assert seen == [1e-8] and res.stop is first


def test_a_loose_path_that_converges_no_closer_is_tried_at_path_tol_1e_3(monkeypatch):
    """A failure map's path tol 1e-2: a wrinkled_contact where no step converged any more after
    the zone came from afar is run once more at LOOSER_PATH_TOL (1e-3), and the farther located
    stop is kept; at path tol 1e-3 or tighter such a run stands (the stress matrix's zones at the
    pressure maximum end so at every tolerance)."""
    from membrane_cli.core import continuation as C
    from membrane_cli.core import events as ev
    from membrane_cli.core.results import Stop

    def runs(path_tol, stops):
        seen = []

        def path(P, rec, **kw):
            seen.append(P.tol)
            return stops[len(seen) - 1]

        monkeypatch.setattr(C, "_follow", path)
        return C.run_indentation(Varga(5.0), r0=1.1, rho=0.05, tol=1e-6, path_tol=path_tol), seen

    stuck = Stop(R.WRINKLED_CONTACT, 0.31, "the wrinkled zone reached ..." + ev.NO_CLOSER)
    located = Stop(R.WRINKLED_CONTACT, 0.36, "the wrinkled zone reached the edge of a contact region")
    res, seen = runs(1e-2, [stuck, located])
    assert seen == [1e-2, 1e-3] and res.stop is located
    assert any("converged no farther than d/(2 r0) = 0.31" in w for w in res.warnings)
    res, seen = runs(1e-3, [stuck, located])
    assert seen == [1e-3] and res.stop is stuck


def test_a_failure_maps_path_reaches_the_located_wrinkled_contact():
    """J0 10, rho 0.5, r0 1.035 (volume): at the map's path tol 1e-2 the zone model converged no
    closer than d/(2 r0) 0.3121 (its edge 0.2 % of the free width from the contact edge); the
    repeat at path tol 1e-3 reaches the located wrinkled_contact, where `membrane indent`'s
    default run (path tol 1e-3) stops too."""
    res = run_indentation(Varga(10.0), r0=1.035, rho=0.5, tol=1e-6, path_tol=1e-2, dense=False)
    ref = run_indentation(Varga(10.0), r0=1.035, rho=0.5, tol=1e-6, dense=False)
    assert res.stop.reason == ref.stop.reason == R.WRINKLED_CONTACT
    assert res.stop.d_bar == pytest.approx(ref.stop.d_bar, abs=1e-6)
    assert res.stop.d_bar == pytest.approx(0.356888, abs=1e-6)


@pytest.mark.stress
def test_a_zone_born_next_to_the_contact_reaches_its_slack_meridian_at_tol_1e_8():
    """J0 5, rho 0.05, r0 1.001 (volume): the zone is 0.76 % of the free width from the
    contact edge at onset and 0.37 % at the slack meridian.  At tol = path tol 1e-8 no step
    converged past d/(2 r0) 0.0073911, which ended the run as a wrinkled_contact; every other
    tolerance reaches the slack meridian (tol 1e-8 with path tol 1e-6: 0.0077249680)."""
    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import Varga

    res = run_indentation(Varga(5.0), r0=1.001, rho=0.05, tol=1e-8)
    assert res.stop.reason == "slack_meridian"
    assert res.stop.d_bar == pytest.approx(0.0077249680, abs=1e-9)
