"""Properties of issue 7 (hypothesis): spec round trips for every command, and bad specs never run.

The penetration-energy properties (positive, increasing in rho, decreasing in J0) are in
tests/test_penetration.py, and the TOML/JSON round trip of ``indent`` specs is in
tests/test_specs.py; this module adds the other commands, the round trip through real spec files
and ``spec.json``, and the guarantee that a spec which does not validate never reaches work.
"""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from membrane_cli.errors import SpecError
from membrane_cli.specs import (
    CriticalInflationSpec,
    IndentSpec,
    PenetrationEnergySpec,
    dump_spec,
    spec_from_file,
    validate,
)
from test_specs import to_toml

finite = dict(allow_nan=False, allow_infinity=False)
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _values(strategy, max_size=3):
    # distinct as the case ids write them (12 significant digits): closer values are bad input
    return st.lists(strategy, min_size=1, max_size=max_size, unique_by=lambda x: f"{x:.12g}")


@st.composite
def penetration_specs(draw):
    J0 = draw(_values(st.floats(1.001, 1000, **finite)))
    top = max(min(j - 1.0, 1.0) for j in J0)
    rho = draw(_values(st.floats(0.0, 1.0, **finite).map(lambda u: u * top)))
    return {"command": "penetration-energy", "J0": J0, "rho": rho,
            "formula": draw(st.sampled_from(["corrected", "thesis", "quadrature"])),
            "figures": draw(st.booleans()), "format": draw(st.sampled_from(["png", "pdf", "svg"]))}


@st.composite
def critical_specs(draw):
    J0 = draw(_values(st.floats(1.001, 1000, **finite)))
    top = max(min(j - 1.0, 1.0) for j in J0)
    data = {"command": "critical-inflation", "J0": J0,
            "rho": draw(_values(st.floats(0.0, 1.0, **finite).map(lambda u: u * top))),
            "formula": draw(st.sampled_from(["corrected", "thesis"])),
            "pressure_J0": draw(_values(st.floats(1.001, 1000, **finite)))}
    if draw(st.booleans()):
        data["r0"] = draw(_values(st.floats(1.0, 10.0, **finite)))
    return data


@st.composite
def indent_specs(draw):
    J0 = draw(st.floats(1.001, 1000, **finite))
    data = {"command": "indent", "J0": [J0],
            "rho": draw(_values(st.floats(1e-6, 1.0, **finite).map(lambda u: u * min(J0 - 1, 1)))),
            "r0": draw(_values(st.floats(1.0001, 10, **finite))),
            "tol": draw(st.floats(1e-10, 0.1, **finite)),  # specs.TOL_MIN
            "pressure": draw(st.sampled_from(["volume", "constant"])),
            "energy_formula": draw(st.sampled_from(["corrected", "thesis"])),
            "profiles_at": draw(st.lists(st.floats(1e-6, 0.999999, **finite), max_size=3, unique=True))}
    if draw(st.booleans()):
        data["until"] = draw(st.floats(1e-6, 0.999999, **finite))
    return data


MODELS = {"indent": IndentSpec, "penetration-energy": PenetrationEnergySpec,
          "critical-inflation": CriticalInflationSpec}


@settings(max_examples=40, **SETTINGS)
@given(st.one_of(indent_specs(), penetration_specs(), critical_specs()), st.sampled_from(["toml", "json"]))
def test_valid_specs_round_trip_through_spec_files(tmp_path_factory, data, fmt):
    """Any spec that validates, written as a TOML or JSON file and read back, is unchanged."""
    spec = validate(MODELS[data["command"]], data)
    dumped = dump_spec(spec)
    path = tmp_path_factory.mktemp("spec") / f"spec.{fmt}"
    path.write_text(to_toml(dumped) if fmt == "toml" else json.dumps(dumped))
    assert spec_from_file(path) == spec
    # and spec.json (what a run folder stores and `membrane reproduce` reads) is a fixed point
    assert dump_spec(spec_from_file(path)) == dumped


# -- bad specs never reach work ----------------------------------------------------------------

#: (key, value) that breaks a rule of IndentSpec whatever the rest of a valid spec holds
BREAKERS = st.sampled_from([
    ("J0", 1.0), ("J0", 0.5), ("J0", -2.0), ("J0", "nan"), ("J0", "inf"), ("J0", "abc"), ("J0", True),
    ("rho", 0.0), ("rho", -0.1), ("rho", 1.5), ("rho", "0.5:0.1:0.1"), ("rho", "0.1:0.5:0"), ("rho", "0.1:0.5:-1"),
    ("rho", ""), ("rho", [[0.1]]), ("rho", None), ("r0", 1.0), ("r0", 0.2), ("r0", "NaN"), ("r0", "-inf"),
    ("until", 0.0), ("until", 1.0), ("until", 7.0), ("until", "nan"), ("profiles_at", [1.5]), ("profiles_at", [0.0]),
    ("tol", 0.0), ("tol", -1e-6), ("tol", 0.5), ("tol", "small"), ("pressure", "fixed"), ("material", "steel"),
    ("stop_on_energy", "yes"), ("figures", "no"), ("format", "gif"), ("bogus", 1), ("rhoo", 0.2),
])


@st.composite
def invalid_indent_specs(draw):
    data = draw(indent_specs())
    key, value = draw(BREAKERS)
    data[key] = value
    return data


@pytest.fixture
def tripwire(monkeypatch):
    """Every way into work: the job runner, the API's core call and the core itself."""
    calls = []

    def trip(*a, **kw):
        calls.append(kw)
        raise AssertionError("an invalid spec reached the solver")

    monkeypatch.setattr("membrane_cli.runner.run_job", trip)
    monkeypatch.setattr("membrane_cli.api._run_indentation", trip)
    monkeypatch.setattr("membrane_cli.core.continuation.run_indentation", trip)
    return calls


@settings(max_examples=60, **SETTINGS)
@given(invalid_indent_specs())
def test_invalid_specs_never_reach_the_solver(tripwire, tmp_path_factory, data):
    """A spec that does not validate: SpecError from the API, exit 2 from `membrane run`, no solve."""
    from typer.testing import CliRunner

    from membrane_cli import api
    from membrane_cli.cli import app

    with pytest.raises(SpecError):
        validate(IndentSpec, data)
    with pytest.raises(SpecError):
        api.indent({k: v for k, v in data.items() if k != "command"})
    path = tmp_path_factory.mktemp("bad") / "spec.json"
    path.write_text(json.dumps(data))
    out = path.parent / "runs"
    r = CliRunner().invoke(app, ["run", str(path), "--out", str(out)])
    assert r.exit_code == 2 and r.stderr.count("\n") == 1, r.stderr
    assert not out.exists() and tripwire == []


@settings(max_examples=80, **SETTINGS)
@given(st.dictionaries(st.sampled_from(["J0", "rho", "formula", "r0", "pressure_J0", "tol", "until"]),
                       st.one_of(st.floats(), st.text(max_size=6), st.booleans(), st.none(),
                                 st.lists(st.floats(), max_size=3)), max_size=4),
       st.sampled_from(["penetration-energy", "critical-inflation"]))
def test_closed_form_specs_validate_or_never_run(tripwire, data, command):
    """Arbitrary penetration-energy / critical-inflation input: a finite valid spec, or exit 2 unrun."""
    import typer

    from membrane_cli.cli import _run

    try:
        spec = validate(MODELS[command], {"command": command, **data})
    except SpecError as exc:
        assert "\n" not in str(exc)
        if None in data.values():
            return  # on the command line None means "flag not given", so that spec differs
        with pytest.raises(typer.Exit) as ex:  # the CLI path: exit 2 before the job runner
            _run(command, None, data, json_out=False, quiet=True)
        assert ex.value.exit_code == 2 and tripwire == []
        return
    for key in ("J0", "rho"):
        assert all(math.isfinite(x) for x in getattr(spec, key))
