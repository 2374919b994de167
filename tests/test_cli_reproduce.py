"""`membrane reproduce RUN_DIR`: rerun the stored spec and compare the tables."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from conftest import run_folders
from membrane_cli.commands.reproduce import reproduce_rtol
from membrane_cli.specs import IndentSpec, PenetrationEnergySpec


@pytest.fixture
def fresh_run(fake_core, invoke, tmp_path):
    r = invoke("indent", "--rho", "0.1,0.2", "--tol", "1e-5", "--out", tmp_path / "runs", "--no-figures")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path / "runs")
    return run


def test_reproduce_matches_a_fresh_run(fresh_run, invoke, fake_core):
    """Rerunning a fresh run's spec gives matching tables: exit 0 and a one-line MATCH verdict."""
    r = invoke("reproduce", fresh_run)
    assert r.exit_code == 0, r.stderr
    assert r.stdout.startswith("MATCH: 3 table(s)") and r.stdout.count("\n") == 1  # 2 cases + summary.csv
    assert len(run_folders(fresh_run.parent)) == 2  # a new folder next to the original
    assert len(fake_core.calls) == 4


def test_reproduce_detects_a_changed_value(fresh_run, invoke):
    """A value changed beyond the implied tolerance is a MISMATCH naming table, column and row: exit 1."""
    path = fresh_run / "tables" / "J15_rho0.2_r1.5.csv"
    df = pd.read_csv(path, keep_default_na=False)
    old = float(df.loc[3, "p_bar"])
    df.loc[3, "p_bar"] *= 1 + 1e-2
    df.to_csv(path, index=False)
    r = invoke("reproduce", fresh_run)
    assert r.exit_code == 1
    assert "MISMATCH" in r.stdout and "p_bar" in r.stdout and "row 3" in r.stdout
    # the README's "old vs new" in plain numbers, not numpy reprs (np.float64(...))
    assert "np.float64" not in r.stdout and f"{old * (1 + 1e-2)} vs " in r.stdout


def test_reproduce_tolerates_noise_within_rtol_and_ignores_timings(fresh_run, invoke):
    """Changes below rtol = 100 tol, and any change in solve_time_s or mesh_nodes, still match."""
    path = fresh_run / "tables" / "J15_rho0.1_r1.5.csv"
    df = pd.read_csv(path, keep_default_na=False)
    df["F_bar"] *= 1 + 1e-4  # rtol is 100 * 1e-5 = 1e-3
    df["solve_time_s"] = 99.0
    df["mesh_nodes"] = 7
    df.to_csv(path, index=False)
    r = invoke("reproduce", fresh_run, "--json")
    assert r.exit_code == 0, r.stdout
    obj = json.loads(r.stdout)
    assert obj["verdict"] == "match" and obj["rtol"] == pytest.approx(1e-3)


def test_reproduce_detects_a_missing_row(fresh_run, invoke):
    """A table with a different number of rows is a mismatch."""
    path = fresh_run / "tables" / "J15_rho0.1_r1.5.csv"
    df = pd.read_csv(path, keep_default_na=False)
    df.iloc[:-1].to_csv(path, index=False)
    r = invoke("reproduce", fresh_run)
    assert r.exit_code == 1 and "rows" in r.stdout


def test_reproduce_needs_a_run_folder(invoke, tmp_path):
    """A folder without spec.json is bad input: exit 2."""
    r = invoke("reproduce", tmp_path)
    assert r.exit_code == 2 and "RUN_DIR" in r.stderr


def test_rtol_follows_the_spec():
    """rtol = max(100 tol, 1e-9); closed-form commands (no tol) use 1e-9."""
    assert reproduce_rtol(IndentSpec(tol=1e-6)) == pytest.approx(1e-4)
    assert reproduce_rtol(IndentSpec(tol=1e-10)) == pytest.approx(1e-8)  # the tightest tol taken
    from types import SimpleNamespace

    assert reproduce_rtol(SimpleNamespace(tol=1e-12)) == 1e-9  # the floor
    assert reproduce_rtol(PenetrationEnergySpec()) == 1e-9


def test_reproduce_reports_an_unreadable_original_table(fresh_run, invoke):
    """An original table emptied (0 bytes) is a mismatch named so, not a pandas traceback."""
    table = next(p for p in (fresh_run / "tables").glob("J*.csv"))
    table.write_text("")
    r = invoke("reproduce", fresh_run)
    assert r.exit_code == 1, r.stderr
    assert f"{table.name}: unreadable in the original" in r.stdout + r.stderr
    assert "Traceback" not in r.stdout + r.stderr
