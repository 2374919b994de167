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
