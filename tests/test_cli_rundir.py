"""Run folders: contents, manifest states (completed, interrupted, failed) and never overwriting."""

from __future__ import annotations

import datetime as dt
import json
import re
import shutil

import pandas as pd

from conftest import run_folders
from membrane_cli import rundir
from membrane_cli.core.results import ALL_COLUMNS


def _manifest(run):
    return json.loads((run / "manifest.json").read_text())


def test_folder_contents_and_completed_manifest(fake_core, invoke, tmp_path):
    """A run folder holds spec, manifest (COMPLETED, times, versions, host, stops), tables, figures, log."""
    r = invoke("indent", "--rho", "0.2", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    assert re.fullmatch(r"\d{8}T\d{6}Z-indent-J15_rho0.2_r1.5", run.name)
    assert {p.name for p in run.iterdir()} == {"spec.json", "manifest.json", "tables", "figures", "run.log"}
    m = _manifest(run)
    assert m["status"] == "COMPLETED" and m["command"] == "indent"
    assert m["started_utc"] <= m["stopped_utc"] and m["duration_s"] >= 0
    assert {"python", "numpy", "scipy", "membrane"} <= set(m["versions"]) and m["versions"]["scipy"]
    assert "commit" in m["git"] and m["host"] and isinstance(m["command_line"], list)
    assert [c["stop"]["reason"] for c in m["cases"]] == ["local_failure"]
    assert m["cases"][0]["table"] == "tables/J15_rho0.2_r1.5.csv"
    spec = json.loads((run / "spec.json").read_text())
    assert spec["rho"] == [0.2] and spec["command"] == "indent"
    assert "local_failure" in (run / "run.log").read_text()


def test_json_files_are_sorted_and_indented(fake_core, invoke, tmp_path):
    """spec.json and manifest.json are written with sorted keys and indentation."""
    invoke("indent", "--out", tmp_path, "--no-figures")
    (run,) = run_folders(tmp_path)
    for name in ("spec.json", "manifest.json"):
        text = (run / name).read_text()
        assert text == json.dumps(json.loads(text), sort_keys=True, indent=2) + "\n"


def test_spec_is_written_before_solving(fake_core, invoke, tmp_path):
    """While the core runs, spec.json exists and the manifest says RUNNING."""
    seen = []

    def look(n):
        if n == 0:
            (run,) = run_folders(tmp_path)
            seen.append(((run / "spec.json").is_file(), _manifest(run)["status"]))

    fake_core.sabotage = look
    invoke("indent", "--out", tmp_path, "--no-figures")
    assert seen == [(True, "RUNNING")]


def test_two_runs_in_the_same_second_get_distinct_folders(fake_core, invoke, tmp_path, monkeypatch):
    """Runs started in the same second never share (or overwrite) a folder."""
    fixed = dt.datetime(2024, 1, 2, 3, 4, 5, tzinfo=dt.timezone.utc)
    monkeypatch.setattr(rundir, "utc_now", lambda: fixed)
    for _ in range(3):
        assert invoke("indent", "--out", tmp_path, "--no-figures").exit_code == 0
    names = [p.name for p in run_folders(tmp_path)]
    base = "20240102T030405Z-indent-J15_rho0.5_r1.5"
    assert names == [base, base + "-2", base + "-3"]


def test_interrupted_run_keeps_a_valid_partial_table(fake_core, invoke, tmp_path):
    """KeyboardInterrupt mid-case: exit 130, manifest INTERRUPTED, partial CSV readable."""
    fake_core.interrupt_after = 3
    r = invoke("indent", "--out", tmp_path, "--no-figures", "--json")
    assert r.exit_code == 130
    assert json.loads(r.stdout)["status"] == "INTERRUPTED"
    (run,) = run_folders(tmp_path)
    m = _manifest(run)
    assert m["status"] == "INTERRUPTED" and m["stopped_utc"] is not None
    assert m["cases"][0]["partial"] is True and m["cases"][0]["n_rows"] == 3
    df = pd.read_csv(run / "tables" / "J15_rho0.5_r1.5.csv")
    assert tuple(df.columns) == ALL_COLUMNS and len(df) == 3 and df["d_bar"].notna().all()
    assert "Traceback" not in r.stderr and "interrupted" in r.stderr


def test_interrupt_between_a_rows_write_and_its_count(fake_core, invoke, tmp_path, monkeypatch):
    """An interrupt can land after the csv module has written a row and before the stream counts
    it (CI met it once with a real SIGINT); closing the table flushes that row, so the manifest's
    n_rows must count the file, not the appends that returned."""
    from membrane_cli import tables

    real_append = tables.AppendTable.append

    def append(self, row):
        if self.path.name.startswith("J") and self.n_rows == 2:
            self._writer.writerow({k: tables.cell(row.get(k)) for k in self.columns})
            raise KeyboardInterrupt  # written into the buffer, neither flushed nor counted
        real_append(self, row)

    monkeypatch.setattr(tables.AppendTable, "append", append)
    r = invoke("indent", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 130
    (run,) = run_folders(tmp_path)
    df = pd.read_csv(run / "tables" / "J15_rho0.5_r1.5.csv")
    assert len(df) == 3 and _manifest(run)["cases"][0]["n_rows"] == 3


def test_interrupt_in_second_case_keeps_the_first(fake_core, invoke, tmp_path):
    """Cases finished before an interrupt stay complete in the manifest and on disk."""
    calls = []

    def second_case_interrupt(n):
        calls.append(n)
        if calls.count(0) == 2 and n == 2:
            raise KeyboardInterrupt

    fake_core.sabotage = second_case_interrupt
    r = invoke("indent", "--rho", "0.1,0.2", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 130
    m = _manifest(run_folders(tmp_path)[0])
    assert m["cases"][0]["stop"]["reason"] == "local_failure" and m["cases"][1]["partial"] is True


def test_output_unwritable_mid_run_exits_4_and_fails_the_manifest(fake_core, invoke, tmp_path):
    """If tables/ disappears mid-run the run ends with exit 4 and a FAILED manifest, not COMPLETED."""

    def break_tables(n):
        if n == 2:
            (run,) = run_folders(tmp_path)
            shutil.rmtree(run / "tables")
            (run / "tables").write_text("in the way")

    fake_core.sabotage = break_tables
    r = invoke("indent", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 4
    assert "unwritable" in r.stderr and "Traceback" not in r.stderr
    (run,) = run_folders(tmp_path)
    m = _manifest(run)
    assert m["status"] == "FAILED" and m["error"]


def test_internal_error_is_one_line_and_logged(fake_core, invoke, tmp_path):
    """An unexpected exception in the core: exit 1, FAILED, one line on stderr, traceback in run.log."""

    def boom(n):
        if n == 1:
            raise RuntimeError("boom")

    fake_core.sabotage = boom
    r = invoke("indent", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 1
    assert "boom" in r.stderr and "Traceback" not in r.stderr
    (run,) = run_folders(tmp_path)
    assert _manifest(run)["status"] == "FAILED"
    assert "Traceback" in (run / "run.log").read_text()


def test_manifest_versions_are_the_installed_distributions():
    """The versions read from the dist-info folder names are the ones the package metadata
    gives (the manifest's provenance, without importing the metadata reader on every run)."""
    from importlib import metadata

    from membrane_cli.rundir import VERSIONED, versions

    got = versions()
    for dist in VERSIONED:
        try:
            want = metadata.version(dist)
        except metadata.PackageNotFoundError:
            want = None
        assert got[dist] == want, dist
