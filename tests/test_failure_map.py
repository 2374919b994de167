"""membrane failure-map: against indent, resume, crashed workers, process pool vs Dask, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import run_folders
from membrane_cli.commands import failure_cases as fc
from membrane_cli.commands import failure_map as fm
from membrane_cli.specs import FailureMapSpec
from membrane_cli.core.results import Event, IndentResult, Stop

#: a real case meeting all three failures (energy corrected at d = 0, printed, then local) and one
#: decided by the inflated sphere (r0 = 2.3 > sqrt(5))
REAL = ("--J0", "5", "--rho", "1", "--r0", "1.7,2.3")
#: columns that depend on the machine's speed, not on the map
TIMING = {"time_s"}


def _same(rows_a, rows_b):
    strip = [[{k: v for k, v in r.items() if k not in TIMING} for r in rows] for rows in (rows_a, rows_b)]
    return strip[0] == strip[1]


def _table(run: Path):
    rows, torn = fc.read_rows(run / "tables" / fc.TABLE)
    assert torn == 0
    return rows


# --------------------------------------------------------------------------------------------
# fake cases (module level: a worker process imports them by name)
# --------------------------------------------------------------------------------------------


def fake_case(J0, rho, r0, *, tol, path_tol, energy_formula, keep_rows=False, wrinkling="relax"):
    """A deterministic stand-in for solve_case: local failure at 1/(J0 r0), energy at rho/4."""
    d_local = 0.0 if r0 * r0 >= J0 else 1.0 / (J0 * r0)
    events = [Event("energy_failure", rho / 4, "corrected"), Event("local_failure", d_local, None, True)]
    res = IndentResult(params={}, rows=[], events=events, stop=Stop("local_failure", d_local, "fake"), profiles={},
                       E_p=None, E_p_thesis=None, p0=1.0, timings={"n_solves": int(100 * r0)})
    return {"row": fc.case_row(J0, rho, r0, res, energy_formula, 0.001), "rows": None}


def slow_last_first(J0, rho, r0, **kw):
    """fake_case, finishing in reverse order of submission (larger r0 sooner)."""
    time.sleep(max(0.0, 0.3 - 0.1 * r0))
    return fake_case(J0, rho, r0, **kw)


def crash_at_1_3(J0, rho, r0, **kw):
    """fake_case, except that the worker solving r0 = 1.3 dies (os._exit) after the others finish."""
    if r0 == 1.3:
        time.sleep(1.0)
        os._exit(7)
    return fake_case(J0, rho, r0, **kw)


class Counting:
    """fake_case that counts its calls and can interrupt (KeyboardInterrupt) at call n."""

    def __init__(self, interrupt_at=None):
        self.calls, self.interrupt_at = [], interrupt_at

    def __call__(self, J0, rho, r0, **kw):
        if self.interrupt_at is not None and len(self.calls) == self.interrupt_at:
            raise KeyboardInterrupt
        self.calls.append((J0, rho, r0))
        return fake_case(J0, rho, r0, **kw)


#: the path method's plumbing, case by case (the curve method's units are tested in test_curves.py)
FAKE = ("--J0", "5,10", "--rho", "0.1,0.5", "--r0", "1.1,1.2,1.3", "--no-figures", "--method", "path")


# --------------------------------------------------------------------------------------------
# the real solver
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def real_map(tmp_path_factory):
    """A small real map on a process pool of 2 workers (shared by the tests below)."""
    from typer.testing import CliRunner

    from membrane_cli.cli import app

    out = tmp_path_factory.mktemp("runs")
    r = CliRunner().invoke(app, ["failure-map", *REAL, "--workers", "2", "--json", "--out", str(out)])
    return r, out


def test_small_map_matches_indent(real_map):
    """Each case's failure displacements equal those `membrane indent` locates for the same case."""
    from membrane_cli import api

    r, _ = real_map
    assert r.exit_code == 0, r.stderr
    rows = json.loads(r.stdout)["rows"]
    assert [(x["J0"], x["rho"], x["r0"]) for x in rows] == [(5.0, 1.0, 1.7), (5.0, 1.0, 2.3)]
    for row, res in zip(rows[:1], api.indent(J0=5, rho=1, r0=[1.7], tol=1e-6)):
        first = {(e.kind, e.formula): e.d_bar for e in reversed(res.events)}
        for col, key in (("d_local_bar", ("local_failure", None)), ("d_energy_bar", ("energy_failure", "corrected")),
                         ("d_energy_thesis_bar", ("energy_failure", "thesis"))):
            if key in first:
                assert row[col] == pytest.approx(first[key], abs=1e-6), col
            else:
                assert row[col] is None, col
        assert None not in (row["d_local_bar"], row["d_energy_bar"], row["d_energy_thesis_bar"])
        assert row["stop_reason"] == res.stop.reason
        assert row["stop_d_bar"] == pytest.approx(res.stop.d_bar, abs=1e-6)
        d_fail, mode = fc.governing(row["d_local_bar"], row["d_energy_bar"], row["stop_reason"])
        assert (row["d_fail_bar"], row["mode"]) == (d_fail, mode) and row["n_solves"] > 0


def test_inflated_sphere_decides_without_a_solve(real_map):
    """r0/R >= sqrt(J0) fails locally at d = 0 and is recorded with no BVP solve; figures are drawn."""
    r, out = real_map
    row = json.loads(r.stdout)["rows"][1]
    assert (row["d_local_bar"], row["d_fail_bar"], row["mode"], row["n_solves"]) == (0.0, 0.0, "local", 0)
    assert row["stop_reason"] == "local_failure" and row["stop_d_bar"] == 0.0
    (run,) = run_folders(out)
    assert _same(_table(run), json.loads(r.stdout)["rows"])
    assert (run / "figures" / "fig4_17_failure_map_J5.png").is_file()
    assert (run / "figures" / "failure_map_formulas.png").is_file()
    # no per-case tables (the curve method's changes table is one per map)
    assert not [p for p in (run / "tables").iterdir() if p.name not in (fc.TABLE, fc.CHANGES_TABLE)]


def test_process_pool_and_dask_give_identical_rows(real_map, tmp_path, invoke):
    """The same map sent to a local Dask cluster (2 worker processes) gives the pool's rows."""
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    r, _ = real_map
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        d = invoke("failure-map", *REAL, "--scheduler", cluster.scheduler_address, "--json", "--no-figures",
                   "--out", tmp_path)
    assert d.exit_code == 0, d.stderr
    assert _same(json.loads(d.stdout)["rows"], json.loads(r.stdout)["rows"])


def test_real_case_that_bottoms_out_keeps_its_stop(invoke, tmp_path):
    """J0 = 15, rho = 1, r0 = 1.5 reaches the support before failing under the printed E_p: mode none, its stop kept."""
    import pandas as pd

    from membrane_cli.core.results import ALL_COLUMNS

    r = invoke("failure-map", "--J0", "15", "--rho", "1", "--r0", "1.5", "--energy-formula", "thesis",
               "--keep-tables", "--method", "path", "--workers", "1", "--no-figures", "--json", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    (row,) = json.loads(r.stdout)["rows"]
    assert (row["mode"], row["d_fail_bar"], row["d_local_bar"], row["d_energy_thesis_bar"]) == ("none", None, None, None)
    assert row["d_energy_bar"] == 0.0  # the corrected E_p is below the inflated energy already
    # at the support: the membrane is pinched between cap and support (an overlap of 1e-5 R is
    # located at d/(2 r0) = 0.99972, tip 8e-4 R above the support) just before the tip gets there
    assert row["stop_reason"] == "bottomed_out" and 0.999 < row["stop_d_bar"] <= 1.0 + 1e-12
    path = json.loads(r.stdout)["run_dir"] + "/tables/J15_rho1_r1.5.csv"
    df = pd.read_csv(path)
    assert tuple(df.columns) == ALL_COLUMNS and df["d_bar"].iloc[-1] == pytest.approx(row["stop_d_bar"])


def test_case_without_failure_is_recorded_with_its_stop():
    """A path that ends at the support (or any stop) before failing has mode none and keeps its stop."""
    res = IndentResult(params={}, rows=[], events=[Event("bottomed_out", 0.97, None, True)],
                       stop=Stop("bottomed_out", 0.97, "the indenter reached the support"), profiles={},
                       E_p=None, E_p_thesis=None, p0=1.0, timings={"n_solves": 40})
    row = fc.case_row(15.0, 1.0, 1.05, res, "corrected", 1.0)
    assert (row["d_local_bar"], row["d_energy_bar"], row["d_fail_bar"], row["mode"]) == (None, None, None, "none")
    assert (row["stop_reason"], row["stop_d_bar"]) == ("bottomed_out", 0.97)
    failed = IndentResult(params={}, rows=[], events=[], stop=Stop("solver_failure", 0.2, "no convergence"),
                          profiles={}, E_p=None, E_p_thesis=None, p0=1.0)
    assert fc.case_row(5.0, 0.1, 1.1, failed, "corrected", 1.0)["mode"] == "unknown"


def test_governing_failure_follows_the_formula():
    """d_fail_bar is the first of local and energy under the chosen E_p; local wins a tie."""
    events = [Event("energy_failure", 0.0, "corrected", False, True), Event("energy_failure", 0.4, "thesis"),
              Event("local_failure", 0.6, None, True)]
    res = IndentResult(params={}, rows=[], events=events, stop=Stop("local_failure", 0.6), profiles={},
                       E_p=None, E_p_thesis=None, p0=1.0)
    assert fc.case_row(5, 1, 1.7, res, "corrected", 0)["mode"] == "energy"
    assert (fc.case_row(5, 1, 1.7, res, "thesis", 0)["d_fail_bar"], fc.case_row(5, 1, 1.7, res, "thesis", 0)["mode"]) \
        == (0.4, "energy")
    assert fc.governing(0.0, 0.0, "local_failure") == (0.0, "local")


# --------------------------------------------------------------------------------------------
# durability, order, resume (fake cases)
# --------------------------------------------------------------------------------------------


def test_rows_do_not_depend_on_workers_or_completion_order(monkeypatch, invoke, tmp_path):
    """Two workers finishing in reverse order give the same sorted table as one in-process worker."""
    monkeypatch.setattr(fm, "CASE_FUNCTION", slow_last_first)
    a = invoke("failure-map", *FAKE, "--workers", "2", "--json", "--out", tmp_path / "a")
    b = invoke("failure-map", *FAKE, "--workers", "1", "--json", "--out", tmp_path / "b")
    assert a.exit_code == 0 and b.exit_code == 0, a.stderr + b.stderr
    rows = json.loads(a.stdout)["rows"]
    assert len(rows) == 12 and rows == sorted(rows, key=lambda x: (x["J0"], x["rho"], x["r0"]))
    assert _same(rows, json.loads(b.stdout)["rows"])
    assert _same(_table(run_folders(tmp_path / "a")[0]), rows)


def test_more_workers_than_cores_is_a_pool_of_one_per_core(monkeypatch, invoke, tmp_path):
    """--workers beyond the cores this process may use: a note says so, and the pool has one
    process per core (--workers 100000 on a fine grid had started a process per case)."""
    from membrane_cli import parallel

    sizes = []
    real_pool = parallel.process_pool

    def pool(n, preload=()):
        sizes.append(n)
        return real_pool(n, preload)

    monkeypatch.setattr(parallel, "process_pool", pool)
    monkeypatch.setattr(parallel, "default_workers", lambda: 2)
    monkeypatch.setattr(fm, "CASE_FUNCTION", fake_case)
    r = invoke("failure-map", *FAKE, "--workers", "100000", "--json", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    assert sizes == [2] and len(json.loads(r.stdout)["rows"]) == 12
    assert "'workers' = 100000 is more than the 2 cores this process may run on" in r.stderr


def test_resume_after_an_interrupted_map(monkeypatch, invoke, tmp_path):
    """An interrupted map keeps its finished cases; --resume solves only the others, in the same folder."""
    monkeypatch.setattr(fm, "CASE_FUNCTION", Counting(interrupt_at=5))
    r = invoke("failure-map", *FAKE, "--workers", "1", "--out", tmp_path / "cut")
    assert r.exit_code == 130
    (run,) = run_folders(tmp_path / "cut")
    assert f"finish it with: membrane failure-map --resume {run}" in r.stderr  # the message names the command
    assert json.loads((run / "manifest.json").read_text())["status"] == "INTERRUPTED"
    table = run / "tables" / fc.TABLE
    assert len(_table(run)) == 5
    with open(table, "a") as fh:
        fh.write("10.0,0.5,1.3,0.07")  # a line torn by a crash of the machine
    resumed = Counting()
    monkeypatch.setattr(fm, "CASE_FUNCTION", resumed)
    r = invoke("failure-map", "--resume", run, "--workers", "1", "--json")
    assert r.exit_code == 0, r.stderr
    assert len(resumed.calls) == 7 and "torn" in r.stderr
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["status"] == "COMPLETED" and manifest["resumed"][0]["previous_status"] == "INTERRUPTED"
    monkeypatch.setattr(fm, "CASE_FUNCTION", fake_case)
    fresh = invoke("failure-map", *FAKE, "--workers", "1", "--json", "--out", tmp_path / "fresh")
    assert _same(_table(run), json.loads(fresh.stdout)["rows"]) and _same(json.loads(r.stdout)["rows"], _table(run))
    assert run_folders(tmp_path / "cut") == [run]  # no new folder


def test_crashed_worker_loses_no_finished_case(monkeypatch, invoke, tmp_path):
    """A worker that dies (os._exit) leaves every finished case in the table, and --resume finishes the map."""
    monkeypatch.setattr(fm, "CASE_FUNCTION", crash_at_1_3)
    r = invoke("failure-map", *FAKE, "--workers", "2", "--json", "--out", tmp_path)
    assert r.exit_code == 1 and "--resume" in r.stderr, r.stderr
    (run,) = run_folders(tmp_path)
    assert json.loads((run / "manifest.json").read_text())["status"] == "FAILED"
    kept = _table(run)
    reported = json.loads(r.stdout)["rows"]  # every case the parent saw finish
    assert kept and _same(sorted(kept, key=fc.row_key), fc.sort_rows(reported))
    assert all(x["r0"] != 1.3 for x in kept)
    resumed = Counting()
    monkeypatch.setattr(fm, "CASE_FUNCTION", resumed)
    r = invoke("failure-map", "--resume", run, "--workers", "1")
    assert r.exit_code == 0, r.stderr
    assert len(resumed.calls) == 12 - len(kept) and len(_table(run)) == 12


def test_membrane_run_takes_a_failure_map_spec(monkeypatch, invoke, tmp_path):
    """A spec file with command = "failure-map" runs through `membrane run` with the file's options."""
    monkeypatch.setattr(fm, "CASE_FUNCTION", fake_case)
    spec = tmp_path / "map.toml"
    spec.write_text('command = "failure-map"\nJ0 = 10\nrho = [0.2]\nr0 = "1.1:1.3:0.1"\nworkers = 1\n'
                    'energy_formula = "thesis"\nfigures = false\nmethod = "path"\n')
    r = invoke("run", spec, "--json", "--out", tmp_path / "runs")
    assert r.exit_code == 0, r.stderr
    rows = json.loads(r.stdout)["rows"]
    assert [x["r0"] for x in rows] == [1.1, 1.2, 1.3]
    assert all(x["mode"] == "local" and x["d_energy_thesis_bar"] is None for x in rows)  # fake has no thesis event


def test_reproduce_matches_a_map(monkeypatch, invoke, tmp_path):
    """`membrane reproduce` reruns a map's spec and finds the same table (time_s, n_solves are noise)."""
    monkeypatch.setattr(fm, "CASE_FUNCTION", fake_case)
    r = invoke("failure-map", *FAKE, "--workers", "1", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    r = invoke("reproduce", run_folders(tmp_path)[0], "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["tables"] == [fc.TABLE], r.stdout + r.stderr


def test_default_grid_is_the_thesis_grid_for_one_J0():
    """--energy-formula thesis: J0 = 5, the thesis's five rho/R, r0 from 1.05 in steps of 0.05 below the
    printed critical inflation (the thesis's grid)."""
    from membrane_cli.core.critical import critical_inflation

    spec = FailureMapSpec(energy_formula="thesis")
    cases = spec.cases()
    assert {c[0] for c in cases} == {5.0} and sorted({c[1] for c in cases}) == [0.01, 0.1, 0.2, 0.5, 1.0]
    for rho in spec.rho:
        r0s = [c[2] for c in cases if c[1] == rho]
        crit = critical_inflation(5.0, rho, formula="thesis")["r0_crit"]
        assert r0s[0] == 1.05 and r0s[-1] < crit <= r0s[-1] + 0.05 + 1e-12


def test_default_grid_follows_the_energy_formula():
    """Corrected E_p (the default): each curve's grid ends below its own critical inflation, with at least 4
    values (a finer step where 0.05 would leave fewer: rho = 0.01 fails at d = 0 from r0 = 1.0031 on)."""
    from membrane_cli.core.critical import critical_inflation

    spec = FailureMapSpec()
    for rho in spec.rho:
        r0s = [c[2] for c in spec.cases() if c[1] == rho]
        crit = critical_inflation(5.0, rho, formula="corrected")["r0_crit"]
        step = r0s[1] - r0s[0]
        assert len(r0s) >= 4 and r0s[-1] < crit <= r0s[-1] + step + 1e-12, (rho, r0s, crit)
    assert [c[2] for c in spec.cases() if c[1] == 1.0][:2] == [1.05, 1.1]


def test_curve_units_go_out_costliest_first():
    """The curve method's units are sent by decreasing cost estimate (fc.unit_cost): on the
    default map the barely inflated small indenters first (their paths cost the most), on a grid
    of one r0 list the unit with more cases, then the larger rho and J0."""
    spec = FailureMapSpec()
    units = fc.group_tasks(spec.cases(), {})
    assert [u[0][1] for u in units] == [0.01, 0.1, 0.2, 0.5, 1.0]
    assert all(u[0][2] == tuple(sorted(u[0][2])) for u in units)
    grid = [(J0, rho, r0) for J0 in (5.0, 15.0) for rho in (0.1, 1.0) for r0 in (1.1, 1.2)] + [(15.0, 0.1, 1.3)]
    assert [u[0][:2] for u in fc.group_tasks(grid, {})] == [(15.0, 0.1), (15.0, 1.0), (5.0, 1.0), (5.0, 0.1)]


def test_the_default_method_is_curve_and_keep_tables_walks_paths():
    """Event curves by default; asked for the per-case path tables with no method, every case is
    indented by the path method (a spec file's keep_tables too), and an explicit method stays."""
    assert FailureMapSpec().method == "curve"
    assert FailureMapSpec(keep_tables=True).method == "path"
    assert FailureMapSpec(keep_tables=False).method == "curve"
    assert FailureMapSpec(keep_tables=True, method="path").method == "path"
    with pytest.raises(ValueError, match="'keep_tables' needs 'method' = 'path'"):
        FailureMapSpec(keep_tables=True, method="curve")


# --------------------------------------------------------------------------------------------
# bad input: exit 2 before any work
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("args, message", [
    (("--J0", "1.5", "--rho", "0.7"), "'rho' must be <= min(J0 - 1, 1) = 0.5 for J0 = 1.5: 0.7"),
    (("--rho", "1.2"), "'rho' must be <= min(J0 - 1, 1) = 1 for J0 = 5: 1.2"),
    (("--r0", "1.0"), "'r0' must be > 1"),
    (("--workers", "0"), "'workers' must be >= 1: 0"),
    (("--workers", "1.5"), "'workers' must be a whole number"),
    (("--tol", "1e-6", "--path-tol", "1e-7"), "'path_tol' must be in [tol, 0.1]"),
    (("--energy-formula", "printed"), "'energy_formula' must be one of"),
    (("--method", "fast"), "'method' must be one of"),
    (("--keep-tables", "--method", "curve"), "'keep_tables' needs 'method' = 'path'"),
])
def test_bad_input_exits_2_before_any_work(monkeypatch, invoke, tmp_path, args, message):
    """Bad values are rejected with a message naming parameter, rule and value, and no run folder."""
    monkeypatch.setattr(fm, "CASE_FUNCTION", fake_case)
    r = invoke("failure-map", *args, "--out", tmp_path)
    assert r.exit_code == 2 and message in r.stderr, r.stderr
    assert run_folders(tmp_path) == []


def test_resume_rejects_what_it_cannot_resume(invoke, tmp_path):
    """--resume needs a failure-map run folder and takes no options that would change the map."""
    r = invoke("failure-map", "--resume", tmp_path)
    assert r.exit_code == 2 and "'resume' must be a failure-map run folder" in r.stderr
    r = invoke("failure-map", "--resume", tmp_path, "--J0", "10")
    assert r.exit_code == 2 and "--J0" in r.stderr
    odd = tmp_path / "odd"  # a manifest of valid JSON that is not an object: a traceback before
    odd.mkdir()
    (odd / "spec.json").write_text("{}")
    (odd / "manifest.json").write_text("[1, 2]")
    r = invoke("failure-map", "--resume", odd)
    assert r.exit_code == 2 and "not a JSON object" in r.stderr and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("table", ["failure_map.csv", "failure_map_changes.csv"])
def test_resume_rejects_a_table_that_is_not_a_file(invoke, tmp_path, table):
    """A directory where a table of the run folder belongs: exit 2 before any work, the folder
    as it was (it read as an empty table, every case was solved again and the write then
    failed, exit 4)."""
    run, csv_path = _edited_map(invoke, tmp_path)
    target = run / "tables" / table
    if target.exists():
        target.unlink()
    target.mkdir()
    manifest = (run / "manifest.json").read_text()
    r = invoke("failure-map", "--resume", run, "--no-figures")
    assert r.exit_code == 2, r.stderr
    assert "'resume' run folder's table is not a file" in r.stderr and table in r.stderr, r.stderr
    assert (run / "manifest.json").read_text() == manifest and target.is_dir()


def _edited_map(invoke, tmp_path):
    """A finished map of cases the inflated sphere decides (r0^2 >= J0: no solve), its table."""
    r = invoke("failure-map", "--J0", "2", "--rho", "0.5", "--r0", "1.5,1.6,1.7", "--workers", "1",
               "--no-figures", "--out", tmp_path / "runs")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path / "runs")
    return run, run / "tables" / "failure_map.csv"


def test_resume_solves_again_rows_edited_to_values_the_table_never_holds(invoke, tmp_path):
    """A d of -5, a typed 'nan' (read as 'no failure'), a case twice with two answers: each is
    solved again, not kept (a fuzz round found -5 kept with exit 0)."""
    run, table = _edited_map(invoke, tmp_path)
    original = table.read_text()
    lines = original.splitlines()
    header = lines[0].split(",")
    i_local = header.index("d_local_bar")
    bad = [l.split(",") for l in lines[1:]]
    bad[0][i_local] = "-5.0"
    bad[1][i_local] = "nan"
    twin = list(bad[2])
    twin[i_local] = "0.5"
    table.write_text("\n".join([lines[0]] + [",".join(r) for r in bad + [twin]]) + "\n")
    r = invoke("failure-map", "--resume", run, "--workers", "1")
    assert r.exit_code == 0, r.stderr
    got = [l.split(",") for l in table.read_text().splitlines()]
    want = [l.split(",") for l in original.splitlines()]
    i_time = header.index("time_s")  # the cases solved again took their own time
    assert [r[:i_time] + r[i_time + 1:] for r in got] == [r[:i_time] + r[i_time + 1:] for r in want]


def test_a_rejected_resume_leaves_the_run_folder_as_it_was(invoke, tmp_path):
    run, table = _edited_map(invoke, tmp_path)
    table.write_text(table.read_text().replace("d_local_bar", "d_locl_bar", 1))
    manifest = (run / "manifest.json").read_text()
    r = invoke("failure-map", "--resume", run, "--workers", "1")
    assert r.exit_code == 2 and "must have the columns" in r.stderr
    assert (run / "manifest.json").read_text() == manifest  # not marked FAILED, no 'resumed' entry


def test_the_pools_workers_import_the_parents_package_not_a_copy_in_the_working_directory(tmp_path):
    """Run from a folder holding another copy of the package (a checkout beside an installed
    package), the pool's workers import the parent's copy: the forkserver started as
    ``python -c`` would put the working directory first on its path (Python 3.11 ignores the
    parent's sys.path there), and its workers then ran the other copy's code."""
    if sys.version_info < (3, 11):
        pytest.skip("PYTHONSAFEPATH needs Python 3.11")
    fake = tmp_path / "membrane_cli"
    fake.mkdir()
    (fake / "__init__.py").write_text("COPY = 'the working directory's'\n")
    import membrane_cli

    root = str(Path(membrane_cli.__file__).resolve().parent.parent)
    code = (f"import sys; sys.path.insert(0, {root!r})\n"  # the parent imports the real one
            "from membrane_cli.parallel import process_pool, default_workers\n"
            "with process_pool(1, ['membrane_cli.parallel']) as ex:\n"
            "    print(ex.submit(default_workers).result())\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert int(out.stdout.strip()) >= 1
