"""Guesses between converged states of a path: parameter packing, secant blends and the
predictor's error.

The solver sees the contact angles as logits and the zone edges nested inside the free region
(:class:`~membrane_cli.core.model.Problem`), so guesses are extrapolated in those coordinates and
stay admissible (0 < phi_c1 < phi_w1 < phi_w2 < phi_c2 < pi).
"""

from __future__ import annotations

import numpy as np

from .bvp import pruned_mesh
from .model import PI, Problem
from .point import Point


def logit(x):
    """log(x / (1 - x)), the map of :class:`~membrane_cli.core.model.Problem`'s zone edges."""
    return np.log(x / (1.0 - x))


def expit(z):
    """Inverse of :func:`logit`."""
    return 1.0 / (1.0 + np.exp(-z))


def convert_params(full, pr: Problem) -> np.ndarray:
    """Pack a full (phi_c1, phi_c2, p, h_d[, phi_s[, phi_w1, phi_w2]]) guess into ``pr``'s
    parameter vector."""
    full = np.asarray(full, dtype=float)
    phi_w = (full[5], full[6]) if pr.wrinkled else None
    return pr.pack(*full[:4], phi_s=full[4] if full.size > 4 else None, phi_w=phi_w)


def full_params(pt: Point) -> np.ndarray:
    """(phi_c1, phi_c2, p, h_d, phi_s, phi_w1, phi_w2) of a converged point, whatever its modes
    (phi_s is NaN without the shank, the zone edges NaN without a wrinkled zone)."""
    pr = pt.state.problem
    phs, a, b, p, h_d = pr.edges(pt.state.params)
    w1, w2 = pr.zone_edges(pt.state.params) or (np.nan, np.nan)
    return np.array([a, b, p, h_d, np.nan if phs is None else phs, w1, w2], dtype=float)


_ANGLES = (0, 1, 4)  # the entries of full_params that are angles in (0, pi)


def _logit_full(v):
    """Full params in the coordinates the solver sees: contact angles as logits, zone edges as
    the nested z1, z2 of :class:`~membrane_cli.core.model.Problem` (so an extrapolated zone
    keeps phi_c1 < phi_w1 < phi_w2 < phi_c2)."""
    z = np.array(v, dtype=float)
    for i in _ANGLES:
        z[i] = np.log(v[i] / (PI - v[i]))
    if z.size > 5 and np.isfinite(v[5]):
        a, b, w1, w2 = v[0], v[1], v[5], v[6]
        z[5], z[6] = logit((w1 - a) / (b - a)), logit((w2 - w1) / (b - w1))
    return z


def _unlogit_full(z):
    v = np.array(z, dtype=float)
    for i in _ANGLES:
        v[i] = PI / (1 + np.exp(-z[i]))
    if v.size > 5 and np.isfinite(z[5]):
        a, b = v[0], v[1]
        v[5] = a + (b - a) * expit(z[5])
        v[6] = v[5] + (b - v[5]) * expit(z[6])
    return v


def blend(p_old: Point, p_new: Point, t: float):
    """Guess (x, y, params) at ``new + t (new - old)`` on the newer mesh (t < 0 interpolates)."""
    idx = pruned_mesh(p_new.state)
    x = p_new.state.x[idx]
    y_new = p_new.state.y[:, idx]
    y_old = p_old.state.sol(x)
    y = y_new + t * (y_new - y_old)
    # contact angles extrapolated in logit space, as the solver sees them: stays in (0, pi)
    zn, zo = _logit_full(full_params(p_new)), _logit_full(full_params(p_old))
    return x, y, _unlogit_full(zn + t * (zn - zo))


def shifted(base: Point, a: Point, b: Point, t: float):
    """Guess (x, y, params) at ``base + t (b - a)`` on base's mesh (a, b, base: one model)."""
    x = base.state.x
    y = base.state.y + t * (b.state.sol(x) - a.state.sol(x))
    za, zb = _logit_full(full_params(a)), _logit_full(full_params(b))
    return x, y, _unlogit_full(_logit_full(full_params(base)) + t * (zb - za))


def predictor_error(guess, pt: Point) -> float:
    """Relative error of the predicted unknown parameters and pole stretches."""
    _, y, prm = guess
    got = full_params(pt)[:4]
    e = np.abs(np.asarray(prm)[:4] - got) / (np.abs(got) + 1e-3)
    lay = pt.state.problem.layout
    if y.shape[0] != lay.n:
        return 1.0
    i0, ip = lay.cap[0], lay.base[0]
    e2 = abs(y[i0, 0] - pt.state.y[i0, 0]) / pt.state.y[i0, 0]
    e3 = abs(y[ip, 0] - pt.state.y[ip, 0]) / pt.state.y[ip, 0]
    return float(max(e.max(), e2, e3))
