"""Spec models: parsing of lists and ranges, the rules of issue 7, spec files and round trips."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from membrane_cli.errors import SpecError
from membrane_cli.specs import (
    CriticalInflationSpec,
    IndentSpec,
    PenetrationEnergySpec,
    dump_spec,
    parse_range,
    parse_values,
    read_spec_file,
    spec_from_file,
    validate,
)


def to_toml(data: dict) -> str:
    """A minimal TOML writer for flat specs (str, bool, number, list of numbers; None omitted)."""

    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v))

    return "".join(f"{k} = {value(v)}\n" for k, v in data.items() if v is not None)


# -- parsing ---------------------------------------------------------------------------------


def test_range_includes_stop_despite_binary_rounding():
    """0:1:0.1 has 11 values ending exactly at 1, printed as typed."""
    values = parse_range("0:1:0.1", "rho")
    assert len(values) == 11 and values[-1] == 1.0 and values[3] == 0.3


def test_range_off_grid_stop_is_not_exceeded():
    """A stop that is not on the grid is not passed: 0:1:0.3 ends at 0.9."""
    assert parse_range("0:1:0.3", "rho") == [0.0, 0.3, 0.6, 0.9]


def test_default_critical_grid_has_1891_values():
    """1.1:20:0.01 expands to 1891 values, first 1.1 and last 20."""
    J0 = CriticalInflationSpec().J0
    assert len(J0) == 1891 and J0[0] == 1.1 and J0[-1] == 20.0


def test_lists_ranges_and_numbers_mix():
    """Comma lists, ranges, numbers and numeric strings are all accepted and flattened."""
    assert parse_values("0.01, 0.1:0.3:0.1", "rho") == (0.01, 0.1, 0.2, 0.3)
    assert parse_values([0.1, "0.2"], "rho") == (0.1, 0.2)
    assert parse_values(2, "J0") == (2.0,)
    assert str(parse_values("-0", "rho")[0]) == "0.0"  # not "-0.0" in a table


@pytest.mark.parametrize(
    "text, fragment",
    [("0:1:0", "step must be > 0"), ("0:1:-0.1", "step must be > 0"), ("1:0:0.1", "stop >= start"),
     ("0:1", "start:stop:step"), ("", "must not be empty"), ("0.1,,0.2", "empty item"),
     ("nan", "finite"), ("inf", "finite"), ("0.1,abc", "must be a number"), ("0:1e9:1e-9", "at most"),
     ("١٥", "must be a number"), ("１５", "must be a number"), ("1_0", "must be a number")],
)
def test_bad_lists_are_rejected_naming_the_parameter(text, fragment):
    """Zero, negative and wrong-direction steps, empties, NaN, inf and text name 'rho'."""
    with pytest.raises(ValueError) as exc:
        parse_values(text, "rho")
    assert fragment in str(exc.value) and "'rho'" in str(exc.value)


# -- rules (issue 7, bad input) --------------------------------------------------------------


@pytest.mark.parametrize(
    "data, message",
    [
        ({"J0": 1}, "'J0' must be > 1: 1"),
        ({"J0": "0.5"}, "'J0' must be > 1: 0.5"),
        ({"rho": 0}, "'rho' must be > 0: 0"),
        ({"rho": -0.1}, "'rho' must be > 0: -0.1"),
        ({"J0": 1.5, "rho": 0.7}, "'rho' must be <= min(J0 - 1, 1) = 0.5 for J0 = 1.5: 0.7"),
        ({"rho": 1.2}, "'rho' must be <= min(J0 - 1, 1) = 1 for J0 = 15: 1.2"),
        ({"r0": 1.0}, "'r0' must be > 1 (an uninflated membrane is slack): 1"),
        ({"r0": 0.9}, "'r0' must be > 1"),
        ({"tol": 0}, "'tol' must be in (0, 0.1]: 0"),
        ({"tol": -1e-6}, "'tol' must be in (0, 0.1]: -1e-06"),
        ({"tol": 0.2}, "'tol' must be in (0, 0.1]: 0.2"),
        ({"tol": "nan"}, "'tol' must be a finite number: 'nan'"),
        ({"tol": "abc"}, "'tol' must be a number: 'abc'"),
        ({"until": 0}, "'until' must be in (0, 1)"),
        ({"until": 1.0}, "'until' must be in (0, 1)"),
        ({"until": "inf"}, "'until' must be a finite number"),
        ({"profiles_at": "0.5,1.5"}, "'profiles_at' must be in (0, 1)"),
        ({"pressure": "fixed"}, "'pressure' must be one of 'volume' or 'constant': 'fixed'"),
        ({"material": "rubber"}, "'material' must be one of"),
        ({"stop_on_energy": "yes"}, "'stop_on_energy' must be true or false: 'yes'"),
        ({"tol": True}, "'tol' must be a number: True"),
        ({"bogus": 1}, "unknown key 'bogus'"),
        ({"rho": "0.1,0.1"}, "'rho' must not repeat a value"),
    ],
)
def test_indent_rules(data, message):
    """Each bad indent input gives one line naming the parameter, the rule and the value."""
    with pytest.raises(SpecError) as exc:
        validate(IndentSpec, data)
    text = str(exc.value)
    assert message in text and "\n" not in text


def test_rho_domain_applies_to_every_combination():
    """With several J0, a rho outside the smallest J0's domain is rejected for indent."""
    with pytest.raises(SpecError, match="for J0 = 1.2: 0.5"):
        validate(IndentSpec, {"J0": "1.2,15", "rho": 0.5})


def test_neo_hookean_needs_no_penetration_domain():
    """The neo-Hookean material has no E_p, so rho above min(J0 - 1, 1) is allowed."""
    spec = validate(IndentSpec, {"material": "neo-hookean", "J0": 1.2, "rho": 0.9})
    assert spec.cases() == [(1.2, 0.9, 1.5)]


def test_options_the_neo_hookean_material_does_not_use_are_noted():
    """--stop-on-energy asks for an energy failure the neo-Hookean membrane has none of (no
    E_p): a note says so, as for J0, and a Varga spec has no such note."""
    notes = validate(IndentSpec, {"material": "neo-hookean", "stop_on_energy": True}).notes()
    assert any(n.startswith("'stop_on_energy' is not used by the neo-hookean material") for n in notes)
    assert not any("stop_on_energy" in n for n in validate(IndentSpec, {"stop_on_energy": True}).notes())


def test_penetration_range_is_clipped_per_J0_but_not_beyond_every_domain():
    """rho values beyond one J0's domain are skipped (noted); beyond all J0's they are rejected."""
    spec = validate(PenetrationEnergySpec, {"J0": "1.5,15", "rho": "0:1:0.1"})
    assert (1.5, 0.6) not in spec.pairs() and (15.0, 1.0) in spec.pairs() and (1.5, 0.5) in spec.pairs()
    assert any("J0 = 1.5" in n for n in spec.notes())
    with pytest.raises(SpecError, match="'rho' must be <= min"):
        validate(PenetrationEnergySpec, {"J0": 1.5, "rho": 0.7})
    with pytest.raises(SpecError, match="'J0' must be > 1"):
        validate(PenetrationEnergySpec, {"J0": "1,2"})


def test_profiles_beyond_until_warn_but_validate():
    """--profiles-at beyond --until is a warning, not a failure."""
    spec = validate(IndentSpec, {"until": 0.3, "profiles_at": "0.1,0.5"})
    assert any("0.5" in n for n in spec.notes())


def test_specs_are_frozen():
    """Specs cannot be changed after validation."""
    spec = IndentSpec()
    with pytest.raises(Exception):
        spec.tol = 1e-3  # type: ignore[misc]


def test_hyphenated_keys_are_accepted():
    """Spec-file keys may be written as on the command line (energy-formula)."""
    assert validate(IndentSpec, {"energy-formula": "thesis"}).energy_formula == "thesis"


# -- spec files ------------------------------------------------------------------------------


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.mark.parametrize("suffix", ["toml", "json", "yaml"])
def test_spec_file_round_trip(tmp_path, suffix):
    """A spec written as TOML, JSON or YAML reads back equal to the original."""
    import yaml

    spec = validate(IndentSpec, {"J0": "10,15", "rho": "0.1:0.5:0.2", "until": 0.4, "profiles_at": "0.1",
                                 "pressure": "constant", "tol": 1e-5, "figures": False})
    data = dump_spec(spec)
    text = {"toml": to_toml, "json": json.dumps, "yaml": yaml.safe_dump}[suffix](data)
    back = spec_from_file(_write(tmp_path, f"s.{suffix}", text))
    assert back == spec


def test_flags_override_the_file(tmp_path):
    """Values given with --spec are overridden by flags; the file's other values stay."""
    p = _write(tmp_path, "s.toml", 'command = "indent"\nrho = [0.1, 0.2]\ntol = 1e-4\n')
    spec = spec_from_file(p, "indent", {"tol": "1e-5"})
    assert spec.rho == (0.1, 0.2) and spec.tol == 1e-5


@pytest.mark.parametrize(
    "name, text, fragment",
    [
        ("a.toml", 'command = "indent"\nrho = [0.1,\n', "malformed TOML"),
        ("a.json", '{"command": "indent", "rho": }', "malformed JSON"),
        ("a.yaml", "command: indent\nrho: [0.1\n", "malformed YAML"),
        ("a.toml", 'command = "indent"\nbogus = 1\n', "unknown key 'bogus'"),
        ("a.toml", 'command = "indent"\ntol = "small"\n', "'tol' must be a number: 'small'"),
        ("a.toml", "rho = 0.1\n", "'command' is required"),
        ("a.toml", 'command = "dance"\n', "'command' must be one of"),
        ("a.yaml", "- 1\n- 2\n", "must hold a table"),
        ("a.txt", "x", "must end in .toml"),
    ],
)
def test_bad_spec_files(tmp_path, name, text, fragment):
    """Malformed files give the parse location; unknown keys and wrong types name the key."""
    with pytest.raises(SpecError) as exc:
        spec_from_file(_write(tmp_path, name, text))
    assert fragment in str(exc.value) and "\n" not in str(exc.value)


def test_parse_errors_carry_a_location(tmp_path):
    """TOML and JSON parse errors say where (line and column)."""
    for name, text in [("b.toml", "a = \n"), ("b.json", "{\n  \"a\": ,\n}")]:
        with pytest.raises(SpecError, match="line 2|line 1"):
            read_spec_file(_write(tmp_path, name, text))


def test_toml_falls_back_to_tomli(tmp_path, monkeypatch):
    """Without tomllib (Python 3.10) a TOML spec is read with its backport tomli, not rejected."""
    import sys
    import tomllib

    monkeypatch.setitem(sys.modules, "tomllib", None)  # import tomllib raises ImportError
    monkeypatch.setitem(sys.modules, "tomli", tomllib)  # the backport has the same interface
    spec = spec_from_file(_write(tmp_path, "s.toml", 'command = "indent"\nrho = [0.1, 0.2]\ntol = 1e-4\n'))
    assert spec.rho == (0.1, 0.2) and spec.tol == 1e-4


def test_command_mismatch_with_spec_flag(tmp_path):
    """A file for one command cannot be used with --spec of another."""
    p = _write(tmp_path, "s.json", '{"command": "penetration-energy"}')
    with pytest.raises(SpecError, match="used with 'indent'"):
        spec_from_file(p, "indent")


# -- properties (issue 7) --------------------------------------------------------------------

finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def indent_specs(draw):
    J0 = draw(st.floats(1.001, 1000, **finite))
    rho = draw(st.floats(1e-6, 1.0, **finite).filter(lambda r: r <= min(J0 - 1, 1)))
    data = {
        "J0": [J0], "rho": [rho], "r0": draw(st.lists(st.floats(1.0001, 10, **finite), min_size=1, max_size=3,
                                                      unique_by=lambda x: f"{x:.12g}")),
        "tol": draw(st.floats(1e-10, 0.1, **finite)),
        "pressure": draw(st.sampled_from(["volume", "constant"])),
        "stop_on_energy": draw(st.booleans()),
    }
    if draw(st.booleans()):
        data["until"] = draw(st.floats(1e-6, 0.999999, **finite))
    return data


@settings(max_examples=60, deadline=None)
@given(indent_specs())
def test_valid_specs_round_trip_through_toml_and_json(data):
    """Specs that validate come back unchanged through TOML and JSON."""
    import tomllib

    spec = validate(IndentSpec, data)
    dumped = dump_spec(spec)
    assert validate(IndentSpec, json.loads(json.dumps(dumped))) == spec
    assert validate(IndentSpec, tomllib.loads(to_toml(dumped))) == spec


@settings(max_examples=60, deadline=None)
@given(st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=8)))
def test_tol_is_valid_only_inside_its_interval(value):
    """Any tol outside [1e-10, 0.1] (or not a finite number; text with "_", which float() reads
    as digits, is not one) is a SpecError, never a crash."""
    try:
        x = math.nan if isinstance(value, str) and "_" in value else float(value)
    except ValueError:
        x = math.nan
    ok = math.isfinite(x) and 1e-10 <= x <= 0.1
    if ok:
        assert validate(IndentSpec, {"tol": value}).tol == x
    else:
        with pytest.raises(SpecError, match="'tol'"):
            validate(IndentSpec, {"tol": value})


def test_domain_boundary_survives_rounding_of_J0_minus_1():
    """1.9 - 1 is 0.8999999999999999 in binary, yet rho = 0.9 is inside the domain of J0 = 1.9."""
    assert validate(IndentSpec, {"J0": 1.9, "rho": 0.9}).rho == (0.9,)
    with pytest.raises(SpecError):
        validate(IndentSpec, {"J0": 1.9, "rho": 0.9000001})


def test_numpy_and_pandas_values_are_numbers_and_lists():
    """A notebook's values: numpy arrays and scalars, pandas Series; np.bool_ and a 2-D array
    are not numbers (rejected naming the option)."""
    import numpy as np
    import pandas as pd

    from membrane_cli.specs import IndentSpec, PenetrationEnergySpec

    assert IndentSpec(J0=np.linspace(10, 15, 2)).J0 == (10.0, 15.0)
    assert IndentSpec(J0=5, rho=np.int64(1), r0=np.float32(1.5)).r0 == (1.5,)
    assert PenetrationEnergySpec(J0=pd.Series([2.0, 5.0])).J0 == (2.0, 5.0)
    assert IndentSpec(J0=range(10, 12)).J0 == (10.0, 11.0)
    for bad in (np.True_, np.array([[10.0, 15.0], [2.0, 3.0]]), np.array([np.nan])):
        with pytest.raises(ValueError, match="J0"):
            IndentSpec(J0=bad)


def test_fit_data_may_be_a_path(tmp_path):
    from pathlib import Path

    from membrane_cli.specs import FitSpec

    data = Path(__file__).resolve().parents[1] / "examples" / "indentation_curve.csv"
    a = FitSpec(data=data, length_unit="um", force_unit="nN", indenter_radius=2, inflated_radius=10)
    b = FitSpec(data=str(data), length_unit="um", force_unit="nN", indenter_radius=2, inflated_radius=10)
    assert a.data == b.data == str(data)


def test_the_default_rho_grid_is_cut_to_the_domain_a_given_rho_is_checked():
    """penetration-energy --J0 1.5: the default grid 0:1:0.01 keeps rho <= 0.5 (it failed on
    0.51, a value nobody typed); a rho given outside every J0's domain is still bad input."""
    from membrane_cli.specs import PenetrationEnergySpec

    spec = PenetrationEnergySpec(J0=1.5)
    assert any("skipped" in n for n in spec.notes())
    with pytest.raises(ValueError, match="'rho' must be <="):
        PenetrationEnergySpec(J0=1.5, rho=[0.3, 0.7])


@pytest.mark.parametrize("suffix, text", [(".toml", 'command = "indent"\nJ0 = 12\n'),
                                          (".json", '{"command": "indent", "J0": 12}'),
                                          (".yaml", "command: indent\nJ0: 12\n")])
def test_a_spec_file_with_a_byte_order_mark_reads_as_without(tmp_path, suffix, text):
    from membrane_cli.specs.values import read_spec_file

    path = tmp_path / f"spec{suffix}"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    assert read_spec_file(path) == {"command": "indent", "J0": 12}


def test_unit_scales_are_bounded_so_the_scaled_columns_stay_finite():
    from membrane_cli.specs import IndentSpec

    ok = IndentSpec(radius=1e30, length_unit="nm", modulus=1e30, force_unit="pN")
    assert ok.modulus == 1e30
    for kw in (dict(modulus=1e308), dict(modulus=1e-31), dict(radius=1e31, modulus=None)):
        args = dict(radius=1.0, length_unit="m", modulus=1.0, force_unit="pN")
        args.update(kw)
        args = {k: v for k, v in args.items() if v is not None}
        if "modulus" not in args:
            args.pop("force_unit")
        with pytest.raises(ValueError, match=r"must be in \[1e-30, 1e\+30\]"):
            IndentSpec(**args)


def test_fit_needs_two_columns():
    from pathlib import Path

    from membrane_cli.specs import FitSpec

    data = Path(__file__).resolve().parents[1] / "examples" / "indentation_curve.csv"
    with pytest.raises(ValueError, match="must be two columns"):
        FitSpec(data=data, length_unit="um", force_unit="nN", indenter_radius=2, inflated_radius=10,
                d_column="d", F_column="d")


def test_a_flag_at_fault_is_not_blamed_on_the_spec_file(tmp_path):
    """A value given on the command line overrides the file's: its error names no file."""
    from membrane_cli.errors import SpecError
    from membrane_cli.specs import spec_from_file

    path = tmp_path / "spec.toml"
    path.write_text('command = "indent"\nJ0 = 12\n')
    with pytest.raises(SpecError) as info:
        spec_from_file(path, "indent", {"tol": 0.5})
    assert "tol" in str(info.value) and str(path) not in str(info.value)
    path.write_text('command = "indent"\nJ0 = 0.5\n')
    with pytest.raises(SpecError, match=f"^{path}: 'J0'"):
        spec_from_file(path, "indent", {"tol": 1e-6})


def test_a_number_that_underflows_is_named_as_typed():
    from membrane_cli.specs.values import parse_number

    with pytest.raises(ValueError, match=r"too small for a float.*'1e-400'"):
        parse_number("1e-400", "radius")
    assert parse_number("0e5", "x") == 0.0 and parse_number("0.000", "x") == 0.0
    assert parse_number("1e-300", "x") == 1e-300
