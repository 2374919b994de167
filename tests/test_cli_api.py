"""The Python API mirrors the commands: same spec rules, one result per case, plain table dicts."""

from __future__ import annotations

import pytest

from membrane_cli import api
from membrane_cli.errors import SpecError
from membrane_cli.specs import IndentSpec


def test_indent_returns_one_result_per_case(fake_core):
    """api.indent(J0=..., rho=[...]) gives an IndentResult per combination, in case order."""
    results = api.indent(J0=[10, 15], rho=[0.1, 0.5], until=0.3)
    assert [(r.params["J0"], r.params["rho"]) for r in results] == [(10, 0.1), (10, 0.5), (15, 0.1), (15, 0.5)]
    assert all(r.stop.reason == "end_reached" for r in results)


def test_indent_accepts_a_spec_and_overrides(fake_core):
    """A spec object plus keyword options: the options win and are validated again."""
    (result,) = api.indent(IndentSpec(rho=(0.2,)), tol=1e-5)
    assert result.params["rho"] == 0.2 and fake_core.calls[0]["tol"] == 1e-5


def test_indent_on_state_sees_every_state(fake_core):
    """on_state(case, row) is called for every converged state with its case."""
    seen = []
    api.indent(rho=[0.1, 0.2], on_state=lambda case, row: seen.append((case.id, row["d_bar"])))
    assert len(seen) == 10 and seen[0][0] == "J15_rho0.1_r1.5" and seen[-1][0] == "J15_rho0.2_r1.5"


def test_api_rejects_bad_input_before_the_core(fake_core):
    """Bad options raise SpecError (a ValueError) naming the parameter; the core is never called."""
    with pytest.raises(SpecError, match="'rho' must be <= min"):
        api.indent(J0=1.5, rho=0.7)
    with pytest.raises(ValueError, match="unknown key 'rh'"):
        api.indent(rh=0.7)
    assert fake_core.calls == []


def test_penetration_energy_table_dict():
    """api.penetration_energy returns column lists; printed minus corrected is 1."""
    res = api.penetration_energy(J0=[2, 15], rho="0.1:0.3:0.1")
    t = res["table"]
    assert list(t) == ["J0", "rho", "E_p_over_AG", "E_p_thesis_over_AG"] and len(t["J0"]) == 6
    assert all(b - a == pytest.approx(1.0) for a, b in zip(t["E_p_over_AG"], t["E_p_thesis_over_AG"]))


def test_critical_inflation_crossover_by_rho():
    """api.critical_inflation reports the crossover per rho: about 2.146 printed, none corrected."""
    df = api.critical_inflation(J0="2:3:0.5", formula="thesis")
    assert list(df.columns) == list(api.CRITICAL_COLUMNS) and len(df) == 3
    assert df.attrs["crossover_J0"][0.0] == pytest.approx(2.1462, abs=1e-4)
    assert api.critical_inflation(J0="2:3:0.5").attrs["crossover_J0"] == {0.0: None}


def test_a_parallel_map_from_a_script_without_the_main_guard_says_so(tmp_path):
    """Each worker imports the script as it starts and calls the map again, which breaks the
    pool: the error names the missing guard, not a lost case alone."""
    import subprocess
    import sys

    script = tmp_path / "script.py"
    script.write_text("from membrane_cli import api\n"
                      "api.failure_map(J0=5, rho=[0.1, 0.5], r0=[2.5], workers=2)\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=tmp_path,
                         timeout=300)
    assert out.returncode != 0
    assert "WorkerLost" in out.stderr and "if __name__ == \"__main__\":" in out.stderr


def test_a_run_folders_spec_json_is_a_spec_for_the_api(fake_core, invoke, tmp_path):
    """api.indent(json.load(spec.json)): its output fields (out, figures, figure_size, ...) are
    the spec model's and accepted; a key that is no field is still rejected."""
    import json

    from conftest import run_folders
    from membrane_cli.errors import SpecError

    r = invoke("indent", "--J0", "12", "--no-figures", "--figure-size", "5,4", "--out", tmp_path / "runs")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path / "runs")
    spec = json.loads((run / "spec.json").read_text())
    assert "figure_size" in spec and "figures" in spec
    (res,) = api.indent(spec)
    assert res.params["J0"] == 12.0
    with pytest.raises(SpecError, match="unknown key 'bogus' in the spec"):
        api.indent({**spec, "bogus": 1})
