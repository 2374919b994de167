"""`membrane fit DATA.csv` wiring through typer's CliRunner: run folder, JSON, bad data.

The runs hold J0 and r0 fixed (G is then closed-form: one path to the data and one to the
failure), so the wiring is tested at the cost of an indent run; the fit itself is tested in
test_fitting.py.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from conftest import run_folders

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "indentation_curve.csv"
GEOM = ["--length-unit", "um", "--force-unit", "nN", "--indenter-radius", "2", "--inflated-radius", "10"]
FIXED = ["--fix", "J0=10", "--fix", "r0=1.25"]


def test_fit_writes_the_run_folder_and_the_issues_json(invoke, tmp_path):
    """JSON with run_dir, status, parameters (value, ci95, unit; R in the data's unit),
    rms_relative_residual, correlation, predicted_failure per formula and warnings; the tables
    and the figure in the run folder."""
    r = invoke("fit", EXAMPLE, *GEOM, *FIXED, "--out", tmp_path, "--json")
    assert r.exit_code == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["status"] == "COMPLETED"
    for key in ("run_dir", "parameters", "rms_relative_residual", "correlation",
                "predicted_failure", "warnings"):
        assert key in out
    p = out["parameters"]
    assert set(p) >= {"G", "J0", "r0", "R"}
    assert p["G"]["unit"] == "N/m" and p["R"]["unit"] == "um"
    assert p["J0"]["fixed"] and p["J0"]["value"] == 10 and p["r0"]["value"] == 1.25
    assert p["R"]["value"] == pytest.approx(8.0)
    lo, hi = p["G"]["ci95"]
    assert lo < p["G"]["value"] < hi and lo <= 0.05 <= hi  # the example was made at G = 0.05
    assert out["rms_relative_residual"] == pytest.approx(0.01, rel=0.3)  # 1% noise
    pf = out["predicted_failure"]
    assert set(pf) == {"corrected", "thesis"}
    assert pf["thesis"]["mode"] == "local" and pf["thesis"]["d"] == pytest.approx(11.0, rel=1e-3)
    assert pf["corrected"]["mode"] == "energy" and pf["corrected"]["before_indentation"]
    run = Path(out["run_dir"])
    names = sorted(x.name for x in (run / "tables").iterdir())
    assert names == ["data.csv", "fit_correlation.csv", "fit_curve.csv", "fit_failure.csv",
                     "fit_parameters.csv", "fit_points.csv"]
    assert (run / "figures" / "fit.png").stat().st_size > 10_000
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["status"] == "COMPLETED" and manifest["fit"]["parameters"]["G"]["unit"] == "N/m"
    pts = pd.read_csv(run / "tables" / "fit_points.csv")
    assert list(pts.columns) == ["d", "F", "F_model", "residual", "beyond_stop", "fitted"]
    assert len(pts) == 30 and not pts["beyond_stop"].any()
    assert (pts["F_model"] / pts["F"] - 1 - pts["residual"]).abs().max() < 1e-12
    spec = json.loads((run / "spec.json").read_text())
    assert spec["fix"] == {"J0": 10.0, "r0": 1.25} and Path(spec["data"]).is_absolute()


def test_fit_summary_and_messages(invoke, tmp_path):
    """Without --json: the parameter table on stdout, progress and warnings on stderr."""
    r = invoke("fit", EXAMPLE, *GEOM, *FIXED, "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    assert "membrane fit" in r.stdout and "N/m" in r.stdout and "predicted failure" in r.stdout
    assert "fitting G" in r.stderr and "warning:" in r.stderr


def test_fit_reproduces(invoke, tmp_path):
    """membrane reproduce reruns a fit from its spec.json and the tables match."""
    r = invoke("fit", EXAMPLE, *GEOM, *FIXED, "--out", tmp_path, "--no-figures", "--quiet")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    r = invoke("reproduce", run, "--quiet")
    assert r.exit_code == 0, r.stderr


def _csv(tmp_path, text, name="data.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("text, extra, message", [
    ("d,F\n1,1\n2,2\n", [], "at least as many points with d > 0 as unknowns (3): 2"),
    ("d,F\n1,1\n2,\n3,3\n", [], "'F' has no value in row 2 of data.csv: ''"),
    ("d,F\n1,1\n2\n3,3\n", [], "'F' has no value in row 2 of data.csv: ''"),
    ("d,F\n1,1\n2,nan\n3,3\n", [], "'F' has no value in row 2 of data.csv: 'nan'"),
    ("d,F\n1,1\n2,inf\n3,3\n", [], "'F' must be a finite number: 'inf' in row 2 of data.csv"),
    ("d,F\n1,1\n2,1_0\n3,3\n", [], "'F' must be a finite number: '1_0' in row 2 of data.csv"),
    ("d,F\n1,1\n2,\uff12\n3,3\n", [], "'F' must be a finite number: '\uff12' in row 2 of data.csv"),
    ("d,F\n0,1,0,5\n2,2\n3,3\n", [], "row 1 of data.csv has 4 cells, its header 2 (a decimal comma?"),
    ("d,F\n-1,1\n2,2\n3,3\n", [], "'d' (indentation) must be >= 0: -1 in row 1"),
    ("d,F\n1,1\n3,2\n2,3\n", [], "'d' (indentation) must be strictly increasing: 2 in row 3 after 3"),
    ("d,F\n1,1\n2,x\n3,3\n", [], "'F' must be a finite number: 'x' in row 2 of data.csv"),
    ("depth,F\n1,1\n2,2\n3,3\n", [], "'d_column' must name a column of data.csv (columns: depth, F): 'd'"),
    ("d,F\n1,1\n2,2\n3,3\n", ["--indenter-radius", "10"], "'indenter_radius' must be < 'inflated_radius'"),
    ("d,F\n1,1\n2,2\n3,3\n", ["--length-unit", "inch"], "'length_unit' must be one of m, mm, um, nm: 'inch'"),
    ("d,F\n1,1\n2,2\n3,3\n", ["--fix", "E=3"], "'fix' names a parameter of the varga fit (G, J0, r0): 'E'"),
    ("d,F\n1,1\n2,2\n3,3\n", ["--fix", "J0"], "'fix' must be NAME=VALUE (e.g. J0=15): 'J0'"),
    ("d,F\n1,1\n2,2\n3,3\n", ["--tol", "0.5"], "'tol' must be in (0, 0.01]: 0.5"),
    ("d,F,d\n1,1,1\n2,2,2\n3,3,3\n", [], "'d_column' names a column that data.csv has 2 times: 'd'"),
    ("d,F\n1,1\n2,2\n3,3\n", ["--fix", "J0=1.1"], "'fix' J0 must be > 1 + indenter_radius / inflated_radius = 1.2"),
])
def test_bad_data_exits_2_with_one_line_and_no_run_folder(invoke, tmp_path, text, extra, message):
    """Bad data, units or options: exit 2, one line on stderr naming the rule, nothing solved or written."""
    data = _csv(tmp_path, text)
    args = list(GEOM)
    for i in range(0, len(extra), 2):  # an extra flag replaces the default one
        if extra[i] in args:
            args[args.index(extra[i]) + 1] = extra[i + 1]
        else:
            args += extra[i:i + 2]
    r = invoke("fit", data, *args, "--out", tmp_path / "runs")
    assert r.exit_code == 2, (r.stdout, r.stderr)
    (line,) = r.stderr.strip().splitlines()
    assert message in line, line
    assert run_folders(tmp_path / "runs") == []


@pytest.mark.parametrize("drop, message", [
    ("--length-unit", "'length_unit' is required: one of m, mm, um, nm"),
    ("--force-unit", "'force_unit' is required: one of N, mN, uN, nN, pN"),
    ("--inflated-radius", "'inflated_radius' is required"),
])
def test_missing_units_or_radii_exit_2(invoke, tmp_path, drop, message):
    """Units and radii have no default: leaving one out is bad input."""
    args = list(GEOM)
    i = args.index(drop)
    del args[i:i + 2]
    r = invoke("fit", EXAMPLE, *args, "--out", tmp_path)
    assert r.exit_code == 2 and message in r.stderr and run_folders(tmp_path) == []


def test_missing_data_file_exits_2(invoke, tmp_path):
    """A data file that is not there, or no data file at all."""
    r = invoke("fit", tmp_path / "nope.csv", *GEOM, "--out", tmp_path)
    assert r.exit_code == 2 and "'data' file not found" in r.stderr
    r = invoke("fit", *GEOM, "--out", tmp_path)
    assert r.exit_code == 2 and "'data' is required" in r.stderr


def test_fit_help_lists_the_options(invoke):
    """--help names every option of the issue."""
    r = invoke("fit", "--help")
    assert r.exit_code == 0
    for flag in ("--d-column", "--F-column", "--length-unit", "--force-unit", "--indenter-radius",
                 "--inflated-radius", "--pressure", "--material", "--fix", "--json", "--out",
                 "--no-figures", "--quiet"):
        assert flag in r.stdout, flag


def test_fit_from_a_spec_file(invoke, tmp_path):
    """membrane run SPEC with command = "fit" (the data path relative to the current folder)."""
    spec = tmp_path / "fit.toml"
    spec.write_text(f'command = "fit"\ndata = "{EXAMPLE}"\nlength_unit = "um"\nforce_unit = "nN"\n'
                    f'indenter_radius = 2\ninflated_radius = 10\nfix = {{J0 = 10, r0 = 1.25}}\n'
                    f'figures = false\n')
    r = invoke("run", spec, "--out", tmp_path, "--json")
    assert r.exit_code == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["parameters"]["G"]["value"] == pytest.approx(0.05, rel=0.02)
    assert not math.isnan(out["rms_relative_residual"])


def test_a_relative_data_path_in_a_spec_file_is_found_next_to_it(invoke, tmp_path, monkeypatch):
    """data = "curve.csv" in specs/fit.toml is specs/curve.csv, from whatever folder runs it."""
    folder = tmp_path / "specs"
    folder.mkdir()
    (folder / "curve.csv").write_text(EXAMPLE.read_text())
    spec = folder / "fit.toml"
    spec.write_text('command = "fit"\ndata = "curve.csv"\nlength_unit = "um"\nforce_unit = "nN"\n'
                    'indenter_radius = 2\ninflated_radius = 10\nfix = {J0 = 10, r0 = 1.25}\nfigures = false\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    r = invoke("run", spec, "--out", tmp_path, "--json")
    assert r.exit_code == 0, r.stderr
    run_spec = json.loads((Path(json.loads(r.stdout)["run_dir"]) / "spec.json").read_text())
    assert Path(run_spec["data"]) == (folder / "curve.csv").resolve()


def test_api_fit_is_the_same_fit():
    """api.fit takes the spec's fields as keywords and gives the CLI's numbers."""
    from membrane_cli import api

    res = api.fit(data=str(EXAMPLE), length_unit="um", force_unit="nN", indenter_radius=2,
                  inflated_radius=10, fix={"J0": 10, "r0": 1.25})
    assert res.value("G") == pytest.approx(0.05, rel=0.02)
    assert res.as_dict()["parameters"]["R"]["unit"] == "um"


def test_neo_hookean_fit_has_no_predicted_failure(invoke, tmp_path):
    """--material neo-hookean: unknowns G and r0, no J0, no failure criterion (no failure table)."""
    r = invoke("fit", EXAMPLE, *GEOM, "--material", "neo-hookean", "--fix", "r0=1.25", "--out", tmp_path, "--json")
    assert r.exit_code == 0, r.stderr
    out = json.loads(r.stdout)
    assert "J0" not in out["parameters"] and out["predicted_failure"] == {}
    run = Path(out["run_dir"])
    assert not (run / "tables" / "fit_failure.csv").exists() and (run / "figures" / "fit.png").exists()


def test_solver_failure_on_the_way_to_the_prediction_exits_3(invoke, tmp_path, monkeypatch):
    """The fitted model's path beyond the data ends in a solver failure (the fake core): the fit
    is kept, the warning says where, the failure not met before is 'unknown', exit 3."""
    from conftest import FakeCore

    fake = FakeCore()

    def core(material, *, until=None, dense=True, first_d_bar=None, path_tol=None, **kw):
        fake.stop_reason = "solver_failure" if until is None else "local_failure"
        kw.pop("keep_states", None)
        return fake(material, until=until, **kw)

    monkeypatch.setattr("membrane_cli.core.continuation.run_indentation", core)
    r = invoke("fit", EXAMPLE, *GEOM, *FIXED, "--out", tmp_path, "--json", "--no-figures")
    assert r.exit_code == 3, r.stderr
    out = json.loads(r.stdout)
    assert out["status"] == "COMPLETED" and out["prediction_stop"]["reason"] == "solver_failure"
    assert out["predicted_failure"]["thesis"]["mode"] == "unknown"
    assert "ended in a solver failure" in r.stderr
    assert out["parameters"]["G"]["value"] > 0
