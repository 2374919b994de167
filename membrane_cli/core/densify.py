"""Rows for smooth figures: where a dense table's drawn curves would show their chords.

A table's thesis outputs are drawn against d/(2 r0) through its rows: by a monotone cubic in
the run's figures, by straight chords in a plain plot (the cubic keeps closer to the curve).  How
many rows a smooth curve needs is known only at the end of the run, from the ranges the axes
then span: early in a run every output still has a small range, and a step control that
normalised by the ranges so far would place rows geometrically (and three times too many) for
curves that end up steep and short on the final axes.  So the continuation steps as its solver
and its events need, and afterwards :func:`inserts` says between which rows, and how many, rows
must be added so that every chord stays within ``SAGITTA`` of its curve.

A chord of length L (in units of the axis ranges) on a curve of curvature kappa deviates from
it by kappa L^2 / 8.  The curvature at a row is that of the circle through it and its two
neighbours, kappa = 2 D / (L1 L2) with D the middle row's distance from the outer chord.
"""

from __future__ import annotations

import math
from typing import Sequence

from . import results as R

#: the thesis's outputs, drawn against d/(2 r0) from the table (phi_J_max_bar is left out: it
#: jumps where the maximum of J moves from one place to another)
PLOTTED = tuple(c for c in R.STATE_COLUMNS if c not in ("d_bar", "phi_J_max_bar"))
#: largest distance allowed between a chord and its curve, as a fraction of the axis ranges:
#: about one pixel of the 6 x 4.2 inch, 150 dpi figures, and what the main case's figures had
#: when every continuation step was a row (76 rows, chords within 1.9e-3 of the curve)
SAGITTA = 2e-3
#: chords shorter than this (in axis ranges) are not used to estimate curvature: between rows a
#: fraction of a step apart (an event next to a path row) the direction of a chord is the rows'
#: rounding, not the curve's
MIN_CHORD = 1e-2
#: an output whose range is below this fraction of its size is flat (V/V0 under volume control,
#: p/p0 under constant pressure): its solver noise is no curvature
FLAT = 1e-6
#: most rows added to one chord
MAX_INSERT = 8


def _scaled(rows: Sequence[dict]) -> list[list[tuple[float, float]]]:
    """Per plotted output, the rows' points in units of the axis ranges (NaN where missing);
    outputs that are flat or missing are left out."""
    xs = [r["d_bar"] for r in rows]
    x_range = max(xs) - min(xs)
    if not x_range > 0:
        return []
    out = []
    for c in PLOTTED:
        vals = [r.get(c) for r in rows]
        finite = [v for v in vals if v is not None and math.isfinite(v)]
        if len(finite) < 3:
            continue
        lo, hi = min(finite), max(finite)
        if not hi - lo > FLAT * max(abs(lo), abs(hi)):
            continue
        out.append([(x / x_range, (v - lo) / (hi - lo) if v is not None and math.isfinite(v)
                     else math.nan) for x, v in zip(xs, vals)])
    return out


def _curvature(p0, p1, p2) -> float:
    """Curvature of the circle through three points (0 when a chord is too short to tell)."""
    L1 = math.dist(p0, p1)
    L2 = math.dist(p1, p2)
    L02 = math.dist(p0, p2)
    if not (min(L1, L2) >= MIN_CHORD and L02 > 0):
        return 0.0  # also for NaN
    D = abs((p2[0] - p0[0]) * (p1[1] - p0[1]) - (p2[1] - p0[1]) * (p1[0] - p0[0])) / L02
    return 2.0 * D / (L1 * L2)


def chord_errors(rows: Sequence[dict]) -> list[float]:
    """Estimated largest deviation of each chord (row i to row i + 1) from its curve, over all
    plotted outputs, in units of the axis ranges; shape ``len(rows) - 1``."""
    n = len(rows)
    err = [0.0] * max(n - 1, 0)
    for pts in _scaled(rows):
        kappa = [0.0] * n
        for i in range(1, n - 1):
            kappa[i] = _curvature(pts[i - 1], pts[i], pts[i + 1])
        for i in range(n - 1):
            L = math.dist(pts[i], pts[i + 1])
            if not math.isfinite(L):
                continue
            err[i] = max(err[i], max(kappa[i], kappa[i + 1]) * L * L / 8.0)
    return err


def inserts(rows: Sequence[dict], sagitta: float = SAGITTA) -> list[tuple[int, int]]:
    """``(i, k)``: k rows, evenly spaced, belong between rows i and i + 1 so that each of the
    k + 1 chords deviates from its curve by at most ``sagitta`` (deviation ~ chord^2)."""
    out = []
    for i, e in enumerate(chord_errors(rows)):
        if e > sagitta:
            out.append((i, min(MAX_INSERT, math.ceil(math.sqrt(e / sagitta)) - 1 or 1)))
    return out
