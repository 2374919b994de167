"""Penetration energy E_p / (A G) (thesis 2.212, 2.227-2.233): closed forms against quadrature."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from membrane_cli.core.penetration import (
    penetration_energy,
    penetration_energy_corrected,
    penetration_energy_quadrature,
    penetration_energy_thesis,
    rho_max,
)

GRID_J0 = (1.01, 1.1, 1.2, 1.25, 1.3, 1.5, 2.0, 2.5, 3.0, 5.0, 10.0, 15.0, 100.0, 1000.0)


def grid_points():
    """(J0, rho) with rho log-spaced from 1e-6 to min(J0 - 1, 1), both ends included."""
    for J0 in GRID_J0:
        for rho in np.geomspace(1e-6, min(J0 - 1.0, 1.0), 13):
            yield J0, float(rho)


def integral_2212(J0, rho):
    """(2.212) exactly as written, by quad on [1, inf) in mu (independent of the module)."""
    b, k = J0 - 1.0, J0 / (J0 - 1.0)

    def integrand(mu):
        w_hat = mu - 1.0 - k * (np.log(mu) - np.log(b + mu) + np.log(J0))
        return w_hat / (mu**2 * np.sqrt(mu**2 - rho**2))

    value, _ = quad(integrand, 1.0, np.inf, epsabs=0.0, epsrel=1e-12, limit=400)
    # E_p / (A G) = 2 pi rho^2 * 2 (integral) / (4 pi); the 2 is the 2G of (2.209)
    return rho**2 * value


def test_corrected_matches_quadrature_on_grid():
    """The corrected closed form agrees with quadrature of (2.210) to 1e-10 relative on the grid."""
    points = list(grid_points())
    J0 = np.array([p[0] for p in points])
    rho = np.array([p[1] for p in points])
    closed = penetration_energy(J0, rho)  # vectorised call
    numeric = penetration_energy(J0, rho, formula="quadrature")
    rel = np.abs(closed - numeric) / numeric
    assert rel.max() < 1e-10, (rel.max(), points[int(rel.argmax())])


def test_corrected_accurate_as_J0_approaches_one():
    """Near J0 = 1 (so rho <= J0 - 1 is small) the corrected form keeps 1e-13 relative."""
    for J0 in (1.0001, 1.001, 1.01):
        rho = np.geomspace(1e-3, 1.0, 7) * (J0 - 1.0)
        closed = penetration_energy(J0, rho)
        numeric = penetration_energy(J0, rho, formula="quadrature")
        assert np.max(np.abs(closed / numeric - 1.0)) < 1e-13


def test_quadrature_matches_integral_as_written():
    """The module's quadrature equals (2.212) integrated over mu as printed."""
    for J0, rho in [(1.5, 0.3), (2.0, 0.5), (3.0, 0.9), (10.0, 0.1), (15.0, 0.01), (1000.0, 0.5)]:
        assert penetration_energy_quadrature(J0, rho) == pytest.approx(
            integral_2212(J0, rho), rel=1e-9
        )


def test_printed_minus_corrected_is_one():
    """The printed form (2.227-2.230) exceeds the integral by exactly 1 (E_p by A G)."""
    for J0, rho in grid_points():
        diff = penetration_energy_thesis(J0, rho) - penetration_energy_corrected(J0, rho)
        assert abs(diff - 1.0) < 1e-12, (J0, rho, diff)


def test_limits_at_rho_zero():
    """rho = 0 gives the limits: 0 for the integral, 1 for the printed form (2.233)."""
    J0 = np.array([1.01, 2.0, 15.0, 1000.0])
    assert np.all(penetration_energy(J0, 0.0) == 0.0)
    assert np.all(penetration_energy(J0, 0.0, "quadrature") == 0.0)
    assert np.all(penetration_energy(J0, 0.0, "thesis") == 1.0)
    assert np.allclose(penetration_energy(J0, 1e-7, "thesis"), 1.0, rtol=0, atol=1e-12)


def test_small_rho_leading_term():
    """E_p / rho^2 -> 1/2 - J0 P_2 / 2 with P_2 = int_0^1 x^2 / (1 + b x) dx."""
    for J0 in (1.01, 1.5, 3.0, 15.0, 1000.0):
        b = J0 - 1.0
        P2 = 1.0 / (2 * b) - 1.0 / b**2 + np.log1p(b) / b**3
        if b < 0.1:  # the closed form of P2 cancels; use its series
            P2 = sum((-b) ** j / (j + 3) for j in range(40))
        rho = 1e-5 * min(b, 1.0)
        assert penetration_energy(J0, rho) / rho**2 == pytest.approx(0.5 - J0 * P2 / 2, rel=1e-8)


@pytest.mark.parametrize("rho", [1e-100, 1e-160, 1e-161, 1e-200, 1e-308, 1e-310, 5e-324])
def test_quadrature_of_a_vanishing_indenter_is_the_closed_forms(rho):
    """Down to the smallest subnormal rho the quadrature is finite, silent and the corrected
    closed form's value (E_p ~ rho^2 / 4 underflows to 0 below rho ~ 2e-162); at 1e-310 it was
    NaN, a null in the JSON, with only scipy's IntegrationWarning to say so."""
    for J0 in (1.5, 15.0, 1e6):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            q = penetration_energy(J0, rho, "quadrature")
        c = penetration_energy(J0, rho)
        assert np.isfinite(q) and q >= 0.0
        # (below the smallest normal number both carry a few bits only: 2.5e-321 against 5e-321)
        assert q == pytest.approx(c, rel=1e-6, abs=np.finfo(float).tiny)


@pytest.mark.parametrize("J0", [1.01, 1.5, 1.999, 2.0, 2.001, 3.0, 1000.0])
@pytest.mark.parametrize("formula", ["corrected", "thesis", "quadrature"])
def test_value_at_rho_max_finite_and_continuous(J0, formula):
    """At rho = min(J0 - 1, 1) (t = 0 or s = 0) the value is finite, warning-free and continuous."""
    top = rho_max(J0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        at = penetration_energy(J0, top, formula)
        near = penetration_energy(J0, top * (1 - 1e-9), formula)
    assert np.isfinite(at) and at > 0
    # dE/drho is bounded (<= pi/2 + 1 on the domain), so the step 1e-9 rho_max moves E by < 3e-9
    assert abs(at - near) < 3e-9
    assert at >= near


def test_vectorised_broadcasting_and_scalars():
    """Arrays of J0 and rho broadcast; scalars return float; values equal the scalar calls."""
    J0 = np.array([[2.0], [5.0], [1000.0]])
    rho = np.array([0.0, 1e-3, 0.4, 1.0])
    values = penetration_energy(J0, rho)
    assert values.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            assert values[i, j] == penetration_energy(float(J0[i, 0]), float(rho[j]))
    assert isinstance(penetration_energy(2.0, 0.5), float)
    assert isinstance(penetration_energy(2.0, 0.5, "thesis"), float)


admissible = st.floats(1.01, 1000.0).flatmap(
    lambda J0: st.tuples(
        st.just(J0),
        st.floats(1e-6, 1.0).map(lambda u: u * min(J0 - 1.0, 1.0)),
        st.floats(1e-6, 1.0).map(lambda u: u * min(J0 - 1.0, 1.0)),
    )
)


@settings(max_examples=200, deadline=None)
@given(admissible)
def test_increasing_in_rho_and_positive(case):
    """E_p increases with the indenter size and is positive on the domain (section 2.6)."""
    J0, rho_a, rho_b = case
    lo, hi = sorted((rho_a, rho_b))
    e_lo, e_hi = penetration_energy(J0, lo), penetration_energy(J0, hi)
    assert e_lo > 0
    if hi > lo * (1 + 1e-9):
        assert e_hi > e_lo
    # printed form: 1 + E_p, so > 1 up to its rounding (~1e-15, the closed form cancels at tiny rho)
    assert penetration_energy(J0, hi, "thesis") > 1.0 - 1e-13


@settings(max_examples=200, deadline=None)
@given(st.floats(1.01, 1000.0), st.floats(1.0 + 1e-6, 100.0), st.floats(1e-6, 1.0))
def test_decreasing_in_J0(J0, factor, u):
    """E_p decreases as J0 increases at fixed rho: the material softens (section 2.6)."""
    J0_big = J0 * factor
    rho = u * min(J0 - 1.0, 1.0)  # admissible for both
    assert penetration_energy(J0_big, rho) < penetration_energy(J0, rho)


@pytest.mark.parametrize(
    ("J0", "rho", "formula", "message"),
    [
        (1.5, 0.7, "corrected", r"'rho' must be <= min\(J0 - 1, 1\) = 0.5 for J0 = 1.5: 0.7"),
        (3.0, 1.2, "thesis", r"'rho' must be <= min\(J0 - 1, 1\) = 1 for J0 = 3: 1.2"),
        (3.0, -0.1, "corrected", r"'rho' must be >= 0: -0.1"),
        (3.0, float("nan"), "quadrature", r"'rho' must be a finite number: nan"),
        (1.0, 0.1, "corrected", r"'J0' must be > 1: 1$"),
        (0.5, 0.0, "thesis", r"'J0' must be > 1: 0.5"),
        (3.0, 0.5, "printed", r"'formula' must be one of 'corrected', 'thesis', 'quadrature'"),
    ],
)
def test_bad_input_names_parameter(J0, rho, formula, message):
    """Input outside the domain raises ValueError naming the parameter, the rule and the value."""
    with pytest.raises(ValueError, match=message):
        penetration_energy(J0, rho, formula)


@pytest.mark.parametrize("J0, rho", [(1.0001, 0.0001), (1.001, 0.001), (1.2, 0.2), (1.9, 0.9), (2.0, 1.0)])
def test_rho_on_the_documented_bound_is_admitted(J0, rho):
    """rho = J0 - 1 as written passes although J0 - 1 rounds below it (1.0001 - 1 < 1e-4 by
    1e-13 relative: a slack relative to J0 - 1 refused it), and nothing above the bound does."""
    from membrane_cli.core.penetration import in_domain

    assert in_domain(rho, J0)
    assert np.isfinite(penetration_energy(J0, rho))
    assert not in_domain(rho * (1 + 1e-9), J0)
    with pytest.raises(ValueError, match="'rho' must be <= min"):
        penetration_energy(J0, rho * (1 + 1e-9))


def test_rho_max_rule():
    """rho_max = min(J0 - 1, 1) (2.232), vectorised, and J0 <= 1 is rejected."""
    assert rho_max(1.5) == 0.5 and rho_max(2.0) == 1.0 and rho_max(7.0) == 1.0
    assert np.array_equal(rho_max(np.array([1.25, 4.0])), [0.25, 1.0])
    with pytest.raises(ValueError, match="'J0' must be > 1: 0.9"):
        rho_max(0.9)
