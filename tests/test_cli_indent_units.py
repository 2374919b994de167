"""`membrane indent` with physical units (issue 15): --radius / --inflated-radius, --modulus,
--length-unit, --force-unit add dimensional columns, against the fake core (conftest.py)."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from conftest import run_folders
from membrane_cli.core.results import ALL_COLUMNS
from membrane_cli.tables import comment_lines, read_table

DIMS = ["d", "F", "pressure", "contact_radius", "support_contact_radius"]


def test_dimensional_columns_follow_the_scalings(fake_core, invoke, tmp_path):
    """d = 2 r0 R d_bar, F = G r0 R F_bar, pressure = (G/R) p, contact radius a sin(-tau_c1):
    after the scaled columns, with the units in the header comment and the JSON."""
    r = invoke("indent", "--J0", "10", "--rho", "0.25", "--r0", "1.25", "--radius", "8", "--length-unit", "um",
               "--modulus", "0.05", "--force-unit", "nN", "--out", tmp_path, "--json")
    assert r.exit_code == 0, r.stderr
    out = json.loads(r.stdout)
    (case,) = out["cases"]
    assert case["units"] == {"d": "um", "F": "nN", "pressure": "Pa", "contact_radius": "um",
                             "support_contact_radius": "um"}
    assert case["scales"]["R"] == 8.0 and case["scales"]["a"] == pytest.approx(2.0)
    table = case["table"]
    (line,) = comment_lines(table)
    assert line.startswith("units: d [um], F [nN], pressure [Pa]") and "R = 8 um" in line
    df = read_table(table)
    assert list(df.columns) == list(ALL_COLUMNS) + DIMS
    R, r0, G, rho = 8e-6, 1.25, 0.05, 0.25
    assert np.allclose(df["d"], 2 * r0 * 8 * df["d_bar"])
    assert np.allclose(df["F"], G * r0 * R * df["F_bar"] * 1e9)
    assert np.allclose(df["pressure"], G / R * df["p"])
    assert np.allclose(df["contact_radius"], rho * 8 * np.sin(-df["tau_c1"]))
    assert np.allclose(df["support_contact_radius"], rho * 8 * df["u_c2_over_rho"])
    stop = case["stop"]
    assert stop["d"] == pytest.approx(2 * r0 * 8 * stop["d_bar"])
    assert stop["F"] == pytest.approx(G * r0 * R * stop["F_bar"] * 1e9)
    (run,) = run_folders(tmp_path)
    assert any(p.name.startswith("fig4_09_force") for p in (run / "figures").iterdir())  # figures read it


def test_inflated_radius_gives_R_per_case(fake_core, invoke, tmp_path):
    """--inflated-radius A: R = A / r0 for each r0 of the list; lengths only without --modulus."""
    r = invoke("indent", "--r0", "1.25,2", "--inflated-radius", "10", "--length-unit", "mm", "--out", tmp_path,
               "--no-figures", "--json")
    assert r.exit_code == 0, r.stderr
    cases = json.loads(r.stdout)["cases"]
    assert [c["scales"]["R"] for c in cases] == [pytest.approx(8.0), pytest.approx(5.0)]
    for c in cases:
        df = read_table(c["table"])
        assert list(df.columns) == list(ALL_COLUMNS) + ["d", "contact_radius", "support_contact_radius"]
        assert np.allclose(df["d"], 2 * 10 * df["d_bar"])  # d = 2 r0 R d_bar = 2 A d_bar
        assert set(c["units"].values()) == {"mm"}


def test_without_units_the_table_is_unchanged(fake_core, invoke, tmp_path):
    """No unit options: the case table has exactly the scaled columns and no comment line."""
    r = invoke("indent", "--out", tmp_path, "--no-figures", "--json")
    assert r.exit_code == 0, r.stderr
    (case,) = json.loads(r.stdout)["cases"]
    assert comment_lines(case["table"]) == [] and "units" not in case
    assert list(pd.read_csv(case["table"]).columns) == list(ALL_COLUMNS)


@pytest.mark.parametrize("args, message", [
    (["--radius", "8"], "'length_unit' is required with 'radius': one of m, mm, um, nm"),
    (["--modulus", "0.05"], "'modulus' needs 'radius' or 'inflated_radius'"),
    (["--radius", "8", "--inflated-radius", "10", "--length-unit", "um"], "'radius' and 'inflated_radius' are exclusive"),
    (["--radius", "8", "--length-unit", "inch"], "'length_unit' must be one of m, mm, um, nm: 'inch'"),
    (["--radius", "8", "--length-unit", "um", "--modulus", "0.05"], "'force_unit' is required with 'modulus'"),
    (["--radius", "-8", "--length-unit", "um"], "'radius' must be > 0: -8"),
])
def test_bad_units_exit_2(fake_core, invoke, tmp_path, args, message):
    """Unit options that do not make a scale: exit 2, one line, no run folder, no solve."""
    r = invoke("indent", *args, "--out", tmp_path)
    assert r.exit_code == 2 and fake_core.calls == [] and run_folders(tmp_path) == []
    (line,) = r.stderr.strip().splitlines()
    assert message in line, line


def test_unused_unit_is_a_warning(fake_core, invoke, tmp_path):
    """--force-unit without --modulus is admissible but does nothing: a warning says so."""
    r = invoke("indent", "--force-unit", "nN", "--out", tmp_path, "--no-figures")
    assert r.exit_code == 0 and "'force_unit' is not used without 'modulus'" in r.stderr
