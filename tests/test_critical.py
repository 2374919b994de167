"""Inflated sphere (3.12), pressure limit point and critical inflation (Fig. 4.16)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from membrane_cli.core.critical import (
    critical_inflation,
    critical_inflation_table,
    crossover_J0,
    inflated_energy,
    inflation_pressure,
    inflation_pressure_table,
    pressure_maximum,
)
from membrane_cli.core.materials import Varga
from membrane_cli.core.penetration import penetration_energy_quadrature


def direct_r0_energy(J0, E_p):
    """The r0 > 1 with Varga.w(r0, r0) = E_p: a dense grid brackets it, bisection refines."""
    material = Varga(J0)
    r = np.linspace(1.0, 6.0, 20001)
    f = material.w(r, r) - E_p
    i = int(np.flatnonzero(f > 0)[0])
    lo, hi = r[i - 1], r[i]
    for _ in range(60):  # the bracket is 2.5e-4 wide: 60 halvings reach rounding
        mid = 0.5 * (lo + hi)
        if material.w(mid, mid) > E_p:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize(
    ("J0", "rho", "formula"),
    [
        (1.5, 0.0, "thesis"),
        (3.0, 0.0, "thesis"),
        (15.0, 0.0, "thesis"),
        (15.0, 0.1, "corrected"),
        (5.0, 1.0, "corrected"),
        (10.0, 0.5, "thesis"),
        (2.0, 0.01, "corrected"),
    ],
)
def test_critical_inflation_matches_direct_root(J0, rho, formula):
    """r0_energy equals an independent root of Varga.w(r0, r0) = E_p (E_p by quadrature)."""
    row = critical_inflation(J0, rho, formula)
    E_p = penetration_energy_quadrature(J0, rho) + (1.0 if formula == "thesis" else 0.0)
    assert row["E_p"] == pytest.approx(E_p, rel=1e-11)
    assert row["r0_energy"] == pytest.approx(direct_r0_energy(J0, E_p), rel=1e-10)
    assert row["r0_crit"] == min(row["r0_local"], row["r0_energy"])
    assert row["mode"] == ("local" if row["r0_local"] <= row["r0_energy"] else "energy")


def test_r0_local_is_sqrt_J0():
    """The local candidate is r0 = sqrt(J0), where max J = r0^2 reaches J0."""
    for J0 in (1.01, 2.0, 5.0, 15.0, 1000.0):
        row = critical_inflation(J0, 0.0, "thesis")
        assert row["r0_local"] == pytest.approx(np.sqrt(J0), rel=1e-15)


def test_inflated_energy_zero_at_reference_and_equals_w():
    """The inflated energy is 0 at r0 = 1 and equals Varga.w(r0, r0) (2.117) elsewhere."""
    r0 = np.array([0.7, 1.1, 1.5, 2.0, 4.0])
    for J0 in (1.01, 2.0, 15.0, 1000.0):
        assert inflated_energy(J0, 1.0) == 0.0
        assert np.allclose(inflated_energy(J0, r0), Varga(J0).w(r0, r0), rtol=1e-12, atol=0)
    # near r0 = 1 the stable form keeps E = O((r0 - 1)^2): 2 e^2 + 4 e^2 / b to leading order
    e, J0 = 1e-6, 3.0
    assert inflated_energy(J0, 1 + e) == pytest.approx(2 * e**2 + 4 * e**2 / (J0 - 1), rel=1e-5)


def test_inflation_pressure_equals_material():
    """p R / G of (3.12) equals Varga.inflation_pressure (2 w_lam / r0^2)."""
    r0 = np.linspace(1.0, 4.0, 31)
    for J0 in (1.01, 2.0, 5.0, 15.0, 1000.0):
        assert np.allclose(inflation_pressure(J0, r0), Varga(J0).inflation_pressure(r0), rtol=1e-13)
    assert inflation_pressure(3.0, 1.0) == 0.0  # stress-free reference


@pytest.mark.parametrize("J0", [1.01, 2.0, 5.0, 10.0, 15.0, 1000.0])
def test_pressure_maximum_matches_numerical_maximum(J0):
    """The closed-form limit point equals a numerical maximum of (3.12); dp/dr0 = 0 there."""
    r_max, p_max = pressure_maximum(J0)
    found = minimize_scalar(lambda r: -inflation_pressure(J0, r), bounds=(1.0, 6.0),
                            method="bounded", options={"xatol": 1e-12})
    assert r_max == pytest.approx(found.x, abs=1e-6)
    assert p_max == pytest.approx(-found.fun, rel=1e-12)
    h = 1e-5
    slope = (inflation_pressure(J0, r_max + h) - inflation_pressure(J0, r_max - h)) / (2 * h)
    assert abs(slope) < 1e-8 * p_max
    assert r_max == pytest.approx(-(J0 - 1) + np.sqrt((J0 - 1) ** 2 + 3 * J0), rel=1e-12)


def test_inflation_pressure_table():
    """The pressure table carries p, J/J0 and energy per r0, equal to the scalar functions."""
    table = inflation_pressure_table(5.0, [1.0, 1.5, 2.0])
    assert set(table) == {"J0", "r0", "p", "J_over_J0", "E_over_AG"}
    assert np.allclose(table["p"], [inflation_pressure(5.0, r) for r in (1.0, 1.5, 2.0)])
    assert np.allclose(table["J_over_J0"], [0.2, 0.45, 0.8])
    assert table["E_over_AG"][0] == 0.0 and np.all(np.diff(table["E_over_AG"]) > 0)


@pytest.mark.parametrize("rho", [0.0, 0.1, 0.5])
def test_crossover_for_printed_formula_has_equal_candidates(rho):
    """At the crossover J0 of the printed energy both candidate inflations coincide; modes flip."""
    J0_c = crossover_J0(rho, "thesis")
    assert J0_c is not None and 2.0 < J0_c < 3.0
    row = critical_inflation(J0_c, rho, "thesis")
    assert abs(row["r0_local"] - row["r0_energy"]) < 1e-10
    # independently: the inflated energy at r0 = sqrt(J0_c) equals the printed E_p
    assert inflated_energy(J0_c, np.sqrt(J0_c)) == pytest.approx(row["E_p"], rel=1e-10)
    assert critical_inflation(J0_c * (1 - 1e-6), rho, "thesis")["mode"] == "local"
    assert critical_inflation(J0_c * (1 + 1e-6), rho, "thesis")["mode"] == "energy"


def test_corrected_at_rho_zero_is_energy_everywhere():
    """With the corrected E_p = 0 at rho = 0 the energy mode governs every J0: no crossover."""
    assert crossover_J0(0.0, "corrected") is None
    table = critical_inflation_table(np.geomspace(1.001, 1000.0, 25), 0.0, "corrected")
    assert table["mode"] == ["energy"] * 25
    assert np.all(table["r0_energy"] == 1.0) and np.all(table["r0_crit"] == 1.0)


def test_table_matches_scalar_calls():
    """critical_inflation_table is the scalar function applied along J0."""
    J0s = [1.5, 2.0, 3.0, 15.0]
    table = critical_inflation_table(J0s, 0.0, "thesis")
    for i, J0 in enumerate(J0s):
        row = critical_inflation(J0, 0.0, "thesis")
        assert table["r0_crit"][i] == row["r0_crit"] and table["mode"][i] == row["mode"]
    assert table["mode"][:2] == ["local", "local"] and table["mode"][2:] == ["energy", "energy"]


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: inflated_energy(2.0, -1.0), "'r0' must be > 0: -1$"),
        (lambda: inflation_pressure(1.0, 1.5), "'J0' must be > 1: 1$"),
        (lambda: pressure_maximum(0.5), "'J0' must be > 1: 0.5"),
        (lambda: critical_inflation(1.5, 0.7), r"'rho' must be <= min\(J0 - 1, 1\) = 0.5"),
        (lambda: crossover_J0(0.0, "thesis", (0.5, 3.0)), "'bracket' must satisfy"),
    ],
)
def test_bad_input_names_parameter(call, message):
    """Bad input raises ValueError naming the parameter, the rule and the value."""
    with pytest.raises(ValueError, match=message):
        call()
