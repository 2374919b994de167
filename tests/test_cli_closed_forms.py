"""`membrane penetration-energy` and `membrane critical-inflation` through the CLI (real core)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from conftest import run_folders


def _json(r):
    assert r.exit_code == 0, r.stderr
    return json.loads(r.stdout)


def test_penetration_energy_defaults_reproduce_fig_2_8(invoke, tmp_path):
    """Defaults: J0 in {2, 5, 10, 15}, rho 0:1:0.01 -> a 404-row table, both formulas, Fig. 2.8."""
    r = invoke("penetration-energy", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    df = pd.read_csv(run / "tables" / "penetration_energy.csv")
    assert list(df.columns) == ["J0", "rho", "E_p_over_AG", "E_p_thesis_over_AG"]
    assert len(df) == 404 and sorted(df["J0"].unique()) == [2, 5, 10, 15]
    np.testing.assert_allclose(df["E_p_thesis_over_AG"] - df["E_p_over_AG"], 1.0, rtol=0, atol=1e-12)
    assert (run / "figures" / "fig2_08_penetration_energy.png").is_file()
    assert json.loads((run / "manifest.json").read_text())["status"] == "COMPLETED"


def test_penetration_energy_json_carries_the_chosen_formula(invoke, tmp_path):
    """--json rows hold the chosen formula's E_p/(A G): the printed one tends to 1 as rho -> 0."""
    obj = _json(invoke("penetration-energy", "--J0", "15", "--rho", "0,0.5", "--formula", "thesis", "--json",
                       "--out", tmp_path, "--no-figures"))
    assert obj["formula"] == "thesis" and obj["status"] == "COMPLETED" and obj["run_dir"]
    assert [set(row) for row in obj["rows"]] == [{"J0", "rho", "E_p_over_AG"}] * 2
    assert obj["rows"][0]["E_p_over_AG"] == pytest.approx(1.0)
    corrected = _json(invoke("penetration-energy", "--J0", "15", "--rho", "0,0.5", "--json", "--out", tmp_path,
                             "--no-figures"))
    assert corrected["rows"][0]["E_p_over_AG"] == 0.0
    assert obj["rows"][1]["E_p_over_AG"] - corrected["rows"][1]["E_p_over_AG"] == pytest.approx(1.0)


def test_penetration_energy_quadrature_adds_a_checked_column(invoke, tmp_path):
    """--formula quadrature tabulates the integral next to the closed forms, agreeing with 'corrected'."""
    obj = _json(invoke("penetration-energy", "--J0", "2,15", "--rho", "0.1:1:0.3", "--formula", "quadrature",
                       "--json", "--out", tmp_path, "--no-figures"))
    df = pd.read_csv(obj["table"])
    np.testing.assert_allclose(df["E_p_quadrature_over_AG"], df["E_p_over_AG"], rtol=1e-10)


def test_penetration_energy_clips_each_J0_to_its_domain(invoke, tmp_path):
    """With J0 = 1.5 and 15, rho values above 0.5 are kept for 15 only, with a warning."""
    obj = _json(invoke("penetration-energy", "--J0", "1.5,15", "--rho", "0:1:0.1", "--json", "--out", tmp_path,
                       "--no-figures"))
    rho15 = [row["rho"] for row in obj["rows"] if row["J0"] == 15]
    rho1_5 = [row["rho"] for row in obj["rows"] if row["J0"] == 1.5]
    assert rho15[-1] == 1.0 and rho1_5[-1] == 0.5 and len(rho1_5) == 6


@pytest.mark.parametrize(
    "args, message",
    [(["--J0", "1"], "'J0' must be > 1"), (["--J0", "2", "--rho", "1.5"], "'rho' must be <= min(J0 - 1, 1) = 1"),
     (["--J0", "1.2", "--rho", "0.5"], "= 0.2 for J0 = 1.2: 0.5"), (["--rho", "1:0:0.1"], "stop >= start"),
     (["--rho", ""], "must not be empty"), (["--rho", "-0.1"], "'rho' must be >= 0"),
     (["--formula", "exact"], "'formula' must be one of")],
)
def test_penetration_energy_bad_input(invoke, tmp_path, args, message):
    """J0 <= 1, rho outside the domain, empty or reversed ranges: exit 2 before any folder."""
    r = invoke("penetration-energy", *args, "--out", tmp_path / "runs")
    assert r.exit_code == 2 and message in r.stderr and not (tmp_path / "runs").exists()


def test_critical_inflation_thesis_crossover(invoke, tmp_path):
    """With the printed formula the mode changes from local to energy at the reported crossover."""
    obj = _json(invoke("critical-inflation", "--formula", "thesis", "--J0", "1.5:4:0.1", "--json", "--out", tmp_path,
                       "--no-figures"))
    x = obj["crossover_J0"]
    assert 2.0 < x < 2.3
    for row in obj["rows"]:
        assert row["mode"] == ("local" if row["J0"] < x else "energy")
        assert row["r0_crit"] == pytest.approx(min(row["r0_local"], row["r0_energy"]))
    assert {"J0", "rho", "r0_crit", "mode", "r0_local", "r0_energy"} <= set(obj["rows"][0])


def test_critical_inflation_corrected_has_no_crossover(invoke, tmp_path):
    """With the corrected formula and rho -> 0 the energy mode governs every J0 (crossover null)."""
    r = invoke("critical-inflation", "--json", "--out", tmp_path, "--no-figures")
    obj = _json(r)
    assert obj["crossover_J0"] is None and obj["formula"] == "corrected"
    assert {row["mode"] for row in obj["rows"]} == {"energy"} and len(obj["rows"]) == 1891
    assert "energy mode governs for every J0" in r.stderr


def test_critical_inflation_pressure_table_and_warning(invoke, tmp_path):
    """The p R/G table has its maximum; a requested r0 beyond it draws a warning."""
    r = invoke("critical-inflation", "--J0", "2,15", "--r0", "1.2,1.5,2.5", "--pressure-J0", "15", "--json",
               "--out", tmp_path)
    obj = _json(r)
    assert obj["warnings"] and "2.5" in obj["warnings"][0] and "warning" in r.stderr
    p = pd.read_csv(obj["pressure_table"])
    assert list(p["r0"]) == [1.2, 1.5, 2.5] and list(p["beyond_max"]) == [False, False, True]
    crit = pd.read_csv(obj["table"])
    assert list(crit.columns) == ["J0", "rho", "r0_crit", "mode", "r0_local", "r0_energy", "r0_pmax", "p_max"]
    figs = {f.name for f in (run_folders(tmp_path)[0] / "figures").iterdir()}
    assert figs == {"fig4_16_critical_inflation.png", "inflation_pressure.png"}


def test_critical_inflation_bad_input(invoke, tmp_path):
    """J0 <= 1 and rho outside every J0's domain exit 2."""
    for args in (["--J0", "0.9"], ["--J0", "1.5", "--rho", "0.8"], ["--r0", "0.5"]):
        r = invoke("critical-inflation", *args, "--out", tmp_path / "runs")
        assert r.exit_code == 2 and "Traceback" not in r.stderr, args
    assert not (tmp_path / "runs").exists()


def test_reproduce_a_closed_form_run(invoke, tmp_path):
    """reproduce reruns a penetration-energy run and finds the same table (rtol 1e-9)."""
    invoke("penetration-energy", "--J0", "5", "--out", tmp_path, "--no-figures")
    (run,) = run_folders(tmp_path)
    r = invoke("reproduce", run)
    assert r.exit_code == 0 and "MATCH" in r.stdout and "1e-09" in r.stdout
