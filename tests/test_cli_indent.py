"""`membrane indent` wiring through typer's CliRunner, against a fake core (see conftest.py)."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from conftest import run_folders
from membrane_cli.core.results import ALL_COLUMNS, STATE_COLUMNS


def test_defaults_reach_the_core(fake_core, invoke, tmp_path):
    """With no options the case is J0 = 15, rho = 0.5, r0 = 1.5, volume-controlled, tol 1e-6 (path
    rows at 1e-3)."""
    r = invoke("indent", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    (call,) = fake_core.calls
    assert call == dict(J0=15.0, r0=1.5, rho=0.5, pressure="volume", until=None, tol=1e-6, path_tol=1e-3,
                        method="collocation", stop_on_energy=False, profiles_at=())


def test_every_combination_is_a_case(fake_core, invoke, tmp_path):
    """--J0 and --rho lists give every combination, one table each, in one run folder."""
    r = invoke("indent", "--J0", "10,15", "--rho", "0.1:0.2:0.1", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    assert [(c["J0"], c["rho"]) for c in fake_core.calls] == [(10, 0.1), (10, 0.2), (15, 0.1), (15, 0.2)]
    (run,) = run_folders(tmp_path)
    names = sorted(p.name for p in (run / "tables").iterdir())
    assert names == ["J10_rho0.1_r1.5.csv", "J10_rho0.2_r1.5.csv", "J15_rho0.1_r1.5.csv", "J15_rho0.2_r1.5.csv",
                     "summary.csv"]


def test_options_pass_through(fake_core, invoke, tmp_path):
    """pressure, until, stop-on-energy, profiles-at and tol reach the core unchanged."""
    r = invoke("indent", "--pressure", "constant", "--until", "0.3", "--stop-on-energy", "--profiles-at", "0.1,0.2",
               "--tol", "1e-4", "--r0", "2", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    (call,) = fake_core.calls
    assert call == dict(J0=15.0, r0=2.0, rho=0.5, pressure="constant", until=0.3, tol=1e-4, path_tol=1e-3,
                        method="collocation", stop_on_energy="corrected", profiles_at=(0.1, 0.2))


@pytest.mark.parametrize("args, path_tol", [(("--path-tol", "1e-4"), 1e-4), (("--tol", "1e-2"), 1e-2),
                                            (("--tol", "1e-5", "--path-tol", "1e-5"), 1e-5)])
def test_path_tol_reaches_the_core(fake_core, invoke, tmp_path, args, path_tol):
    """--path-tol reaches the core; by default it is 1e-3, or --tol where that is looser."""
    r = invoke("indent", *args, "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    (call,) = fake_core.calls
    assert call["path_tol"] == path_tol


@pytest.mark.parametrize("args, message", [
    (("--tol", "1e-4", "--path-tol", "1e-5"), "'path_tol' must be in [tol, 0.1] = [0.0001, 0.1]: 1e-05"),
    (("--path-tol", "0.2"), "'path_tol' must be in [tol, 0.1]"),
    (("--method", "shooting", "--path-tol", "1e-3"), "'path_tol' must stay at its default None with method"),
])
def test_bad_path_tol_exits_2_before_any_work(fake_core, invoke, tmp_path, args, message):
    """A path tolerance tighter than --tol, above 0.1, or given to the shooting baseline: exit 2."""
    r = invoke("indent", *args, "--out", tmp_path, "--no-figures")
    assert r.exit_code == 2 and message in r.stderr, r.stderr
    assert not fake_core.calls and not run_folders(tmp_path)


def test_method_shooting_reaches_the_baseline(fake_core, invoke, tmp_path):
    """--method shooting runs the thesis's baseline with pressure, until, stop-on-energy and profiles-at."""
    r = invoke("indent", "--pressure", "constant", "--until", "0.3", "--stop-on-energy", "--profiles-at", "0.1,0.2",
               "--method", "shooting", "--tol", "1e-6", "--no-stop-at-shank", "--r0", "2", "--out", tmp_path,
               "--no-figures")
    assert r.exit_code == 0, r.stderr
    (call,) = fake_core.calls
    # (tol and path_tol are the defaults the dispatcher drops for the baseline)
    assert call == dict(J0=15.0, r0=2.0, rho=0.5, pressure="constant", until=0.3, tol=1e-6, path_tol=1e-3,
                        method="shooting", stop_on_energy="corrected", profiles_at=(0.1, 0.2))


@pytest.mark.parametrize("formula", ["corrected", "thesis"])
def test_stop_on_energy_under_the_chosen_formula(fake_core, invoke, tmp_path, formula):
    """--stop-on-energy stops at the energy failure of the --energy-formula given (the core gets its name)."""
    r = invoke("indent", "--stop-on-energy", "--energy-formula", formula, "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    assert fake_core.calls[0]["stop_on_energy"] == formula


@pytest.mark.parametrize("flag, value", [("--tol", "1e-4"), ("--stop-at-shank", None)])
def test_method_shooting_rejects_collocation_options(fake_core, invoke, tmp_path, flag, value):
    """--tol and --stop-at-shank are not options of the baseline: exit 2 naming the option, no run folder."""
    r = invoke("indent", "--method", "shooting", flag, *([value] if value else []), "--out", tmp_path)
    assert r.exit_code == 2 and fake_core.calls == [] and run_folders(tmp_path) == []
    (line,) = r.stderr.splitlines()
    assert flag in line and "'shooting'" in line, line


def test_case_table_has_the_stable_columns_in_path_order(fake_core, invoke, tmp_path):
    """tables/<case>.csv has ALL_COLUMNS in order, one row per state, and the event column."""
    r = invoke("indent", "--profiles-at", "0.12", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    df = pd.read_csv(run / "tables" / "J15_rho0.5_r1.5.csv", keep_default_na=False)
    assert tuple(df.columns) == ALL_COLUMNS
    assert df["d_bar"].is_monotonic_increasing and len(df) == 6
    assert df["event"].iloc[-1] == "local_failure"
    prof = pd.read_csv(run / "tables" / "J15_rho0.5_r1.5_profile_0.12.csv")
    assert list(prof.columns) == ["phi", "u", "h", "lam", "mu", "J", "T1", "T2", "p_c", "region"]


def test_json_contract(fake_core, invoke, tmp_path):
    """--json prints exactly one JSON object with run_dir, status and per-case stop/events/table."""
    r = invoke("indent", "--rho", "0.1,0.5", "--json", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0, r.stderr
    obj = json.loads(r.stdout)  # the whole of stdout is one object
    assert r.stdout.strip().count("\n") == 0
    assert obj["status"] == "COMPLETED" and obj["run_dir"] == str(run_folders(tmp_path)[0].resolve())
    assert len(obj["cases"]) == 2
    case = obj["cases"][0]
    for key in ("J0", "rho", "r0", "pressure", "stop", "events", "table"):
        assert key in case
    assert case["stop"]["reason"] == "local_failure" and case["stop"]["d_bar"] == pytest.approx(0.2)
    assert set(ALL_COLUMNS) <= set(case["stop"])
    assert {"kind", "formula", "d_bar"} <= set(case["events"][0])
    assert pd.read_csv(case["table"]).shape[0] == 5


def test_summary_on_stdout_and_quiet(fake_core, invoke, tmp_path):
    """Without --json a summary table goes to stdout; --quiet prints nothing at all."""
    r = invoke("indent", "--out", tmp_path, "--no-figures")
    assert "local_failure" in r.stdout and "J15_rho0.5_r1.5" in r.stdout
    q = invoke("indent", "--out", tmp_path, "--no-figures", "--quiet")
    assert q.exit_code == 0 and q.stdout == "" and q.stderr == ""


def test_solver_failure_exits_3_and_keeps_the_table(fake_core, invoke, tmp_path):
    """A case ending in solver_failure gives exit 3; its table up to there is kept."""
    fake_core.stop_reason = "solver_failure"
    r = invoke("indent", "--json", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 3
    obj = json.loads(r.stdout)
    assert obj["cases"][0]["stop"]["reason"] == "solver_failure"
    assert len(pd.read_csv(obj["cases"][0]["table"])) == 5


def test_profiles_beyond_the_end_warn(fake_core, invoke, tmp_path):
    """--profiles-at beyond where the run ends is a warning on stderr, not a failure."""
    r = invoke("indent", "--profiles-at", "0.9", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0 and "warning" in r.stderr and "0.9" in r.stderr


def test_figures_are_written(fake_core, invoke, tmp_path):
    """Figures 4.2-4.12 and the deformed shapes are drawn from the tables."""
    r = invoke("indent", "--rho", "0.1,0.5", "--profiles-at", "0.1", "--format", "svg", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    figs = sorted(p.name for p in (run / "figures").iterdir())
    assert "fig4_06_lambda_0.svg" in figs and "fig4_12_dilation_ratio.svg" in figs
    assert "shapes_J15_rho0.1_r1.5.svg" in figs and len(figs) == 13


def test_constant_pressure_figures_are_4_13_to_4_15(fake_core, invoke, tmp_path):
    """The permeable case gets the volume, energy and dilation ratios as Figs. 4.13-4.15."""
    r = invoke("indent", "--pressure", "constant", "--rho", "0.1", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    figs = {p.stem for p in (run_folders(tmp_path)[0] / "figures").iterdir()}
    assert {"fig4_13_volume_ratio", "fig4_14_energy_ratio", "fig4_15_dilation_ratio"} <= figs
    assert "fig4_11_energy_ratio" not in figs


BAD = [
    (["--J0", "1"], "'J0' must be > 1"),
    (["--J0", "0.5,15"], "'J0' must be > 1"),
    (["--rho", "0"], "'rho' must be > 0"),
    (["--rho", "-0.2"], "'rho' must be > 0"),
    (["--J0", "1.5", "--rho", "0.7"], "'rho' must be <= min(J0 - 1, 1) = 0.5"),
    (["--r0", "1"], "'r0' must be > 1"),
    (["--r0", "nan"], "'r0' must be a finite number"),
    (["--tol", "inf"], "'tol' must be a finite number"),
    (["--tol", "tiny"], "'tol' must be a number"),
    (["--rho", "0.1:0.5:0"], "'rho' range step must be > 0"),
    (["--rho", "0.1:0.5:-0.1"], "'rho' range step must be > 0"),
    (["--rho", "0.5:0.1:0.1"], "'rho' range must have stop >= start"),
    (["--until", "1.5"], "'until' must be in (0, 1)"),
    (["--until", "0"], "'until' must be in (0, 1)"),
    (["--profiles-at", "-0.1"], "'profiles_at' must be in (0, 1)"),
    (["--tol", "0"], "'tol' must be in (0, 0.1]"),
    (["--tol", "0.5"], "'tol' must be in (0, 0.1]"),
    (["--pressure", "fixed"], "'pressure' must be one of"),
    (["--format", "gif"], "'format' must be one of"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input_exits_2_before_any_work(fake_core, invoke, tmp_path, args, message):
    """Bad input: exit 2, one line naming the parameter on stderr, no traceback, no folder, no solve."""
    out = tmp_path / "runs"
    r = invoke("indent", *args, "--out", out, "--no-figures")
    assert r.exit_code == 2
    assert message in r.stderr and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert r.stdout == "" and not out.exists() and fake_core.calls == []


def test_out_that_cannot_be_written_exits_2(fake_core, invoke, tmp_path):
    """An --out that is a file (so cannot hold run folders) is bad input: exit 2, nothing solved."""
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        r = invoke("indent", "--out", out, "--no-figures")
        assert r.exit_code == 2 and "'out'" in r.stderr and fake_core.calls == []


def test_spec_file_with_overriding_flags(fake_core, invoke, tmp_path):
    """--spec FILE supplies options; flags given on the command line override it."""
    spec = tmp_path / "s.toml"
    spec.write_text('command = "indent"\nrho = [0.1, 0.2]\ntol = 1e-4\nfigures = false\n')
    r = invoke("indent", "--spec", spec, "--tol", "1e-5", "--out", tmp_path / "runs")
    assert r.exit_code == 0, r.stderr
    assert [(c["rho"], c["tol"]) for c in fake_core.calls] == [(0.1, 1e-5), (0.2, 1e-5)]


@pytest.mark.parametrize("suffix", ["toml", "json", "yaml"])
def test_membrane_run_picks_the_command(fake_core, invoke, tmp_path, suffix):
    """`membrane run SPEC` reads TOML, JSON or YAML and runs its command."""
    text = {
        "toml": 'command = "indent"\nrho = 0.2\nfigures = false\n',
        "json": '{"command": "indent", "rho": 0.2, "figures": false}',
        "yaml": "command: indent\nrho: 0.2\nfigures: false\n",
    }[suffix]
    spec = tmp_path / f"s.{suffix}"
    spec.write_text(text)
    r = invoke("run", spec, "--out", tmp_path / "runs", "--json")
    assert r.exit_code == 0, r.stderr
    assert json.loads(r.stdout)["cases"][0]["rho"] == 0.2 and fake_core.calls[0]["rho"] == 0.2


@pytest.mark.parametrize(
    "text, message",
    [('command = "indent"\nrhoo = 0.2\n', "unknown key 'rhoo'"),
     ('command = "indent"\ntol = "big"\n', "'tol' must be a number"),
     ('command = "indent"\nrho = [0.2,\n', "malformed TOML"),
     ('rho = 0.2\n', "'command' is required")],
)
def test_membrane_run_rejects_bad_files(fake_core, invoke, tmp_path, text, message):
    """Unknown keys, wrong types and malformed files exit 2 naming the key or the location."""
    spec = tmp_path / "s.toml"
    spec.write_text(text)
    r = invoke("run", spec, "--out", tmp_path / "runs")
    assert r.exit_code == 2 and message in r.stderr and "Traceback" not in r.stderr
    assert fake_core.calls == [] and not (tmp_path / "runs").exists()


def test_state_columns_are_in_the_summary_row(fake_core, invoke, tmp_path):
    """The JSON stop carries every thesis output column at the stop, with its values."""
    r = invoke("indent", "--json", "--out", tmp_path, "--no-figures")
    stop = json.loads(r.stdout)["cases"][0]["stop"]
    assert all(stop[c] is not None for c in STATE_COLUMNS)
