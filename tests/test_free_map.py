"""The free region's graded map, solved by Newton iterations in logit space (issue 12)."""

import numpy as np
import pytest

from membrane_cli.core.model import KAPPA, PI, _free_map, _z


def test_free_map_solves_its_equation_and_warm_starts_agree():
    """phi(s) satisfies z(phi) = (1 - s) z(a) + s z(b) to rounding, from either start."""
    rng = np.random.default_rng(7)
    for _ in range(200):
        a = PI * 10 ** rng.uniform(-7, -0.2)
        b = PI - (PI - a) * 10 ** rng.uniform(-5, -0.05)
        s = np.sort(np.concatenate([[0.0, 1.0], rng.random(rng.integers(3, 60))]))
        phi, D, w = _free_map(s, a, b)
        zt = _z(a) + s * (_z(b) - _z(a))
        dz = 1.0 / phi + 1.0 / (PI - phi) + KAPPA
        assert np.all(np.abs(_z(phi) - zt) / dz <= 4e-15 * np.maximum(phi, 1.0))
        assert phi[0] == a and phi[-1] == b and np.all(np.diff(phi) >= 0.0)
        phi2, D2, _ = _free_map(s, a, b, w + rng.normal(0.0, 0.5, w.size))
        assert np.allclose(phi2, phi, rtol=1e-14, atol=0.0)


def _converged(s, a, b):
    """phi(s) by bisection on the monotone z(phi) (no Newton, no table): 200 halvings."""
    zt = _z(a) + s * (_z(b) - _z(a))
    lo, hi = np.full(s.shape, a), np.full(s.shape, b)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        below = _z(mid) < zt
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def test_free_map_is_exact_relative_to_phi_next_to_a_small_contact():
    """phi exact to a few ulps relative to itself, also where phi is 1e-7, against bisection
    (no Newton, no table): the iteration's stop after a short step (quadratic convergence) and
    its tabulated start keep the map as exact as iterating to a step of zero."""
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(100):
        a = PI * 10 ** rng.uniform(-7, -0.2)
        b = PI - (PI - a) * 10 ** rng.uniform(-5, -0.05)
        s = np.sort(np.concatenate([[0.0, 1.0], rng.random(rng.integers(3, 60))]))
        phi, _, _ = _free_map(s, a, b)
        ref = _converged(s, a, b)
        worst = max(worst, float(np.max(np.abs(phi - ref) / ref)))
    assert worst <= 1e-14
