"""Birth of a hoop-wrinkled zone: from a taut state to the zone model's first guess.

The zone model (``Problem(wrinkled=True)``, docs/formulation.md) splits the free membrane at
phi_w1 < phi_w2.  It is singular at zero width (both edge conditions mu = mu*(lam) then coincide),
so a run enters it a small step past the located onset, the way it enters the shank model a small
step past shank contact.  The guess for that first zone state comes from the *taut* model solved
at the same step: past onset its hoop tension is negative on an interval, and that interval is
where the zone opens (its width grows like the square root of the step, because the hoop tension
has a quadratic minimum at onset).

Symbols: phi_c1, phi_c2 (contact edges), phi_w1, phi_w2 (zone edges), w_m the hoop Piola tension
(materials.py), z(phi) the free-region map of :func:`~membrane_cli.core.model.free_map`.
"""

from __future__ import annotations

import numpy as np

from .bvp import State
from .model import LAYOUT3, LAYOUT3W, LAYOUT4, LAYOUT4W, free_map, free_map_inverse


def _copy_fixed_regions(src, dst, shank: bool, y_src, y_dst) -> None:
    """Copy the rows of the regions a zone does not touch (cap, base, shank) from layout
    ``src`` to layout ``dst``: splitting or merging the free membrane leaves them as they are."""
    pairs = [(src.cap, dst.cap), (src.base, dst.base)]
    if shank:
        pairs.append((src.shank, dst.shank))
    for a, b in pairs:
        y_dst[list(b)] = y_src[list(a)]


def negative_hoop_interval(state: State, n: int = 20001):
    """Where the hoop tension of a taut state's free membrane is negative.

    Returns ``(phi_lo, phi_hi, phi_min)``: the ends of the interval of w_m < 0 that holds the
    minimum of w_m, sampled on ``n`` points of the interpolant, and the sampled minimum's angle;
    ``(None, None, phi_min)`` when w_m >= 0 everywhere.
    """
    pr = state.problem
    lay = pr.layout
    _, a, b, _, _ = pr.edges(state.params)
    s = np.linspace(0.0, 1.0, n)
    ys = state.sol(s)
    phi = free_map(s, a, b)[0]
    w_m = pr.material.tensions(ys[lay.free[0]], ys[lay.free[1]])[1]
    i = int(np.argmin(w_m))
    if w_m[i] >= 0.0:
        return None, None, float(phi[i])
    lo = i
    while lo > 0 and w_m[lo - 1] < 0.0:
        lo -= 1
    hi = i
    while hi < n - 1 and w_m[hi + 1] < 0.0:
        hi += 1
    # the sampled ends lie inside the interval: widen by half a sample on each side
    lo_phi = 0.5 * (phi[max(lo - 1, 0)] + phi[lo])
    hi_phi = 0.5 * (phi[hi] + phi[min(hi + 1, n - 1)])
    return float(lo_phi), float(hi_phi), float(phi[i])


def split_free(state: State, w1: float, w2: float, x=None):
    """States of the wrinkled layout on mesh ``x`` (default: the state's mesh), from a taut state.

    Cap, shank and support rows are copied; the free membrane's interpolant is resampled onto the
    three sub-regions [phi_c1, w1], [w1, w2], [w2, phi_c2], each on the graded map of its own ends.
    Returns ``y`` of shape (n_states of the wrinkled layout, len(x)).
    """
    pr = state.problem
    lay = pr.layout
    if lay.zone is not None:
        raise ValueError("split_free needs a taut state")
    lw = LAYOUT4W if pr.shank else LAYOUT3W
    x = state.x if x is None else np.asarray(x, float)
    _, a, b, _, _ = pr.edges(state.params)
    y_x = state.sol(x)
    y = np.empty((lw.n, x.size))
    _copy_fixed_regions(lay, lw, pr.shank, y_x, y)
    for rows, lo, hi in ((lw.free, a, w1), (lw.zone, w1, w2), (lw.outer, w2, b)):
        s_free = np.clip(free_map_inverse(free_map(x, lo, hi)[0], a, b), 0.0, 1.0)
        y[list(rows)] = state.sol(s_free)[list(lay.free)]
    return y


def zone_guess(taut_past_onset: State, min_width: float = 1e-6):
    """Zone edges and states for the first wrinkled solve, from the taut model past onset.

    Returns ``(x, y, (phi_w1, phi_w2))``.  With no negative hoop tension (a step too short to
    sample), a zone ``min_width`` wide (in phi) is put at the hoop tension's minimum.
    """
    lo, hi, at = negative_hoop_interval(taut_past_onset)
    if lo is None or hi - lo < min_width:
        lo, hi = at - 0.5 * min_width, at + 0.5 * min_width
    _, a, b, _, _ = taut_past_onset.problem.edges(taut_past_onset.params)
    lo, hi = max(lo, a + 1e-3 * (b - a)), min(hi, b - 1e-3 * (b - a))
    x = taut_past_onset.x
    return x, split_free(taut_past_onset, lo, hi, x), (lo, hi)



def edge_slopes(state: State) -> tuple[float, float]:
    """Slopes of the taut sides' hoop tension at the zone edges, pointing away from the zone:
    ``(-dw_m/dphi at phi_w1 from below, dw_m/dphi at phi_w2 from above)``.

    On a physical zone both are >= 0: the hoop tension of the taut membrane grows from 0 at the
    edges (it is > 0 outside the zone).  The zone model also has spurious solutions: the taut
    solution with a zero-width "zone" put at a point where its (partly negative) hoop tension
    crosses 0 meets every equation and condition.  There one slope is negative, so a
    continuation step that lands on such a branch is rejected by this test.
    """
    pr = state.problem
    lay = pr.layout
    _, a, b, p, _ = pr.edges(state.params)
    w1, w2 = pr.zone_edges(state.params)
    f = pr.fun(state.x, state.y, state.params)
    out = []
    for rows, lo, hi, node, sign in ((lay.free, a, w1, -1, -1.0), (lay.outer, w2, b, 0, 1.0)):
        D = free_map(state.x[[node]], lo, hi)[1][0]
        lam, mu = state.y[rows[0], node], state.y[rows[1], node]
        _, _, _, w_lm, w_mm = pr.material.second(lam, mu)
        dlam, dmu = f[rows[0], node] / D, f[rows[1], node] / D
        out.append(float(sign * (w_lm * dlam + w_mm * dmu)))
    return out[0], out[1]


def merge_free(state: State, x=None):
    """States of the taut layout on mesh ``x`` from a wrinkled state whose zone has closed.

    The inverse of :func:`split_free`: the free membrane [phi_c1, phi_c2] on its graded map is
    sampled from whichever of the three sub-regions holds each node's angle.
    """
    pr = state.problem
    lw = pr.layout
    if lw.zone is None:
        raise ValueError("merge_free needs a wrinkled state")
    lt = LAYOUT4 if pr.shank else LAYOUT3
    x = state.x if x is None else np.asarray(x, float)
    _, a, b, _, _ = pr.edges(state.params)
    w1, w2 = pr.zone_edges(state.params)
    y_x = state.sol(x)
    y = np.empty((lt.n, x.size))
    _copy_fixed_regions(lw, lt, pr.shank, y_x, y)
    phi = free_map(x, a, b)[0]
    for rows, lo, hi, sel in ((lw.free, a, w1, phi <= w1), (lw.zone, w1, w2, (phi > w1) & (phi < w2)),
                              (lw.outer, w2, b, phi >= w2)):
        if np.any(sel):
            s_sub = np.clip(free_map_inverse(phi[sel], lo, hi), 0.0, 1.0)
            y[np.ix_(list(lt.free), np.flatnonzero(sel))] = state.sol(s_sub)[list(rows)]
    return y
