"""Piecewise cubics evaluated as scipy's ``PPoly`` evaluates them, and built as its cubic
Hermite splines are: numpy only.

Two users need scipy's arithmetic without ``scipy.interpolate``:

- the solver (:mod:`.bvp_swaps`): solve_bvp's solution spline, built and evaluated at every
  Newton iteration, where a checked PPoly cost more than the evaluation;
- the figure workers (:func:`membrane_cli.figures.paths.smooth`): the monotone cubic (PCHIP)
  through a table's rows.  A worker forked before the run imports scipy would import
  ``scipy.interpolate`` for it, and with it ``scipy.special``, ``scipy.linalg`` and
  ``scipy.sparse``: 0.42-0.77 s measured, on the critical path of a run whose solve ends
  before the worker's imports do.

Both give scipy's values to the bit: the same coefficients from the same operations
(``CubicHermiteSpline``, ``PchipInterpolator._find_derivatives``), the same interval rule and
the same sum (``tests/test_cubic.py``).
"""

from __future__ import annotations

import numpy as np

from . import kernel


class CubicPieces:
    """A piecewise cubic with ``c`` of shape (4, n, m - 1) on the ``m`` increasing nodes ``x``
    (n components; (4, m - 1) for one, whose values have the shape of the points), evaluated
    as scipy's ``PPoly(c, x, extrapolate=True, axis=1)`` evaluates it: ``f(x)`` and ``f(x, 1)``.

    The same interval (``x[i] <= xp < x[i+1]``, the first and last intervals beyond the ends)
    and the same sum in the same order (c3 + c2 s + c1 s^2 + c0 s^3, powers built by repeated
    products, as scipy's ``evaluate_poly1``), so the values are PPoly's to the bit.
    :meth:`to_ppoly` gives scipy's object for anything else.
    """

    __slots__ = ("c", "x")

    def __init__(self, c, x):
        self.c = c  # (4, [n,] m - 1): the cubic, quadratic, linear and constant coefficients
        self.x = x  # the m nodes

    def __call__(self, xp, nu: int = 0):
        if nu in (0, 1) and kernel.AVAILABLE:
            return kernel.cubic(self.c, self.x, xp, nu)
        return self.evaluate_numpy(xp, nu)

    def evaluate_numpy(self, xp, nu: int = 0):
        """``self(xp, nu)`` in numpy: the reference the compiled evaluation is held to."""
        xp = np.asarray(xp, dtype=float)
        i = np.searchsorted(self.x, xp, side="right") - 1
        i = np.clip(i, 0, self.x.size - 2)
        s = xp - self.x[i]
        c0, c1, c2, c3 = (self.c[k][..., i] for k in range(4))
        if nu == 0:
            z2 = s * s
            return c3 + c2 * s + c1 * z2 + c0 * (z2 * s)
        if nu == 1:
            return c2 + (c1 * s) * 2.0 + (c0 * (s * s)) * 3.0
        return self.to_ppoly()(xp, nu)

    def to_ppoly(self):
        """scipy's PPoly of this spline."""
        from scipy.interpolate import PPoly

        if self.c.ndim == 2:
            return PPoly(self.c, self.x, extrapolate=True)
        return PPoly(np.moveaxis(self.c, 1, 0), self.x, extrapolate=True, axis=1)

    def __repr__(self):
        n = 1 if self.c.ndim == 2 else self.c.shape[1]
        return f"CubicPieces({n} component{'s' * (n != 1)} on {self.x.size} nodes)"


def hermite(x, y, dydx, h=None) -> CubicPieces:
    """The cubic Hermite spline through ``y`` ([n,] m) with slopes ``dydx`` at the m nodes
    ``x``: scipy's ``CubicHermiteSpline`` coefficients (``h``: the interval widths, if known)."""
    h = np.diff(x) if h is None else h
    c = np.empty((4,) + y.shape[:-1] + (y.shape[-1] - 1,), dtype=y.dtype)
    slope = (y[..., 1:] - y[..., :-1]) / h
    t = (dydx[..., :-1] + dydx[..., 1:] - 2 * slope) / h
    c[0] = t / h
    c[1] = (slope - dydx[..., :-1]) / h - t
    c[2] = dydx[..., :-1]
    c[3] = y[..., :-1]
    return CubicPieces(c, x)


def _pchip_end(h0, h1, m0, m1):
    """scipy's ``PchipInterpolator._edge_case``: the one-sided three-point slope at an end,
    set to 0 where its sign differs from the end interval's, and limited to 3 times that
    interval's slope where the first two intervals' slopes differ in sign."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    if np.sign(d) != np.sign(m0):
        return 0.0
    if np.sign(m0) != np.sign(m1) and abs(d) > 3.0 * abs(m0):
        return 3.0 * m0
    return d


def pchip_slopes(x, y):
    """scipy's PCHIP slopes (``PchipInterpolator._find_derivatives``) of the 1-D ``y`` at the
    increasing nodes ``x``: the weighted harmonic mean of the neighbouring intervals' slopes
    (Fritsch-Butland), 0 at a local extremum, the shape-preserving three-point rule at the ends."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    hk = x[1:] - x[:-1]
    mk = (y[1:] - y[:-1]) / hk
    if y.size == 2:
        return np.array([mk[0], mk[0]])
    smk = np.sign(mk)
    flat = (smk[1:] != smk[:-1]) | (mk[1:] == 0) | (mk[:-1] == 0)
    w1 = 2 * hk[1:] + hk[:-1]
    w2 = hk[1:] + 2 * hk[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):  # excluded by `flat` below
        whmean = (w1 / mk[:-1] + w2 / mk[1:]) / (w1 + w2)
    dk = np.zeros_like(y)
    dk[1:-1][~flat] = 1.0 / whmean[~flat]
    dk[0] = _pchip_end(hk[0], hk[1], mk[0], mk[1])
    dk[-1] = _pchip_end(hk[-1], hk[-2], mk[-1], mk[-2])
    return dk


def pchip(x, y) -> CubicPieces:
    """The monotone piecewise cubic through (``x``, ``y``) (1-D, ``x`` increasing), as scipy's
    ``PchipInterpolator(x, y)``."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    return hermite(x, y, pchip_slopes(x, y))
