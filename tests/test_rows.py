"""Which rows a run computes, at which tolerance, and whether its figures are smooth (issue 12)."""

import math

import numpy as np
import pytest

from membrane_cli.core import continuation as C
from membrane_cli.core import densify
from membrane_cli.core.materials import Varga

#: the main case's located events at tol 1e-6 (tight references: tol = path_tol = 1e-8)
D_FAIL, D_SHANK = 0.6640311770234, 0.66399866378


def _rows(xs, ys):
    return [{"d_bar": x, **{c: y for c in densify.PLOTTED}} for x, y in zip(xs, ys)]


def test_chord_error_of_a_circle_is_its_sagitta():
    """Rows on a circle of radius 1/2 (axis units): every chord's error is kappa L^2 / 8."""
    t = np.linspace(0.2, 1.2, 11)
    x, y = 0.5 + 0.5 * np.cos(t), 0.5 * np.sin(t)
    rows = _rows(x, y)
    # axis units: x and y are divided by their ranges, so compare in those units
    sx, sy = np.ptp(x), np.ptp(y)
    err = densify.chord_errors(rows)
    for i in range(1, len(t) - 2):
        p = [(x[j] / sx, y[j] / sy) for j in (i - 1, i, i + 1, i + 2)]
        L = math.dist(p[1], p[2])
        k = max(densify._curvature(*p[:3]), densify._curvature(*p[1:]))
        assert err[i] == pytest.approx(k * L * L / 8.0, rel=1e-12)


def test_straight_and_flat_outputs_ask_for_no_rows():
    """A straight line and an output flat to rounding (V/V0 under volume control) need no rows."""
    x = np.linspace(0.0, 0.6, 7)
    assert densify.inserts(_rows(x, 2.0 * x + 1.0)) == []
    assert densify.inserts(_rows(x, 1.0 + 1e-12 * np.sin(40 * x))) == []


def test_inserts_split_a_chord_until_each_part_is_within_the_sagitta():
    """k rows split a chord with error e into k + 1 chords with error e / (k + 1)^2 <= SAGITTA."""
    x = np.array([0.0, 0.1, 0.2, 0.6, 0.7, 0.8])
    rows = _rows(x, x**2)
    err = densify.chord_errors(rows)
    for i, k in densify.inserts(rows):
        assert err[i] > densify.SAGITTA
        assert err[i] / (k + 1) ** 2 <= densify.SAGITTA or k == densify.MAX_INSERT


@pytest.fixture(scope="module")
def main_loose():
    """The main case at path tolerance 1e-3 (the command's default), every solve recorded."""
    solves = []
    orig = C.Continuation.solve

    def spy(self, control, value, *args, tol=None, **kw):
        pt = orig(self, control, value, *args, tol=tol, **kw)
        solves.append((self.tol if tol is None else tol, pt.d_bar))
        return pt

    C.Continuation.solve = spy
    try:
        res = C.run_indentation(Varga(15.0), r0=1.5, rho=0.5, path_tol=1e-3)
    finally:
        C.Continuation.solve = orig
    return res, solves


def test_loose_path_keeps_the_located_events(main_loose):
    """Path rows at 1e-3 do not move the located events: shank contact and local failure
    within 1e-6 of the tight references."""
    res, _ = main_loose
    assert res.stop.reason == "local_failure" and abs(res.stop.d_bar - D_FAIL) < 1e-6
    shank = next(e for e in res.events if e.kind == "shank_contact")
    assert abs(shank.d_bar - D_SHANK) < 1e-6
    assert abs(res.stop.row["J_max_over_J0"] - 1.0) < 1e-9


def test_rows_say_their_tolerance(main_loose):
    """The tol column: 0 for the exact sphere, 1e-6 at every event, 1e-3 elsewhere."""
    res, _ = main_loose
    assert res.rows[0]["tol"] == 0.0 and res.rows[0]["d_bar"] == 0.0
    for row in res.rows[1:]:
        assert row["tol"] == (1e-6 if row["event"] else 1e-3), row


def test_figures_of_the_loose_dense_table_are_smooth(main_loose):
    """Every chord of every drawn output lies within SAGITTA of its curve, with fewer rows than
    when every continuation step was a row at the first round's step control (76); 52 since
    dense runs step at most path_run.MAX_STEP (39 with steps of up to 0.2)."""
    res, _ = main_loose
    assert max(densify.chord_errors(res.rows)) <= densify.SAGITTA
    assert len(res.rows) <= 60
    # path order (no fold in d in this case; next to an event row at tol, a path row at 1e-3 can
    # sit its own error out of order: the first four-region row lies 1.5e-6 below the shank
    # contact, 2e-6 of the axis)
    d = np.array([r["d_bar"] for r in res.rows])
    assert np.all(np.diff(d) > -1e-5)
    assert not res.warnings


def test_only_reported_events_are_polished(main_loose):
    """Nothing is solved at the reporting tolerance except next to a reported event row: the
    three-region model's local failure past the shank contact is never polished."""
    res, solves = main_loose
    events = [r["d_bar"] for r in res.rows if r["event"]]
    tight = [d for tol, d in solves if tol == 1e-6]
    assert tight and all(min(abs(d - e) for e in events) < 1e-5 for d in tight)
    assert len(tight) <= 5


def test_a_dense_table_steps_over_no_event():
    """J0 2, rho 0.2, r0 1.01 (volume): its meridian goes slack at d/(2 r0) 0.2045 (to ~0.25).
    Dense steps of up to 0.2 passed that and back and reported local failure at 0.7133; dense
    runs now step as sparse ones, and both stop at the slack meridian, polished at tol 1e-6."""
    kw = dict(r0=1.01, rho=0.2, pressure="volume", tol=1e-6, path_tol=1e-3)
    dense = C.run_indentation(Varga(2.0), dense=True, **kw)
    sparse = C.run_indentation(Varga(2.0), dense=False, **kw)
    for res in (dense, sparse):
        assert res.stop.reason == "slack_meridian", res.stop.message
        assert res.stop.d_bar == pytest.approx(0.2045213, abs=1e-6)
        assert not res.warnings, res.warnings
    assert dense.stop.d_bar == pytest.approx(sparse.stop.d_bar, abs=1e-8)
    assert all(e.kind != "local_failure" for e in dense.events)
