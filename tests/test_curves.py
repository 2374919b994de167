"""Failure maps by event curves (core/curves.py, core/curve_map.py): the path method's rows, the located
mode changes and critical inflations, the CLI's changes table."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pandas as pd
import pytest

from membrane_cli import api
from membrane_cli.commands import failure_cases as fc

#: one J0, every rho of the thesis, r0 across bottoming out, wrinkling, shank contact, local and
#: energy failure under the printed E_p (the representative subset of the thesis's grid)
SUBSET = dict(J0=5, rho=[0.01, 0.1, 0.2, 0.5, 1.0], r0="1.05:1.75:0.1", energy_formula="thesis")
COMPARED = ("d_local_bar", "d_energy_bar", "d_energy_thesis_bar", "d_wrinkle_bar", "d_fail_bar", "stop_d_bar")


def _rows(df):
    return [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
            for r in df.to_dict("records")]


def _agree(curve, path):
    """Every case: the compared displacements within 1e-6, stop_reason and mode equal."""
    assert [(r["J0"], r["rho"], r["r0"]) for r in curve] == [(r["J0"], r["rho"], r["r0"]) for r in path]
    for c, p in zip(curve, path):
        for col in COMPARED:
            if p[col] is None:
                assert c[col] is None, (c["rho"], c["r0"], col)
            else:
                assert c[col] == pytest.approx(p[col], abs=1e-6), (c["rho"], c["r0"], col)
        assert (c["stop_reason"], c["mode"]) == (p["stop_reason"], p["mode"]), (c["rho"], c["r0"])


def _group_and_paths(J0: float, rho: float, r0s: tuple, formula: str):
    """One (J0, rho) unit by event curves at a failure map's tolerances, and the path method's
    row of each of its r0: ``(out, rows)``."""
    out = fc.solve_group_unit(J0, rho, r0s, tol=1e-6, path_tol=1e-2, energy_formula=formula)
    rows = [fc.solve_case(J0, rho, r0, tol=1e-6, path_tol=1e-2, energy_formula=formula)["row"] for r0 in r0s]
    return out, rows


def _rows_are_the_paths(out, paths, r0s, stop: str, cols, abs: float, mode: str | None = None):
    """Each case of a unit (``out``) ends as the path method's row of its r0 (``paths``) does: the
    same stop (and ``mode``), the columns ``cols`` within ``abs``."""
    for r0, row, path in zip(r0s, out["group_rows"], paths):
        assert row["stop_reason"] == path["stop_reason"] == stop, r0
        if mode is not None:
            assert row["mode"] == path["mode"] == mode, r0
        for col in cols:
            assert row[col] == pytest.approx(path[col], abs=abs), (r0, col)


@pytest.fixture(scope="module")
def subset_maps():
    """The subset by both methods on 2 workers."""
    curve = api.failure_map(**SUBSET, method="curve", workers=2)
    path = api.failure_map(**SUBSET, method="path", workers=2)
    return curve, path


def test_curve_rows_equal_the_path_methods(subset_maps):
    """J0 = 5, every rho: each case's failures, wrinkling onset, stop and mode as the path method finds them."""
    curve, path = subset_maps
    _agree(_rows(curve), _rows(path))
    stats = curve.attrs["curves"]
    # the curves decide most cases, each rho's first from its own coarse path (an anchor), and
    # the ones they do not are counted, not hidden
    assert stats["n_curve"] > stats["n_cases"] / 2 and stats["n_anchored"] >= len(SUBSET["rho"])
    assert stats["n_curve"] + stats["n_fallback"] <= stats["n_cases"]
    assert curve["n_solves"].sum() < path["n_solves"].sum()


def test_located_mode_change_separates_the_modes(subset_maps):
    """Where the governing failure changes, the path method just below and just above the located r0 gives
    the two modes, and the two failures meet there."""
    curve, _ = subset_maps
    ch = pd.DataFrame(curve.attrs["changes"])
    located = ch[(ch["status"] == "located") & ~ch["change"].str.startswith("critical")]
    row = located[(located["rho"] == 0.5) & (located["change"] == "local->energy")].iloc[0]
    r_star = float(row["r0"])
    assert row["r0_before"] < r_star < row["r0_after"]
    # the path at tol = path_tol: at the map's path_tol 1e-2 the order of two events this close
    # (d_energy - d_local ~ 1e-5 at r0* + 1e-5) is decided on loose states and can come out wrong
    eps = 1e-4
    df = api.failure_map(J0=5, rho=0.5, r0=[r_star - eps, r_star + eps], energy_formula="thesis", method="path",
                         path_tol=1e-6, workers=1)
    below, above = _rows(df)
    assert (below["mode"], above["mode"]) == ("local", "energy")
    # d_local - d_energy changes sign across the located r0, by a slope of O(1) per unit r0
    assert abs(below["d_local_bar"] - row["d_bar"]) < 1e-3 and abs(above["d_energy_thesis_bar"] - row["d_bar"]) < 1e-3


def test_bottoming_out_to_local_failure_change_separates_the_modes(subset_maps):
    """rho 0.5: where local failure first comes before the indenter's tip reaches the support
    (bottoming out, d/(2 r0) = 1), the path method just below and just above the located r0 gives
    modes none and local."""
    curve, _ = subset_maps
    ch = pd.DataFrame(curve.attrs["changes"])
    row = ch[(ch["rho"] == 0.5) & (ch["change"] == "none->local")].iloc[0]
    assert row["status"] == "located", row["message"]
    r_star = float(row["r0"])
    assert row["r0_before"] < r_star < row["r0_after"] and float(row["d_bar"]) == pytest.approx(1.0, abs=1e-6)
    eps = 2e-4
    df = api.failure_map(J0=5, rho=0.5, r0=[r_star - eps, r_star + eps], energy_formula="thesis", method="path",
                         workers=1)
    below, above = _rows(df)
    assert (below["stop_reason"], below["mode"]) == ("bottomed_out", "none")
    assert (above["stop_reason"], above["mode"]) == ("local_failure", "local")
    assert above["d_local_bar"] == pytest.approx(1.0, abs=1e-3)


def _located_change(change: str, **kw):
    """The located row ``change`` of a curve map of two cases (``kw``: its r0 and the rest), which
    lies between them."""
    df = api.failure_map(**kw, method="curve", workers=1)
    ch = pd.DataFrame(df.attrs["changes"])
    row = ch[ch["change"] == change].iloc[0]
    assert row["status"] == "located", row["message"]
    assert min(kw["r0"]) < float(row["r0"]) < max(kw["r0"])
    return row


def test_fold_to_local_failure_change_separates_the_modes():
    """J0 15, rho 0.1: between r0 1.35 (the path folds in d, mode none) and 1.4 (local failure
    first) the change is located where local failure reaches the fold (the two curves touch in d
    there, a fold being the path's largest d: where the path's slope dd/dlam(0) at local
    failure's state vanishes).  The path method 2e-6 below and above the located r0 folds and
    fails locally, both at the located d."""
    row = _located_change("none->local", J0=15, rho=0.1, r0=[1.35, 1.4], energy_formula="thesis")
    r_star, d_star = float(row["r0"]), float(row["d_bar"])
    below, above = _rows(api.failure_map(J0=15, rho=0.1, r0=[r_star - 2e-6, r_star + 2e-6],
                                         energy_formula="thesis", method="path", workers=1))
    assert (below["stop_reason"], below["mode"]) == ("limit_point", "none")
    assert (above["stop_reason"], above["mode"]) == ("local_failure", "local")
    # d moves by ~0.25 per unit r0 here: within 1e-6 of the located d on both sides
    assert below["stop_d_bar"] == pytest.approx(d_star, abs=1e-6)
    assert above["d_local_bar"] == pytest.approx(d_star, abs=1e-6)


def test_an_energy_failure_too_steep_to_follow_is_located_at_the_other_events_state():
    """J0 15, rho 0.1, printed E_p: between r0 1.75 (local failure) and 1.8 (energy failure first,
    at d/(2 r0) 0.078) the energy failure's curve is nearly flat in lam(0) and its secant leaves the
    physical states; the change is located where the energy function vanishes at local failure's
    state (E_p - E falls along the path: dE/dd = F > 0).  The path method 1e-6 below and above
    gives the two modes, local failure at the located d."""
    row = _located_change("local->energy", J0=15, rho=0.1, r0=[1.75, 1.8], energy_formula="thesis")
    r_star, d_star = float(row["r0"]), float(row["d_bar"])
    # path tol 1e-6: at r0* + 1e-6 the energy failure lies 2e-5 before local failure
    below, above = _rows(api.failure_map(J0=15, rho=0.1, r0=[r_star - 1e-6, r_star + 1e-6],
                                         energy_formula="thesis", method="path", path_tol=1e-6, workers=1))
    assert (below["mode"], above["mode"]) == ("local", "energy")
    assert below["d_local_bar"] == pytest.approx(d_star, abs=1e-6)
    assert above["d_local_bar"] == pytest.approx(d_star, abs=1e-6)


def _least_slack_by_walk(r0: float) -> float:
    """The slack meridian's least function value at J0 5, rho 0.2 (corrected E_p), from a walk in
    d/(2 r0) in steps of 0.002 down from the energy failure's state (the wrinkled model) of the
    path at r0 1.0245, past the slack meridian's curve."""
    import numpy as np

    from membrane_cli.core import curves as C
    from membrane_cli.core.guesses import full_params
    from membrane_cli.core.materials import make_material

    G = C.Group(make_material("varga", 5.0), 0.2, 1e-6, "relax", path_tol=1e-2)
    m = C.path_case(G.material, 1.0245, 0.2, tol=1e-6, path_tol=1e-2, wrinkling="relax").mark(
        "energy_failure:corrected")
    P = G.continuation(r0)
    P.shank, P.wrinkled = m.model
    pt, least = m.point, math.inf
    for d in np.arange(m.d_bar, 0.30, -0.002):
        pt = P.solve("d", float(d), pt.state.x, pt.state.y, full_params(pt))
        least = min(least, G.functions(P, pt, m.model)["slack_meridian"])
    return least


def test_a_mode_change_where_a_curve_ends_is_located_at_its_end():
    """The default map's J0 5, rho 0.2: at r0 1.024 the meridian goes slack (the path ends, mode
    none), at 1.036 energy failure governs.  No crossing: the slack meridian's curve ends between
    them, where its function's least value along the path rises through 0.  Located there
    (successive parabolas in d at each trial r0), and a walk in d confirms the sign either side.
    (The path method already misses the dip at 1.02435, 2.4e-5 below the end: -6.4e-4 over
    d/(2 r0) 0.325-0.344, between two of its steps.)"""
    row = _located_change("none->energy", J0=5, rho=0.2, r0=[1.024, 1.036])
    assert "curve ends here" in row["message"]
    r_star = float(row["r0"])
    assert 0.3 < float(row["d_bar"]) < 0.37
    assert _least_slack_by_walk(r_star - 1e-5) < 0.0 < _least_slack_by_walk(r_star + 1e-5)


def test_a_curve_that_does_not_reach_the_other_case_is_ended_without_a_crossing_walk(monkeypatch):
    """The default map's J0 5, rho 0.2, r0 1.024 and 1.036: the slack meridian's root is not found
    at 1.036 (its curve ends between the cases), so its end is located first and no crossing of
    the two curves is tried (whose walk followed the slack meridian up to its end before failing:
    on the step-0.005 grid, 361 solves over six such changes); the change is at the curve's end
    as before (test_a_mode_change_where_a_curve_ends_is_located_at_its_end)."""
    from membrane_cli.core import curve_map as CM
    from membrane_cli.core.materials import make_material

    crossings = []
    real = CM._crossing

    def crossing(*args, **kw):
        crossings.append(args[2:4])  # the two cases
        return real(*args, **kw)

    monkeypatch.setattr(CM, "_crossing", crossing)
    out = CM.solve_group(make_material("varga", 5.0), 0.2, (1.024, 1.036), tol=1e-6, path_tol=1e-2)
    (row,) = [c for c in out.changes if c["change"] == "none->energy"]
    assert row["status"] == "located" and "curve ends here" in row["message"]
    assert 1.0243 < row["r0"] < 1.0245  # the meridian goes slack at 1.024 and not from 1.0243743 on
    assert crossings == []


def test_every_solve_that_locates_the_changes_is_counted(monkeypatch):
    """The default map's J0 5, rho 0.2, r0 1.024 and 1.036 (a curve that ends between them: each
    trial r0 a least-value search): n_solves_changes is every solve made while the changes are
    located, counted at the solver.  (The least-value searches' solves were not counted: 0 for
    9.4 s of the step-0.005 grid's curve ends.)"""
    from membrane_cli.core import curve_map as CM
    from membrane_cli.core import path_state
    from membrane_cli.core.materials import make_material

    counted = {"on": False, "n": 0}
    real_solve, real_changes = path_state.Continuation.solve, CM.mode_changes

    def solve(self, *args, **kw):
        counted["n"] += counted["on"]
        return real_solve(self, *args, **kw)

    def changes(*args, **kw):
        counted["on"] = True
        try:
            return real_changes(*args, **kw)
        finally:
            counted["on"] = False

    monkeypatch.setattr(path_state.Continuation, "solve", solve)
    monkeypatch.setattr(CM, "mode_changes", changes)
    out = CM.solve_group(make_material("varga", 5.0), 0.2, (1.024, 1.036), tol=1e-6, path_tol=1e-2)
    (row,) = [c for c in out.changes if c["change"] == "none->energy"]
    assert "curve ends here" in row["message"]
    assert counted["n"] > 10 and out.stats["n_solves_changes"] == counted["n"]


def test_the_path_meets_a_dip_of_an_event_function_between_its_steps():
    """J0 5, rho 0.2, r0 1.02435 (2.4e-5 below the end of the slack meridian's curve): the slack
    meridian's function is below 0 over d/(2 r0) 0.325-0.344 only.  The path's steps went across
    it to energy failure at 0.439; the least value at a local minimum between three states is
    searched now (PathRun.dipped), and the path stops at the slack meridian, where the walk in d
    finds the function's least value below 0."""
    row = _rows(api.failure_map(J0=5, rho=0.2, r0=[1.02435], method="path", workers=1))[0]
    assert (row["stop_reason"], row["mode"]) == ("slack_meridian", "none")
    assert 0.32 < row["stop_d_bar"] < 0.33
    assert _least_slack_by_walk(1.02435) < 0.0


def test_curve_end_at_d_zero_agrees_with_critical_inflation(subset_maps, invoke, tmp_path):
    """Where the energy-failure curve reaches d = 0 equals `membrane critical-inflation`'s r0_energy (1e-9)."""
    curve, _ = subset_maps
    ch = pd.DataFrame(curve.attrs["changes"])
    for formula in ("thesis", "corrected"):
        r = invoke("critical-inflation", "--J0", "5", "--rho", "0.5", "--formula", formula, "--json",
                   "--no-figures", "--out", tmp_path)
        assert r.exit_code == 0, r.stderr
        expected = json.loads(r.stdout)["rows"][0]["r0_energy"]
        got = ch[(ch["rho"] == 0.5) & (ch["change"] == f"critical_inflation:energy_failure:{formula}")]
        assert float(got["r0"].iloc[0]) == pytest.approx(expected, abs=1e-9)


def test_curve_rows_under_wrinkling_stop(invoke, tmp_path):
    """--wrinkling stop (onset terminal): the curve method gives the path method's rows."""
    kw = dict(J0=5, rho=[0.2, 0.5], r0="1.05:1.25:0.05", energy_formula="thesis", wrinkling="stop", workers=2)
    curve = api.failure_map(**kw, method="curve")
    path = api.failure_map(**kw, method="path")
    _agree(_rows(curve), _rows(path))
    assert "wrinkling" in set(path["stop_reason"])


def test_cli_writes_the_changes_table(invoke, tmp_path):
    """`membrane failure-map --method curve` writes tables/failure_map_changes.csv with its columns and
    records the curves' counts in the manifest."""
    r = invoke("failure-map", "--J0", "5", "--rho", "1", "--r0", "1.4,1.45,1.5", "--energy-formula", "thesis",
               "--method", "curve", "--workers", "1", "--no-figures", "--json", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    run = json.loads(r.stdout)["run_dir"]
    with open(f"{run}/tables/{fc.CHANGES_TABLE}", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == fc.CHANGE_COLUMNS
    change = [x for x in rows if x["change"] == "none->energy"]
    assert len(change) == 1 and 1.4 < float(change[0]["r0"]) < 1.45
    manifest = json.loads(open(f"{run}/manifest.json").read())
    assert manifest["failure_map"]["method"] == "curve"
    assert manifest["failure_map"]["curves"]["n_cases"] == 3


class FakeGroups:
    """A stand-in for the curve method's unit (one (J0, rho) and its r0 tuple): the rows of
    test_failure_map's fake case, one located change per unit; interrupts (KeyboardInterrupt) at unit n."""

    def __init__(self, interrupt_at=None):
        self.units, self.interrupt_at = [], interrupt_at

    def __call__(self, J0, rho, r0s, **kw):
        from test_failure_map import fake_case

        if self.interrupt_at is not None and len(self.units) == self.interrupt_at:
            raise KeyboardInterrupt
        self.units.append((J0, rho, r0s))
        change = dict(J0=J0, rho=rho, formula="corrected", change="local->energy", r0=r0s[0] + 0.01, d_bar=0.5,
                      r0_before=r0s[0], r0_after=r0s[1], status="located", message="")
        return {"group_rows": [fake_case(J0, rho, r0, **kw)["row"] for r0 in r0s], "changes": [change],
                "stats": {"n_cases": len(r0s), "n_curve": len(r0s) - 1, "n_fallback": 0, "n_coarse": 1},
                "methods": ["path"] + ["curve"] * (len(r0s) - 1)}


def test_curve_units_resume_after_an_interrupt(monkeypatch, invoke, tmp_path):
    """A (J0, rho) is one unit of work: an interrupted curve map keeps the finished units' rows and changes,
    and --resume solves only the missing (J0, rho), in the same folder."""
    from membrane_cli.commands import failure_map as fm

    args = ("failure-map", "--J0", "5,10", "--rho", "0.1,0.5", "--r0", "1.1,1.2,1.3", "--no-figures",
            "--method", "curve", "--workers", "1")
    monkeypatch.setattr(fm, "GROUP_FUNCTION", FakeGroups(interrupt_at=2))
    r = invoke(*args, "--out", tmp_path)
    assert r.exit_code == 130
    (run,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    rows, _ = fc.read_rows(run / "tables" / fc.TABLE)
    assert len(rows) == 6  # two units of three cases
    resumed = FakeGroups()
    monkeypatch.setattr(fm, "GROUP_FUNCTION", resumed)
    r = invoke("failure-map", "--resume", run, "--workers", "1", "--json")
    assert r.exit_code == 0, r.stderr
    assert len(resumed.units) == 2 and all(len(u[2]) == 3 for u in resumed.units)
    assert len(json.loads(r.stdout)["rows"]) == 12
    with open(run / "tables" / fc.CHANGES_TABLE, newline="") as fh:
        changes = list(csv.DictReader(fh))
    assert len(changes) == 4 and changes == sorted(changes, key=lambda c: (float(c["J0"]), float(c["rho"])))


def test_a_unit_the_core_fails_keeps_every_case_in_the_table(monkeypatch, invoke, tmp_path):
    """A (J0, rho) whose curve map raises in the core is one solver_failure row per case, with
    the message: no case of the unit may go missing from tables/failure_map.csv (the rows of a
    failed unit carry no "methods", and were dropped by the zip with them)."""
    from membrane_cli.core import curve_map

    def broken(*args, **kw):
        raise KeyError("limit_point")

    monkeypatch.setattr(curve_map, "solve_group", broken)
    r = invoke("failure-map", "--J0", "15", "--rho", "0.01", "--r0", "1.05,1.1,1.15", "--method", "curve",
               "--workers", "1", "--no-figures", "--json", "--out", tmp_path)
    assert r.exit_code == 3, r.stderr
    rows, _ = fc.read_rows(Path(json.loads(r.stdout)["run_dir"]) / "tables" / fc.TABLE)
    assert [row["r0"] for row in rows] == [1.05, 1.1, 1.15]
    assert all(row["stop_reason"] == "solver_failure" and "KeyError" in row["stop_message"] for row in rows)


def test_a_mode_change_next_to_a_limit_point_keeps_the_rows():
    """J0 15, rho 0.01: r0 1.35 ends at a fold (limit_point, no event function), r0 1.4 in local
    failure.  Both cases keep their own stops (locating the change between them once raised a
    KeyError that made every case of the unit a solver_failure), and the change is located
    where local failure reaches the fold (test_fold_to_local_failure_change_separates_the_modes)."""
    out = fc.solve_group_unit(15.0, 0.01, (1.35, 1.4), tol=1e-6, path_tol=1e-2, energy_formula="thesis")
    assert [r["stop_reason"] for r in out["group_rows"]] == ["limit_point", "local_failure"]
    (change,) = [c for c in out["changes"] if c["change"] == "none->local"]
    assert change["status"] == "located" and 1.35 < change["r0"] < 1.4, change


def test_a_fold_change_is_where_the_paths_slope_vanishes_and_where_the_curves_cross(monkeypatch):
    """J0 15, rho 0.01, r0 1.35 (fold) and 1.4 (local failure): the change located where the
    path's slope dd/dlam(0) at local failure's state vanishes (curve_map._fold_reached) is the
    crossing of the fold's and local failure's curves in lam(0) (curve_map._crossing, which
    locates the fold at every trial r0), two independent ways, within 1e-7 in r0 and in d."""
    from membrane_cli.core import curve_map as CM
    from membrane_cli.core.materials import make_material

    seen = []
    real = CM._fold_reached

    def both(G, curves, a, b):
        r_slope, d_slope = real(G, curves, a, b)
        r_cross = CM._crossing(G, curves, a, b, "lambda_0")
        seen.append((r_slope, d_slope, r_cross, curves[0].d_at(G, r_cross)))
        return r_slope, d_slope

    monkeypatch.setattr(CM, "_fold_reached", both)
    out = CM.solve_group(make_material("varga", 15.0), 0.01, (1.35, 1.4), tol=1e-6, path_tol=1e-2,
                         energy_formula="thesis")
    (change,) = [c for c in out.changes if c["change"] == "none->local"]
    (r_slope, d_slope, r_cross, d_cross), = seen
    assert change["status"] == "located" and change["r0"] == r_slope and change["d_bar"] == d_slope
    assert 1.35 < r_slope < 1.4
    assert abs(r_slope - r_cross) < 1e-7 and abs(d_slope - d_cross) < 1e-7


def test_a_fold_is_followed_as_a_curve_and_agrees_with_the_path():
    """J0 15, rho 0.01, r0 1.05-1.2: every case ends at a fold of the path in d (limit_point); from
    the first case's fold the others are curve cases (the largest d over lam(0) at each r0), each
    within 1e-6 of the path method's d_max."""
    r0s = (1.05, 1.1, 1.15, 1.2)
    out, paths = _group_and_paths(15.0, 0.01, r0s, "thesis")
    assert out["methods"] == ["anchor", "curve", "curve", "curve"]
    _rows_are_the_paths(out, paths, r0s, "limit_point", ("stop_d_bar",), 1e-6, mode="none")


def test_a_fold_after_a_switch_of_model_is_a_curve_case():
    """J0 15, rho 0.2, r0 1.07-1.08: wrinkling, shank contact in the zone model, then a fold of the
    path in d in the four-region wrinkled model (limit_point).  Such cases were paths, each ~90
    solves; now the fold is followed as a curve in its model, after a check that the path still
    rises in d at the switch (curves.rises), and the rows are the path method's within 1e-6."""
    r0s = (1.07, 1.075, 1.08)
    out, paths = _group_and_paths(15.0, 0.2, r0s, "thesis")
    assert out["methods"] == ["anchor", "curve", "curve"], out["why"]
    for r0, row, path in zip(r0s, out["group_rows"], paths):
        assert (row["stop_reason"], row["mode"]) == (path["stop_reason"], path["mode"]) == ("limit_point", "none")
        assert row["stop_d_bar"] == pytest.approx(path["stop_d_bar"], abs=1e-6), r0
        if r0 == 1.075:
            assert row["n_solves"] < path["n_solves"] / 2, (row["n_solves"], path["n_solves"])


def test_a_fold_before_the_switch_leaves_the_case_to_the_path():
    """J0 15, rho 0.2, r0 1.16-1.17: at 1.16 the path folds just after shank contact (four-region
    model); by 1.165 the three-region model folds before the contact, and the contact the curves
    locate lies past that fold, where d falls as lam(0) rises.  curves.rises sees it (one state
    above and one below the contact in lam(0)), so the curves from 1.16 do not decide 1.165: its
    own coarse path does (a new anchor, which meets the fold first), and it anchors 1.17.  Every
    row is the path method's.  (1.16 is decided by the path method: on its coarse path the fold
    and the shank contact lie 5e-7 apart, closer than the curves certify an order.)"""
    r0s = (1.16, 1.165, 1.17)
    out, paths = _group_and_paths(15.0, 0.2, r0s, "thesis")
    assert out["methods"] == ["path", "anchor", "curve"], out["why"]
    assert "no longer comes after" in out["why"][0]
    assert "folded in d before shank_contact" in out["why"][1]
    _rows_are_the_paths(out, paths, r0s, "limit_point", ("stop_d_bar",), 1e-6)


def test_a_located_change_from_a_case_without_failure_starts_the_branch():
    """Figure: a none->local change the curves located (bottoming out, then local failure where its
    curve reaches d/(2 r0) = 1) starts the local branch at the located point, drawn as a located
    change; without it the branch starts at the first local case."""
    import pandas as pd

    from membrane_cli.figures.failure_map import branches

    g = pd.DataFrame(dict(r0=[1.05, 1.1, 1.15], d_local_bar=[None, 0.977, 0.919], d_energy_bar=[0.6, 0.58, 0.56],
                          d_energy_thesis_bar=[None, None, None], stop_reason=["bottomed_out", "local_failure", "local_failure"],
                          stop_d_bar=[1.0, 0.977, 0.919]))
    pieces, located, _ = branches(g, "thesis", 5.0, 0.5, {(1.05, 1.1): (1.0818937, 1.0)})
    assert pieces[0][0][:2] == [1.0818937, 1.1] and pieces[0][1][:2] == [1.0, 0.977]
    assert (1.0818937, 1.0, "curve") in located
    pieces, located, _ = branches(g, "thesis", 5.0, 0.5, {})
    assert pieces[0][0][0] == 1.1 and not [p for p in located if p[2] == "curve"]


def test_extrapolate_follows_a_parabola_and_keeps_the_line_at_a_steep_end():
    """A curve's next control value: exact on a parabola in r0 (where the line misses by its
    curvature), and the line where the parabola's correction exceeds the line's own move."""
    from membrane_cli.core.curves import extrapolate

    q = lambda r: 2.0 + 0.5 * (r - 1.1) - 3.0 * (r - 1.1) ** 2  # noqa: E731
    r0s = [1.10, 1.12, 1.13]
    assert extrapolate([q(r) for r in r0s], r0s, 1.14) == pytest.approx(q(1.14), abs=1e-13)
    assert abs(extrapolate([q(r) for r in r0s[1:]], r0s[1:], 1.14) - q(1.14)) > 1e-4
    assert extrapolate([0.0, 1.0, 1.0], [1.0, 2.0, 3.0], 4.0) == 1.0  # the parabola would say 0


def test_secant_returns_the_slope_of_a_wide_chord_not_of_its_noisy_last_step():
    """The slope the secant hands to the next r0's first step: from the root to an iterate at
    least SLOPE_SPAN away, so the event function's noise (~1e-11 at tol 1e-6) does not tilt it
    (the last two iterates lie ~1e-9 apart, where that noise is a percent of the rise)."""
    from membrane_cli.core.curves import _secant

    f = lambda x: 0.25 * (x - 1.7) + 3e-11 * math.sin(3e9 * x)  # noqa: E731
    x0 = 1.7 + 2e-5
    root, slope = _secant(f, x0, f(x0), 0.26, 1e-9)
    assert root == pytest.approx(1.7, abs=1e-9)
    assert slope == pytest.approx(0.25, rel=3e-5)  # the last step's slope: 1.8e-4 off


def _no_anchors(monkeypatch):
    """No new anchor from its own coarse path: the path method decides every case the curves do
    not (the fallback, as where a coarse path's events do not start curves)."""
    from membrane_cli.core import curve_map

    monkeypatch.setattr(curve_map, "_anchored_case", lambda G, r0: (None, ""))


def test_a_fallback_row_counts_the_curve_attempt_that_did_not_decide_it(monkeypatch):
    """J0 5, rho 0.5, r0 1.1 after 1.05: the wrinkling onset's curve does not reach 1.1 (its
    secant left the physical states), the path decides the case (no new anchor here), and its
    row's n_solves is the path's plus the failed curve attempt's (the path's count alone hid the
    attempt)."""
    _no_anchors(monkeypatch)
    out = fc.solve_group_unit(5.0, 0.5, (1.05, 1.1), tol=1e-6, path_tol=1e-2, energy_formula="thesis")
    assert out["methods"] == ["path", "path"] and "wrinkling" in out["why"][1]
    alone = fc.solve_case(5.0, 0.5, 1.1, tol=1e-6, path_tol=1e-2, energy_formula="thesis")["row"]
    assert out["group_rows"][1]["n_solves"] > alone["n_solves"]
    assert out["group_rows"][1]["stop_d_bar"] == pytest.approx(alone["stop_d_bar"], abs=1e-12)


@pytest.mark.parametrize("J0, rho, r0s, before", [
    (5.0, 0.5, (1.25, 1.3), "shank_contact"),  # its curve, continued on the shank, lay below the contact
    (15.0, 0.1, (1.35, 1.4), "limit_point"),  # the three-region model fails before its fold
])
def test_local_failure_that_comes_before_a_located_event_is_a_curve_case(J0, rho, r0s, before):
    """Where the path now fails locally before an event of the previous case's sequence, the
    case is decided by the curves: local failure at the pole in that event's model (one solve
    at lam(0) = sqrt(J0) from the event's state), the events after it dropped; its row is the
    path method's."""
    out, paths = _group_and_paths(J0, rho, r0s, "thesis")
    assert out["methods"] == ["anchor", "curve"], out["why"]
    row, path = out["group_rows"][1], paths[1]
    if before == "limit_point":
        assert paths[0]["stop_reason"] == "limit_point"
    for col in ("d_local_bar", "stop_d_bar"):
        assert row[col] == pytest.approx(path[col], abs=1e-8), col
    assert (row["stop_reason"], row["mode"]) == (path["stop_reason"], path["mode"]) == ("local_failure", "local")


def test_a_tip_at_the_support_is_a_curve_case_reached_by_a_tail_path():
    """J0 10, rho 1, r0 1.1-1.2: each case bottoms out with the tip at the support after energy
    failure.  The cases after the first are curve cases: energy failure by its curve, then the
    path from that state to the support (a tail: no sign at the tip's state shows an overlap on
    the way); the rows are the path method's, the tip exactly at d/(2 r0) = 1, and the middle
    case (no coarse check) takes a fraction of a path's solves."""
    r0s = (1.1, 1.15, 1.2)
    out, paths = _group_and_paths(10.0, 1.0, r0s, "corrected")
    assert out["methods"] == ["anchor", "curve", "curve"], out["why"]
    for r0, row, path in zip(r0s, out["group_rows"], paths):
        assert (row["stop_reason"], row["mode"]) == (path["stop_reason"], path["mode"]) == ("bottomed_out", "energy")
        assert row["stop_d_bar"] == path["stop_d_bar"] == 1.0
        for col in ("d_energy_bar", "d_energy_thesis_bar"):
            if path[col] is None or (isinstance(path[col], float) and math.isnan(path[col])):
                assert row[col] is None or math.isnan(row[col]), (r0, col)
            else:
                assert row[col] == pytest.approx(path[col], abs=1e-8), (r0, col)
        if r0 == 1.15:
            assert row["n_solves"] < path["n_solves"] / 2, (row["n_solves"], path["n_solves"])


@pytest.mark.parametrize("J0, r0s, switch, first", [
    # the contact in the wrinkled model, then the shank; the first case's coarse path ends in a
    # solver failure, so the path method decides it
    (10.0, (1.045, 1.05, 1.055), "shank_contact", "path"),
    (5.0, (1.065, 1.07), "wrinkling", "anchor"),  # on the shank, then a zone opens
])
def test_a_tip_after_a_switch_of_model_is_reached_by_a_tail_through_the_next_model(J0, r0s, switch, first):
    """rho 0.5 at low inflation (wrinkling relaxed): energy failure (corrected E_p), then a switch of
    model (shank contact; wrinkling onset), then the tip at the support.  From the first case's
    events the others are curve cases: the events by their curves, then a tail that enters the
    next model at the switch's state (as the path does, PathRun.enter) and walks to the support.
    The rows are the path method's; a middle case (no coarse check) takes under half a path's
    solves (the path from first contact walks the wrinkled zone: ~100 solves)."""
    out, paths = _group_and_paths(J0, 0.5, r0s, "corrected")
    assert out["methods"] == [first] + ["curve"] * (len(r0s) - 1), out["why"]
    for k, (r0, row, path) in enumerate(zip(r0s, out["group_rows"], paths)):
        assert (row["stop_reason"], row["mode"]) == (path["stop_reason"], path["mode"]) == ("bottomed_out", "energy")
        assert row["stop_d_bar"] == path["stop_d_bar"] == 1.0
        assert row["d_energy_bar"] == pytest.approx(path["d_energy_bar"], abs=1e-8), r0
        # the onset is flat in d next to the support: the path's and the curves' at tol 1e-6 lie
        # up to 1.7e-8 from a path's at tol 1e-8 (measured on these five cases; the two 1.6e-8
        # apart at J0 5, r0 1.07), so they are held to the tighter path below
        assert row["d_wrinkle_bar"] == pytest.approx(path["d_wrinkle_bar"], abs=2e-8), r0
        if 0 < k < len(r0s) - 1:
            assert row["n_solves"] < path["n_solves"] / 2, (row["n_solves"], path["n_solves"])
    # the last case's onset within 2e-8 of a path at tol 1e-8 (measured: the curves 1.1e-8 off at
    # J0 10, r0 1.055, 1.3e-9 at J0 5, r0 1.07, where the path at tol 1e-6 is 1.7e-8 off)
    tight = fc.solve_case(J0, 0.5, r0s[-1], tol=1e-8, path_tol=1e-2, energy_formula="corrected")["row"]
    assert out["group_rows"][-1]["d_wrinkle_bar"] == pytest.approx(tight["d_wrinkle_bar"], abs=2e-8)
    # the scenario itself: the path's last two events are the switch and the tip
    from membrane_cli.core.curves import path_case
    from membrane_cli.core.materials import make_material

    keys = [m.key for m in path_case(make_material("varga", J0), r0s[-1], 0.5, tol=1e-6, path_tol=1e-2,
                                     wrinkling="relax").marks]
    assert keys[-2:] == [switch, "bottomed_out"], keys


def test_a_fallback_with_the_same_events_keeps_the_curves_history(monkeypatch):
    """J0 10, rho 0.5, r0 1.005-1.015: wrinkling, then a slack meridian, whose d nearly doubles per
    step of 0.005.  From the first case's mark alone the slack meridian's first state at 1.01 lies
    before the wrinkling onset, and (with no walk from the wrinkling onset, which would decide
    it otherwise: curves.tail_case, and no new anchor) the path decides it; its events are the
    first case's, so both stay in the history and 1.015 is predicted from two marks: a curve
    case, equal to the path's."""
    from membrane_cli.core import curves

    def no_walk(G, P, r0, marks, first_d_bar, why):
        raise why

    monkeypatch.setattr(curves, "tail_case", no_walk)
    _no_anchors(monkeypatch)
    r0s = (1.005, 1.01, 1.015)
    out, paths = _group_and_paths(10.0, 0.5, r0s, "thesis")
    assert out["methods"] == ["path", "path", "curve"], out["why"]
    assert "slack_meridian" in out["why"][1]
    _rows_are_the_paths(out, paths, r0s, "slack_meridian", ("stop_d_bar", "d_wrinkle_bar"), 1e-6)


def test_a_tail_path_that_meets_another_event_ends_the_case_there(monkeypatch):
    """Where the path from the last located event to the support meets anything before the tip
    (here a contact loss put at d/(2 r0) = 0.97 for r0 > 1.12 only, so the first case's path does
    not see it), the tip is not the case's stop: the walk's events are (curves.tail_case), as the
    path method finds them from first contact."""
    from membrane_cli.core import path_state
    from membrane_cli.core import results as R

    real = path_state.Continuation.event_functions

    def with_a_contact_loss(self, row):
        g = real(self, row)
        if self.r0 > 1.12 and R.CONTACT_LOSS in g:
            g[R.CONTACT_LOSS] = min(g[R.CONTACT_LOSS], 0.97 - row["d_bar"])
        return g

    monkeypatch.setattr(path_state.Continuation, "event_functions", with_a_contact_loss)
    out = fc.solve_group_unit(10.0, 1.0, (1.1, 1.15), tol=1e-6, path_tol=1e-2, energy_formula="corrected")
    path = fc.solve_case(10.0, 1.0, 1.15, tol=1e-6, path_tol=1e-2, energy_formula="corrected")["row"]
    assert out["methods"] == ["anchor", "curve"], out["why"]
    row = out["group_rows"][1]
    assert row["stop_reason"] == path["stop_reason"] == "contact_loss"
    assert row["stop_d_bar"] == pytest.approx(0.97, abs=1e-6)
    for col in ("stop_d_bar", "d_energy_bar"):
        assert row[col] == pytest.approx(path[col], abs=1e-8), col


def test_a_change_of_sequence_after_a_located_event_is_the_path_from_that_event():
    """J0 15, rho 1, r0 1.6-1.7 (the thesis grid): at 1.65 local failure comes before shank
    contact, where at 1.6 it came after.  The curves certify the events up to the energy failure
    under the printed E_p (d/(2 r0) ~0.85); from its state the path method walks on and meets
    local failure first (curves.tail_case), so the case is not a path from first contact: fewer
    solves than the path's, the rows the path method's, and the case after it a curve case of
    the new sequence."""
    r0s = (1.6, 1.65, 1.7)
    out, paths = _group_and_paths(15.0, 1.0, r0s, "thesis")
    assert out["methods"] == ["anchor", "curve", "curve"], out["why"]
    _rows_are_the_paths(out, paths, r0s, "local_failure", ("d_local_bar", "d_energy_thesis_bar", "stop_d_bar"),
                        1e-8, mode="energy")
    assert out["group_rows"][1]["n_solves"] < paths[1]["n_solves"], (out["group_rows"][1]["n_solves"], paths[1]["n_solves"])


def test_a_walk_that_ends_where_the_zone_model_stops_converging_is_not_the_maps_answer(monkeypatch):
    """J0 10, rho 0.5, r0 1.005-1.04: at 1.035 the slack meridian's curve state is singular and
    the walk from wrinkling onset meets the wrinkled zone's edge at a contact edge at d/(2 r0)
    0.3569, while the path from first contact at the map's path tolerance stops at 0.3121,
    where its zone model converges no closer, and run_indentation repeats it at path tol 1e-3
    (0.35688758, 2.7e-8 from the walk's).  Where a wrinkled_contact lies depends on the steps
    that led there and on those repeats: a walk does not decide it (here without new anchors,
    whose own coarse path would: test_a_new_anchor_is_its_coarse_paths_events_at_the_reporting_tolerance)."""
    _no_anchors(monkeypatch)
    r0s = (1.005, 1.01, 1.015, 1.02, 1.025, 1.03, 1.035, 1.04)
    out = fc.solve_group_unit(10.0, 0.5, r0s, tol=1e-6, path_tol=1e-2, energy_formula="thesis")
    path = fc.solve_case(10.0, 0.5, 1.035, tol=1e-6, path_tol=1e-2, energy_formula="thesis")["row"]
    row = out["group_rows"][r0s.index(1.035)]
    assert path["stop_reason"] == row["stop_reason"] == "wrinkled_contact"
    assert row["stop_d_bar"] == pytest.approx(path["stop_d_bar"], abs=1e-8)
    assert out["methods"][r0s.index(1.035)] == "path", out["why"]


def test_a_new_anchor_is_its_coarse_paths_events_at_the_reporting_tolerance():
    """J0 10, rho 0.5, r0 1.035 alone: the unit's first case is decided by its own coarse path
    (path tolerance capped by the inflation strain, 3.5e-3 here), whose events (wrinkling onset,
    then the wrinkled zone's edge at a contact edge) are located again at the reporting
    tolerance by the curves' root solves from the coarse states, and certified.  Its row is the
    path method's, which at the map's path tolerance stalls at d/(2 r0) 0.3121 and repeats the
    run at 1e-3 to reach the same contact."""
    out = fc.solve_group_unit(10.0, 0.5, (1.035,), tol=1e-6, path_tol=1e-2, energy_formula="thesis")
    assert out["methods"] == ["anchor"] and out["stats"]["n_anchored"] == 1, out["why"]
    path = fc.solve_case(10.0, 0.5, 1.035, tol=1e-6, path_tol=1e-2, energy_formula="thesis")["row"]
    row = out["group_rows"][0]
    assert row["stop_reason"] == path["stop_reason"] == "wrinkled_contact"
    for col in ("stop_d_bar", "d_wrinkle_bar"):
        assert row[col] == pytest.approx(path[col], abs=1e-7), col


def test_a_tip_with_no_event_before_it_is_an_anchor_at_the_reporting_tolerance():
    """J0 5, rho 1, r0 1.35 (thesis grid): energy failure (corrected E_p) already at the sphere,
    then the tip at the support, nothing on the path between.  The curves have no event on the
    path to walk to the tip from, so this case was a fallback to the path method; its own coarse
    path is that walk, and the tip's state solved again at the reporting tolerance (one solve)
    makes the case: the path method's events and stop, and its tip state (the coarse state's
    force is 1.7e-5 off)."""
    from membrane_cli.core import curve_map as CM
    from membrane_cli.core import curves as C
    from membrane_cli.core.materials import make_material

    mat = make_material("varga", 5.0)
    G = C.Group(mat, 1.0, 1e-6, "relax", path_tol=1e-2)
    case, why = CM._anchored_case(G, 1.35)
    assert case is not None and case.anchored, why
    tip = case.marks[-1]
    assert C.at_tip(tip) and tip.d_bar == 1.0 and tip.point.state.tol == 1e-6
    assert [m.point for m in case.marks[:-1]] == [None]  # the sphere's energy failure only
    path = C.path_case(mat, 1.35, 1.0, tol=1e-6, path_tol=1e-2, wrinkling="relax")
    assert case.signature() == path.signature()
    assert tip.point.row["F_bar"] == pytest.approx(path.stop.row["F_bar"], rel=1e-8)


def test_an_anchor_that_does_not_certify_is_left_to_the_path_without_a_walk(monkeypatch):
    """J0 15, rho 0.2, r0 1.16: on the coarse path the fold and the shank contact lie 5e-7 apart,
    closer than the curves certify an order.  The anchor is given up at once (its coarse path has
    walked the path already; a walk from the certified events would repeat it) and says why."""
    from membrane_cli.core import curve_map as CM
    from membrane_cli.core import curves as C
    from membrane_cli.core.materials import make_material

    walks = []
    monkeypatch.setattr(C, "tail_case", lambda *a, **k: walks.append(a) or None)
    G = C.Group(make_material("varga", 15.0), 0.2, 1e-6, "relax", path_tol=1e-2)
    case, why = CM._anchored_case(G, 1.16)
    assert case is None and "no longer comes after" in why and not walks
    assert G.n_solves > 0  # the coarse path's and the roots' solves are counted


@pytest.mark.parametrize("control_value", [-0.05, 1.3, float("nan")])
def test_a_root_iterate_outside_the_physical_states_is_not_solved(monkeypatch, control_value):
    """A curve's root iterate at d/(2 r0) <= 0 or > 1 (or not finite) ends the attempt at once:
    solving there only fails, slowly (up to 0.6 s each on the step-0.005 thesis grid)."""
    from membrane_cli.core import curves as C
    from membrane_cli.core.materials import make_material

    mat = make_material("varga", 5.0)
    case = C.path_case(mat, 1.2, 1.0, tol=1e-6, path_tol=1e-2, wrinkling="relax")
    m = case.mark("energy_failure:corrected")  # located in d on the path
    assert m.control == "d" and m.point is not None
    G = C.Group(mat, 1.0, 1e-6, "relax", path_tol=1e-2)
    P = G.continuation(1.25)
    guess = (m.point.state.x, m.point.state.y, C.full_params(m.point))
    monkeypatch.setattr(C, "_predict", lambda prev, r0s, r0, fixed: (guess, control_value, m.slope))
    with pytest.raises(C.NotCertified, match="left the physical states"):
        C.locate_mark(G, P, m, [m], [1.2])
    assert G.n_solves == 0
    assert C.in_range("d", 1.0) and C.in_range("d", 1e-9) and not C.in_range("d", 0.0)
    assert C.in_range("lambda_0", 1e-3) and not C.in_range("lambda_0", -1e-3)


def test_shank_contact_in_one_solve_is_the_paths_located_shank_contact():
    """Shank contact as one augmented solve (control "cap_equator": the contact edge at the
    cap's equator, the tip height unknown), warm-started from the neighbouring r0's contact, is
    the state the path method locates as the root of the shank function by its polish: the
    same d/(2 r0) within 1e-8 and lam(0) within 1e-8, the shank function 0 there."""
    from membrane_cli.core import events as ev
    from membrane_cli.core.curves import Group, path_case
    from membrane_cli.core.guesses import full_params
    from membrane_cli.core.materials import make_material

    mat = make_material("varga", 5.0)
    before, after = (path_case(mat, r0, 0.5, tol=1e-6, path_tol=1e-2, wrinkling="relax") for r0 in (1.2, 1.25))
    m0, m1 = before.mark("shank_contact"), after.mark("shank_contact")
    assert m0.model == m1.model == (False, False)
    P = Group(mat, 0.5, 1e-6, "relax").continuation(1.25)
    st = m0.point.state
    pt = P.solve("cap_equator", 0.0, st.x, st.y, full_params(m0.point))
    assert abs(ev.shank_function(pt.row)) <= 1e-12
    assert pt.d_bar == pytest.approx(m1.d_bar, abs=1e-8)
    assert pt.l_bar == pytest.approx(m1.point.l_bar, abs=1e-8)
    assert abs(pt.d_bar - m0.d_bar) > 1e-3  # the guess was another r0's state


def test_an_energy_failure_that_appears_before_a_located_event_is_a_curve_case():
    """J0 5, rho 0.5 (printed E_p): at r0 1.6 the path fails locally with no energy failure on
    the way, at 1.65 the printed E_p's energy failure comes first (d/(2 r0) 0.4254, local failure
    0.5280).  The case at 1.65 is decided by the curves: the energy failure's root between the
    sphere and the local failure's state (E_p - E falls along the path), not a fallback path,
    and its row is the path method's."""
    r0s = (1.6, 1.65)
    out, paths = _group_and_paths(5.0, 0.5, r0s, "thesis")
    assert out["methods"] == ["anchor", "curve"], out["why"]
    row, path = out["group_rows"][1], paths[1]
    assert path["d_energy_thesis_bar"] == pytest.approx(0.4254, abs=1e-4)
    assert paths[0]["d_energy_thesis_bar"] is None or math.isnan(paths[0]["d_energy_thesis_bar"])
    for col in ("d_energy_thesis_bar", "d_local_bar", "stop_d_bar"):
        assert row[col] == pytest.approx(path[col], abs=1e-8), col
    assert (row["stop_reason"], row["mode"]) == (path["stop_reason"], path["mode"]) == ("local_failure", "energy")


def test_the_coarse_check_of_a_barely_inflated_case_is_as_tight_as_its_path():
    """Default map, J0 5, rho 0.01, r0 1.00305 after 1.00244: the printed sequence gains an energy
    failure before wrinkling (d/(2 r0) 0.00969, wrinkling 0.01324).  The stretch's coarse path
    is located at the path tolerance capped by the inflation strain (3.05e-3 here, as the path's
    own steps are): at 1e-2 it met wrinkling first and rejected the curves' right answer.  The
    case is a curve case, and its energy failure lies within 1e-6 of a path at tol 1e-8."""
    out = fc.solve_group_unit(5.0, 0.01, (1.00244, 1.00305), tol=1e-6, path_tol=1e-2, energy_formula="corrected")
    assert out["methods"] == ["anchor", "curve"], out["why"]
    row = out["group_rows"][1]
    tight = fc.solve_case(5.0, 0.01, 1.00305, tol=1e-8, path_tol=1e-2, energy_formula="corrected")["row"]
    assert row["d_energy_bar"] < row["d_wrinkle_bar"]
    for col in ("d_energy_bar", "d_wrinkle_bar", "stop_d_bar"):
        assert row[col] == pytest.approx(tight[col], abs=1e-6), col
    assert row["stop_reason"] == tight["stop_reason"] == "slack_meridian"


def test_an_energy_root_far_below_the_located_event_is_reached_in_moves():
    """J0 15, rho 0.5, r0 1.8 (printed E_p): energy failure at d/(2 r0) 0.3611, local failure at
    0.5342.  From the local failure's state the root is reached in warm solves of at most
    ENERGY_JUMP in d (on the map a single solve 0.17 away stalled and the case fell back to the
    path); the root is the path method's."""
    from membrane_cli.core import curves as C
    from membrane_cli.core.materials import make_material

    mat = make_material("varga", 15.0)
    path = C.path_case(mat, 1.8, 0.5, tol=1e-6, path_tol=1e-2, wrinkling="relax")
    local, energy = path.mark("local_failure"), path.mark("energy_failure:thesis")
    assert local.d_bar - energy.d_bar > C.ENERGY_JUMP
    G = C.Group(mat, 0.5, 1e-6, "relax")
    P = G.continuation(1.8)
    g_hi = G.functions(P, local.point, local.model)["energy_failure:thesis"]
    assert g_hi < 0.0
    asked, solve = [], P.solve
    P.solve = lambda control, value, *a, **k: (asked.append(value), solve(control, value, *a, **k))[1]
    mark = C._energy_root(G, P, "energy_failure:thesis", local, g_hi, 0.0)
    assert mark.d_bar == pytest.approx(energy.d_bar, abs=1e-8)
    assert abs(G.functions(P, mark.point, mark.model)["energy_failure:thesis"]) < 1e-9
    assert abs(asked[0] - local.d_bar) == pytest.approx(C.ENERGY_JUMP)  # a move, not the root's guess


def test_an_energy_failure_whose_curve_fails_is_found_again_from_the_states_located(monkeypatch):
    """J0 5, rho 1, r0 1.7 after 1.65 (printed E_p: energy failure at d/(2 r0) 0.4918, local
    failure at 0.7954).  Where the energy failure's own curve does not reach the r0 (forced here;
    on the thesis grid its warm solve stalled at J0 5, rho 1, r0 1.75 and J0 15, rho 1, r0 1.65),
    the case is still decided by the curves: the root between the sphere and the local
    failure's state (E_p - E falls along the path), equal to the path method's."""
    from membrane_cli.core import curves as C

    real = C.locate_mark

    def failing(G, P, m, prev, r0s):
        if m.key == "energy_failure:thesis":
            raise C.NotCertified("forced: the curve does not reach this r0")
        return real(G, P, m, prev, r0s)

    monkeypatch.setattr(C, "locate_mark", failing)
    out, paths = _group_and_paths(5.0, 1.0, (1.65, 1.7), "thesis")
    assert out["methods"] == ["anchor", "curve"], out["why"]
    row, path = out["group_rows"][1], paths[1]
    for col in ("d_energy_thesis_bar", "d_local_bar", "stop_d_bar"):
        assert row[col] == pytest.approx(path[col], abs=1e-8), col
    assert (row["stop_reason"], row["mode"]) == (path["stop_reason"], path["mode"])
