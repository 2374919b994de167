"""The numpy piecewise cubics of core/cubic.py against scipy's own objects, to the bit.

The solver's solution spline (``hermite``) is checked against solve_bvp's ``create_spline`` in
tests/test_bvp_helpers.py; here the PCHIP of the figures against ``PchipInterpolator``, and the
Hermite spline against ``CubicHermiteSpline``.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

from membrane_cli.core.cubic import hermite, pchip, pchip_slopes


def _cases():
    """Random increasing nodes with every shape PCHIP treats apart: monotone runs, extrema,
    flat intervals, sign changes at the ends, widely uneven intervals, two nodes."""
    rng = np.random.default_rng(3)
    out = [(np.array([0.0, 1.0]), np.array([2.0, -1.0])),
           (np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.0, 1.0])),  # a flat interval
           (np.array([0.0, 0.1, 5.0]), np.array([0.0, 1.0, -3.0])),  # an end slope capped at 3 m0
           (np.array([0.0, 1.0, 1.5, 4.0]), np.array([1.0, 3.0, 3.0, 2.0]))]
    for _ in range(200):
        m = int(rng.integers(3, 60))
        x = np.cumsum(rng.uniform(1e-6, 1.0, m) ** rng.uniform(1, 4))
        kind = rng.integers(0, 3)
        y = (np.cumsum(rng.standard_normal(m)) if kind == 0 else
             np.sin(rng.uniform(0.5, 8) * x) if kind == 1 else
             np.round(rng.standard_normal(m), 1))  # repeated values: flat intervals, extrema
        out.append((x, y * 10.0 ** rng.uniform(-6, 6)))
    return out


@pytest.mark.parametrize("x, y", _cases())
def test_pchip_is_scipys_to_the_bit(x, y):
    pts = np.concatenate([np.linspace(x[0] - 0.3, x[-1] + 0.3, 257), x, [x[0], x[-1]]])
    ours, theirs = pchip(x, y), PchipInterpolator(x, y)
    np.testing.assert_array_equal(ours.c, theirs.c)  # the slopes are its c[2] and the last one's
    np.testing.assert_array_equal(pchip_slopes(x, y)[:-1], theirs.c[2])
    for nu in (0, 1):
        np.testing.assert_array_equal(ours(pts, nu), theirs(pts, nu))


def test_pchip_is_monotone_where_the_data_are():
    """The property PCHIP is for (the figures' curves must not overshoot a table's rows): on
    monotone data every value lies within its interval's end values."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        x = np.cumsum(rng.uniform(0.01, 1.0, 30))
        y = np.cumsum(rng.uniform(0.0, 1.0, 30) ** 3)  # steps of very different size
        t = np.linspace(x[0], x[-1], 2000)
        v = pchip(x, y)(t)
        assert np.all(np.diff(v) >= -1e-12 * np.abs(y).max())
        i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, x.size - 2)
        assert np.all((v >= y[i] - 1e-12) & (v <= y[i + 1] + 1e-12))


def test_hermite_is_scipys_cubic_hermite_spline():
    rng = np.random.default_rng(5)
    x = np.cumsum(rng.uniform(0.01, 1.0, 40))
    y, dydx = rng.standard_normal((3, 40)), rng.standard_normal((3, 40))
    pts = np.linspace(x[0] - 1, x[-1] + 1, 500)
    ours = hermite(x, y, dydx)
    theirs = CubicHermiteSpline(x, y, dydx, axis=1)
    for nu in (0, 1, 2):  # the second derivative by way of scipy's PPoly
        np.testing.assert_array_equal(ours(pts, nu), theirs(pts, nu))
    one = hermite(x, y[0], dydx[0])  # one component: values shaped as the points
    assert one(pts).shape == pts.shape and repr(one) == "CubicPieces(1 component on 40 nodes)"
    np.testing.assert_array_equal(one(pts), ours(pts)[0])


def test_the_figure_code_imports_no_scipy():
    """A figure worker forked before the run imports scipy must not import it to draw: the path
    figures' smooth curves are this module's PCHIP."""
    probe = ("import sys, numpy as np\n"
             "from membrane_cli.figures.paths import smooth\n"
             "d = np.linspace(0, 1, 9); smooth(d, d ** 2, l=1 + d)\n"
             "print(','.join(m for m in ('scipy', 'scipy.interpolate') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "", r.stdout
