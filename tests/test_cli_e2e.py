"""End to end with the real solver at a cheap setting (--until 0.05 --tol 1e-4)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from conftest import run_folders
from membrane_cli.core.results import ALL_COLUMNS

CHEAP = ("--until", "0.05", "--tol", "1e-4")


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    """One cheap real indentation run (shared by the tests of this module)."""
    from typer.testing import CliRunner

    from membrane_cli.cli import app

    out = tmp_path_factory.mktemp("runs")
    r = CliRunner().invoke(app, ["indent", *CHEAP, "--profiles-at", "0.03", "--json", "--out", str(out)])
    return r, out


def test_real_indent_reaches_its_end(real_run):
    """The main case (J0 15, rho 0.5, r0 1.5) indents from first contact to d/(2 r0) = 0.05."""
    r, _ = real_run
    assert r.exit_code == 0, r.stderr
    case = json.loads(r.stdout)["cases"][0]
    assert case["stop"]["reason"] == "end_reached" and case["stop"]["d_bar"] == pytest.approx(0.05)
    df = pd.read_csv(case["table"], keep_default_na=False)
    assert tuple(df.columns) == ALL_COLUMNS
    assert df["d_bar"].iloc[0] == 0.0 and df["d_bar"].iloc[-1] == pytest.approx(0.05)
    assert df["d_bar"].is_monotonic_increasing and len(df) > 3
    # the inflated sphere: lam = mu = r0, p = p0 (the first row is d = 0)
    assert df["lambda_0_bar"].iloc[0] == pytest.approx(1.0) and df["p_bar"].iloc[0] == pytest.approx(1.0)


def test_real_indent_writes_profiles_and_figures(real_run):
    """The requested profile is written with its columns and the figures are drawn from the tables."""
    _, out = real_run
    (run,) = run_folders(out)
    prof = pd.read_csv(run / "tables" / "J15_rho0.5_r1.5_profile_0.03.csv")
    assert {"phi", "u", "h", "lam", "mu"} <= set(prof.columns) and len(prof) > 10
    assert (prof["h"] >= -1e-9).all()  # nothing below the support
    assert (run / "figures" / "shapes_J15_rho0.5_r1.5.png").is_file()
    assert (run / "figures" / "fig4_11_energy_ratio.png").is_file()


def test_real_reproduce_matches(real_run, invoke):
    """Reproducing the real run gives the same tables within rtol = 100 tol."""
    _, out = real_run
    run = run_folders(out)[0]
    r = invoke("reproduce", run, "--json", "--no-figures")
    assert r.exit_code == 0, r.stdout + r.stderr
    obj = json.loads(r.stdout)
    assert obj["verdict"] == "match" and obj["rtol"] == pytest.approx(1e-2)
    assert "J15_rho0.5_r1.5.csv" in obj["tables"]
    assert not any((Path(obj["run_dir"]) / "figures").iterdir())


def test_trial_solve_warnings_never_reach_stderr(tmp_path):
    """J0 = 200, rho = 0.01, r0 = 1.01 meets numpy RuntimeWarnings in trial solves (and ends in a
    first-contact solver_failure, exit 3): with --quiet stderr stays empty, and without it no
    warning of numpy reaches it either."""
    import os
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "membrane_cli", "indent", "--J0", "200", "--rho", "0.01", "--r0", "1.01",
           "--until", "0.001", "--no-figures", "--out", str(tmp_path)]
    env = {**os.environ, "PYTHONWARNINGS": "default"}  # nothing hidden by the interpreter's own filters
    quiet = subprocess.run([*cmd, "--quiet"], capture_output=True, text=True, timeout=300, env=env)
    assert quiet.returncode in (0, 3) and quiet.stderr == "", quiet.stderr
    loud = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert loud.returncode == quiet.returncode and "Warning" not in loud.stderr, loud.stderr
