"""`membrane benchmark`: a smoke test of the work-precision pipeline and of its matched-error logic."""

from __future__ import annotations

import csv
import math

from membrane_cli.devtools.benchmark_points import CSV_COLUMNS, Point, speedups, time_at_error


def _pt(method, value, err, t):
    p = Point("x", method, "tol" if method != "shooting" else "n_div", value, times=[t])
    p.errors = {"F_bar": err}
    return p


def test_time_at_error_interpolates_the_core_front_log_log():
    """Between two front points the time is log-log interpolated; coarser errors get a bound."""
    core = [_pt("collocation", 1e-4, 1e-6, 0.01), _pt("collocation", 1e-8, 1e-10, 1.0),
            _pt("collocation", 1e-6, 1e-8, 5.0)]  # dominated: slower and less accurate than 1e-8
    t, exact = time_at_error(core, 1e-8)
    assert exact and math.isclose(t, 0.1, rel_tol=1e-12)
    t, exact = time_at_error(core, 1e-3)
    assert not exact and t == 0.01
    assert math.isnan(time_at_error(core, 1e-12)[0])
    su = speedups(core, [_pt("shooting", 1000, 1e-8, 2.0)])
    assert math.isclose(su[0]["speedup"], 20.0, rel_tol=1e-12) and not su[0]["bound"]


def test_benchmark_quick_smoke(invoke, tmp_path):
    """`membrane benchmark --quick --scenes c` writes the CSV, the figure and a speed-up table."""
    r = invoke("benchmark", "--quick", "--scenes", "c", "--no-startup", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    assert "speed-up" in r.stdout
    with open(tmp_path / "work_precision.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == CSV_COLUMNS
    assert {r["method"] for r in rows} == {"collocation", "shooting"}
    assert all(r["status"] == "ok" and float(r["err"]) < 1e-4 for r in rows)
    assert (tmp_path / "work_precision.png").stat().st_size > 0
    assert (tmp_path / "work_precision_speedup.csv").exists()
