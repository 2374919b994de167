"""What a run says about its results (fake core, see conftest.py): the failure in --json and the
summary, tables/summary.csv, warnings in --json, collect over run folders, help texts, folder names."""

from __future__ import annotations

import csv
import json

import pytest

from conftest import run_folders
from membrane_cli.summary import SUMMARY_COLUMNS


def test_json_has_the_failure_per_formula_and_the_warnings(fake_core, invoke, tmp_path):
    """cases[i].failure = {corrected, thesis: {mode, d_bar}}, a failure sentence; spec notes in warnings."""
    r = invoke("indent", "--r0", "1.5,4", "--json", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    obj = json.loads(r.stdout)
    case = obj["cases"][0]
    # the fake core: energy failure (corrected) at d = 0, local failure at its end 0.2
    assert case["failure"] == {"corrected": {"mode": "energy", "d_bar": 0.0}, "thesis": {"mode": "local", "d_bar": 0.2}}
    assert case["failure_text"].startswith("corrected E_p: energy failure at d/(2 r0) = 0")
    assert any("sqrt(J0)" in w for w in obj["warnings"]) and "sqrt(J0)" in r.stderr


def test_summary_csv_has_a_row_per_case(fake_core, invoke, tmp_path):
    """tables/summary.csv: the stop and the failure per formula of every case, in case order."""
    r = invoke("indent", "--rho", "0.1,0.5", "--energy-formula", "thesis", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    with open(run / "tables" / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == SUMMARY_COLUMNS and [x["case"] for x in rows] == ["J15_rho0.1_r1.5", "J15_rho0.5_r1.5"]
    assert rows[0]["mode_corrected"] == "energy" and rows[0]["d_fail_corrected_bar"] == "0.0"
    assert rows[0]["mode_thesis"] == "local" and float(rows[0]["d_fail_thesis_bar"]) == 0.2
    # the summary on stdout: the chosen formula's sentence first, numbers with 6 significant digits
    assert "J15_rho0.1_r1.5: printed E_p: local failure at d/(2 r0) = 0.2; corrected E_p: energy failure" in r.stdout


def test_collect_over_runs_to_stdout_and_to_a_file(fake_core, invoke, tmp_path):
    """membrane collect RUN_DIR...: one CSV with a run_dir column; --out FILE writes it there."""
    for rho in ("0.1", "0.2,0.3"):
        assert invoke("indent", "--rho", rho, "--out", tmp_path / "runs", "--no-figures").exit_code == 0
    runs = sorted(run_folders(tmp_path / "runs"), key=lambda p: "2cases" in p.name)  # the order they were made
    r = invoke("collect", *runs)
    assert r.exit_code == 0, r.stderr
    rows = list(csv.DictReader(r.stdout.splitlines()))
    assert [x["case"] for x in rows] == ["J15_rho0.1_r1.5", "J15_rho0.2_r1.5", "J15_rho0.3_r1.5"]  # in the order given
    assert {x["run_dir"] for x in rows} == {str(p) for p in runs} and rows[0]["command"] == "indent"
    r = invoke("collect", *runs, "--out", tmp_path / "all.csv")
    assert r.exit_code == 0 and r.stdout == "" and (tmp_path / "all.csv").read_text().count("\n") == 4
    r = invoke("collect", tmp_path / "runs")  # the parent, not a run folder
    assert r.exit_code == 2 and "'RUN_DIR' must be a run folder" in r.stderr


def test_constant_pressure_folders_say_so(fake_core, invoke, tmp_path):
    """A run folder's name includes the pressure mode when it is constant."""
    assert invoke("indent", "--pressure", "constant", "--out", tmp_path, "--no-figures").exit_code == 0
    (run,) = run_folders(tmp_path)
    assert run.name.endswith("-indent-J15_rho0.5_r1.5-constant")


@pytest.mark.parametrize("command", ["indent", "penetration-energy", "critical-inflation", "failure-map", "run",
                                     "collect"])
def test_every_help_explains_the_quantities(invoke, command):
    """Each --help says the quantities are nondimensional and what J0 and the scalings are."""
    r = invoke(command, "--help")
    assert r.exit_code == 0
    text = " ".join(r.stdout.split())
    assert "nondimensional" in text and "R = 1" in text and "G = 1" in text and "J0" in text and "F/(G r0)" in text


def test_run_help_lists_every_spec_key(invoke):
    """membrane run --help names every key of every command's spec."""
    from membrane_cli.specs import SPECS

    text = " ".join(invoke("run", "--help").stdout.split())
    for model in SPECS.values():
        for key in model.model_fields:
            assert key in text, key


def test_benchmark_help_defines_its_scenes(invoke):
    """membrane benchmark --help defines every scene (J0, rho, r0 of each)."""
    from membrane_cli.devtools.benchmark_points import SCENES

    text = invoke("benchmark", "--help").stdout
    for name, scene in SCENES.items():
        line = next(ln for ln in text.splitlines() if ln.strip().startswith(name + " "))
        assert f"J0 = {scene.J0:g}" in line or f"J0 = {scene.J0:g}" in text, name


def test_reproduce_help_has_no_misleading_figures_default(invoke):
    """reproduce --figures follows the stored spec; the help does not claim a fixed default."""
    text = " ".join(invoke("reproduce", "--help").stdout.split())
    assert "as the stored spec says" in text and "[default: on]" not in text


def test_figure_options_reach_the_spec(fake_core, invoke, tmp_path):
    """--figure-size, --font-size, --style are spec fields (out of the run's hash); bad values exit 2."""
    r = invoke("indent", "--figure-size", "3.5,2.6", "--font-size", "8", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    spec = json.loads((run / "spec.json").read_text())
    assert spec["figure_size"] == [3.5, 2.6] and spec["font_size"] == 8.0 and spec["style"] is None
    r = invoke("indent", "--figure-size", "3", "--out", tmp_path / "bad")
    assert r.exit_code == 2 and "'figure_size' must be two numbers" in r.stderr
    r = invoke("indent", "--style", "no/such.mplstyle", "--out", tmp_path / "bad")
    assert r.exit_code == 2 and "'style' must be a matplotlib style file" in r.stderr
