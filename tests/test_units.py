"""Physical units and the scalings between the core's variables and SI (membrane_cli.units)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from membrane_cli import units
from membrane_cli.errors import SpecError


@pytest.mark.parametrize("unit, metres", [("m", 1.0), ("mm", 1e-3), ("um", 1e-6), ("nm", 1e-9),
                                          ("\u00b5m", 1e-6)])
def test_length_units_both_ways(unit, metres):
    """A length converts to metres and back exactly (to rounding)."""
    assert units.length_to_si(2.5, unit) == pytest.approx(2.5 * metres, rel=1e-15)
    assert units.length_from_si(units.length_to_si(2.5, unit), unit) == pytest.approx(2.5, rel=1e-15)


@pytest.mark.parametrize("unit, newtons", [("N", 1.0), ("mN", 1e-3), ("uN", 1e-6), ("nN", 1e-9),
                                           ("pN", 1e-12)])
def test_force_units_both_ways(unit, newtons):
    """A force converts to newtons and back."""
    x = np.array([0.0, 1.0, 3.7])
    assert np.allclose(units.force_to_si(x, unit), x * newtons, rtol=1e-15)
    assert np.allclose(units.force_from_si(units.force_to_si(x, unit), unit), x, rtol=1e-15)


@pytest.mark.parametrize("fn, value, match", [
    (units.length_unit, "km", r"'length_unit' must be one of m, mm, um, nm: 'km'"),
    (units.length_unit, None, r"'length_unit' is required: one of m, mm, um, nm"),
    (units.length_unit, "  ", r"'length_unit' is required"),
    (units.force_unit, "kN", r"'force_unit' must be one of N, mN, uN, nN, pN: 'kN'"),
    (units.force_unit, 3, r"'force_unit' must be one of N, mN, uN, nN, pN: 3"),
])
def test_unknown_or_missing_unit_is_bad_input(fn, value, match):
    """A unit outside the table, or none, is a SpecError (exit 2) naming the choices."""
    with pytest.raises(SpecError, match=match):
        fn(value)


def test_scalings_of_the_notes():
    """d = 2 r0 R d_bar, F = G r0 R F_bar, p = (G/R) p, a = rho R, and their inverses."""
    R, r0, G = 4e-6, 1.5, 0.05
    sc = units.Scales(R=R, r0=r0, G=G)
    assert sc.A == pytest.approx(r0 * R)
    assert sc.d_from_bar(0.3) == pytest.approx(2 * r0 * R * 0.3)
    assert sc.F_from_bar(1.2) == pytest.approx(G * r0 * R * 1.2)
    assert sc.p_from_scaled(0.7) == pytest.approx(G / R * 0.7)
    assert sc.length_from_scaled(0.5) == pytest.approx(0.5 * R)
    for fwd, inv, x in ((sc.d_from_bar, sc.d_bar, 0.3), (sc.F_from_bar, sc.F_bar, 1.2),
                        (sc.p_from_scaled, sc.p_scaled, 0.7),
                        (sc.length_from_scaled, sc.length_scaled, 0.5)):
        assert inv(fwd(x)) == pytest.approx(x, rel=1e-14)
    # from the inflated radius: R = A / r0, and d/(2A) = d_bar whatever r0
    sc2 = units.Scales.from_inflated_radius(6e-6, 1.2, G=G)
    assert sc2.R == pytest.approx(5e-6)
    assert sc2.d_bar(1e-6) == pytest.approx(1e-6 / 12e-6)


def test_force_needs_the_modulus():
    """Without G a length scale is fine, a force scale is not."""
    sc = units.Scales(R=1e-6, r0=1.5)
    assert sc.d_from_bar(0.1) == pytest.approx(3e-7)
    with pytest.raises(ValueError, match="modulus G"):
        sc.F_from_bar(1.0)


def test_contact_radius_on_the_cap():
    """u(phi_c1) = rho sin(-tau_c1) on the cap (a sphere of radius rho), rho on the shank, 0 at
    the inflated sphere."""
    assert units.contact_radius_bar(0.5, 0.0) == 0.0
    assert math.copysign(1.0, units.contact_radius_bar(0.5, 0.0)) == 1.0  # not -0.0
    assert units.contact_radius_bar(0.5, -math.pi / 6) == pytest.approx(0.25)
    assert units.contact_radius_bar(0.5, -math.pi / 2) == pytest.approx(0.5)
    assert units.contact_radius_bar(0.5, -2.0) == pytest.approx(0.5)
    assert math.isnan(units.contact_radius_bar(0.5, math.nan))


def test_dimensional_row():
    """A core row in um, nN and Pa; F and p empty without G."""
    row = {"d_bar": 0.2, "F_bar": 1.5, "p": 0.9, "tau_c1": -math.pi / 6, "u_c2_over_rho": 2.0}
    sc = units.Scales(R=4e-6, r0=1.5, G=0.05)
    out = units.dimensional_row(row, sc, 0.5, "um", "nN")
    assert out["d"] == pytest.approx(2 * 1.5 * 4 * 0.2)
    assert out["F"] == pytest.approx(0.05 * 1.5 * 4e-6 * 1.5 * 1e9)
    assert out["pressure"] == pytest.approx(0.05 / 4e-6 * 0.9)
    assert out["contact_radius"] == pytest.approx(0.25 * 4)
    assert out["support_contact_radius"] == pytest.approx(0.5 * 2.0 * 4)
    assert set(out) == set(units.DIMENSIONAL_COLUMNS)
    bare = units.dimensional_row(row, units.Scales(R=4e-6, r0=1.5), 0.5, "um", None)
    assert math.isnan(bare["F"]) and math.isnan(bare["pressure"]) and bare["d"] == pytest.approx(2.4)
    assert units.dimensional_units("um", "nN") == {
        "d": "um", "F": "nN", "pressure": "Pa", "contact_radius": "um", "support_contact_radius": "um"}


def test_units_module_imports_no_core():
    """units is plain arithmetic: importing it loads neither scipy nor matplotlib."""
    import subprocess
    import sys

    code = ("import sys, membrane_cli.units; "
            "print(any(m.split('.')[0] in ('scipy', 'matplotlib') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
