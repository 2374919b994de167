"""Faults of issue 7: interrupts and run folders that become unwritable mid-run.

An interrupt leaves the manifest INTERRUPTED over a valid partial table (here with the real
solver; tests/test_cli_rundir.py has the fake-core cases).  A folder that stops being writable ends
the run with exit 4 and a clear one-line error, and never with a COMPLETED manifest over missing
files.  The process runs as root in CI, where permission bits do not stop writes, so "read-only"
is simulated by making the file-system calls under ``tables/`` fail with EACCES.
"""

from __future__ import annotations

import errno
import json
import os
import shutil

import pandas as pd
import pytest

from conftest import run_folders
from membrane_cli.core.results import ALL_COLUMNS


def _manifest(run):
    return json.loads((run / "manifest.json").read_text())


def _failed_with_exit_4(r, tmp_path, fragment="unwritable"):
    assert r.exit_code == 4, (r.exit_code, r.stderr)
    assert fragment in r.stderr and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("membrane: error: ")
    for run in run_folders(tmp_path):
        if (run / "manifest.json").exists():
            assert _manifest(run)["status"] != "COMPLETED"


def test_real_solver_interrupt_keeps_a_valid_partial_table(invoke, tmp_path, monkeypatch):
    """Ctrl-C after 6 states of a real run: exit 130, INTERRUPTED, a readable 6-row table."""
    import membrane_cli.api as api

    real = api._run_indentation

    def interrupted(material, *, on_state=None, **kw):
        seen = []

        def hook(row):
            on_state(row)
            seen.append(row)
            if len(seen) == 6:
                raise KeyboardInterrupt

        return real(material, on_state=hook, **kw)

    monkeypatch.setattr(api, "_run_indentation", interrupted)
    r = invoke("indent", "--tol", "1e-3", "--until", "0.3", "--out", tmp_path, "--no-figures", "--json")
    assert r.exit_code == 130, r.stderr
    assert json.loads(r.stdout)["status"] == "INTERRUPTED"
    (run,) = run_folders(tmp_path)
    m = _manifest(run)
    assert m["status"] == "INTERRUPTED" and m["cases"][0]["partial"] is True and m["cases"][0]["n_rows"] == 6
    df = pd.read_csv(run / m["cases"][0]["table"], keep_default_na=False)
    assert tuple(df.columns) == ALL_COLUMNS and len(df) == 6
    assert df["d_bar"].iloc[0] == 0.0 and df["d_bar"].is_monotonic_increasing


def test_tables_folder_removed_mid_run(fake_core, invoke, tmp_path):
    """tables/ deleted while a case runs: exit 4, FAILED, the error names the missing path."""

    def remove(n):
        if n == 2:
            shutil.rmtree(run_folders(tmp_path)[0] / "tables")

    fake_core.sabotage = remove
    r = invoke("indent", "--out", tmp_path, "--no-figures")
    _failed_with_exit_4(r, tmp_path)
    (run,) = run_folders(tmp_path)
    m = _manifest(run)
    assert m["status"] == "FAILED" and "tables" in m["error"]


def test_finished_table_removed_before_the_end(fake_core, invoke, tmp_path):
    """A finished case's table removed during the next case: FAILED, not COMPLETED over a gap."""
    calls = []

    def remove_first_table(n):
        calls.append(n)
        if calls.count(0) == 2 and n == 1:  # second case running: the first case's table goes
            tables = run_folders(tmp_path)[0] / "tables"
            shutil.rmtree(tables)
            tables.mkdir()

    fake_core.sabotage = remove_first_table
    r = invoke("indent", "--rho", "0.1,0.2", "--out", tmp_path, "--no-figures")
    _failed_with_exit_4(r, tmp_path, "missing at the end of the run")
    (run,) = run_folders(tmp_path)
    assert _manifest(run)["status"] == "FAILED" and "J15_rho0.1_r1.5.csv" in r.stderr


def test_tables_folder_read_only_mid_run(fake_core, invoke, tmp_path, monkeypatch):
    """Writes under tables/ refused (EACCES) from the third state on: exit 4, FAILED."""
    denied = {"on": False}
    real_replace, real_open = os.replace, open

    def guard(path):
        if denied["on"] and os.sep + "tables" + os.sep in os.fspath(path):
            raise PermissionError(errno.EACCES, "Permission denied", os.fspath(path))

    def replace(src, dst, *a, **kw):
        guard(dst)
        return real_replace(src, dst, *a, **kw)

    def open_(file, mode="r", *a, **kw):
        if any(c in mode for c in "wax+"):
            guard(file)
        return real_open(file, mode, *a, **kw)

    monkeypatch.setattr(os, "replace", replace)
    monkeypatch.setattr("builtins.open", open_)

    def deny(n):
        if n == 2:
            denied["on"] = True

    fake_core.sabotage = deny
    r = invoke("indent", "--rho", "0.1,0.2", "--out", tmp_path, "--no-figures")
    denied["on"] = False
    _failed_with_exit_4(r, tmp_path, "Permission denied")
    (run,) = run_folders(tmp_path)
    m = _manifest(run)
    assert m["status"] == "FAILED" and "Permission denied" in m["error"]
    assert m["cases"] == []  # the case whose table could not be written is not recorded as done


def test_manifest_that_cannot_be_marked_completed(fake_core, invoke, tmp_path, monkeypatch):
    """If the final manifest cannot be written, the run is not reported COMPLETED (exit 4)."""
    from membrane_cli import rundir

    real = rundir.write_json

    def write_json(path, data):
        if path.name == "manifest.json" and data.get("status") == "COMPLETED":
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real(path, data)

    monkeypatch.setattr(rundir, "write_json", write_json)
    r = invoke("indent", "--out", tmp_path, "--no-figures", "--json")
    _failed_with_exit_4(r, tmp_path, "could not be marked COMPLETED")
    assert json.loads(r.stdout)["status"] == "FAILED"
    (run,) = run_folders(tmp_path)
    assert _manifest(run)["status"] == "RUNNING"  # what the disk says: not a finished run


def test_run_folder_removed_mid_run(fake_core, invoke, tmp_path):
    """The whole run folder deleted mid-run: exit 4 with a one-line error, no traceback."""

    def remove(n):
        if n == 2:
            shutil.rmtree(run_folders(tmp_path)[0])

    fake_core.sabotage = remove
    r = invoke("indent", "--out", tmp_path, "--no-figures")
    _failed_with_exit_4(r, tmp_path)
    assert run_folders(tmp_path) == []


@pytest.mark.parametrize("command", ["indent", "penetration-energy"])
def test_figures_folder_in_the_way(fake_core, invoke, tmp_path, monkeypatch, command):
    """figures/ replaced by a file before drawing: exit 4 and FAILED, for solver and closed forms."""
    from membrane_cli.rundir import RunFolder

    real_create = RunFolder.create.__func__

    def create(cls, *a, **kw):
        run = real_create(cls, *a, **kw)
        shutil.rmtree(run.figures)
        run.figures.write_text("in the way")
        return run

    monkeypatch.setattr(RunFolder, "create", classmethod(create))
    r = invoke(command, "--J0", "15", "--out", tmp_path)
    _failed_with_exit_4(r, tmp_path)
    (run,) = run_folders(tmp_path)
    assert _manifest(run)["status"] == "FAILED"


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
def test_signal_to_a_real_run_leaves_interrupted_and_a_valid_table(tmp_path, signame):
    """Ctrl-C (SIGINT) or kill (SIGTERM) to a real `membrane indent` process once rows exist:
    exit 130, manifest INTERRUPTED, the partial table readable with every row complete."""
    import signal
    import subprocess
    import sys
    import time

    cmd = [sys.executable, "-m", "membrane_cli", "indent", "--tol", "1e-8", "--quiet", "--no-figures",
           "--out", str(tmp_path)]
    # SIGINT as an interactive shell leaves it: a suite started in the background (`pytest &`,
    # nohup) ignores SIGINT, the child inherits that, and Python keeps it ignored (README,
    # "membrane indent ... &"), so the run would finish with exit 0
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        table = None
        while time.monotonic() < deadline and proc.poll() is None:
            tables = list(tmp_path.glob("*/tables/J*.csv"))  # the case table, not summary.csv
            if tables and len(tables[0].read_text().splitlines()) >= 4:  # header + 3 states
                table = tables[0]
                break
            time.sleep(0.05)
        assert table is not None and proc.poll() is None, "the run ended before it could be interrupted"
        proc.send_signal(getattr(signal, signame))
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    (run,) = run_folders(tmp_path)
    m = _manifest(run)
    assert m["status"] == "INTERRUPTED" and m["cases"][0]["partial"] is True
    df = pd.read_csv(table, keep_default_na=False)
    assert tuple(df.columns) == ALL_COLUMNS and len(df) == m["cases"][0]["n_rows"] >= 3
    assert df["d_bar"].iloc[0] == 0.0 and (df["continuation"] != "").all()
