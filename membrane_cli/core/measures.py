"""Measuring a converged state: the thesis's scaled outputs and the diagnostics, and profiles.

``measure`` turns a converged solution of :func:`~membrane_cli.core.bvp.solve_state` into the
thesis's scaled outputs (4.1-4.7, 4.11-4.13) and the diagnostics (first-integral spread, volume
error, boundary residual, contact pressures, tensions, clearance); ``profile`` gives the
quantities along the whole meridian for tables and figures.  Its own module (not the solver's):
the path measures each state it keeps, and the figures' profiles need no solve.

In a hoop-wrinkled zone (region code ``WRINKLED``) the membrane carries the relaxed tensions
(N1(lam), 0) and the relaxed energy w*(lam); its material hoop stretch is mu*(lam), while the
``mu`` of a region dict stays the geometric u / sin(phi).
"""

from __future__ import annotations

import numpy as np

from .bvp import BASE, CAP, FREE, SHANK, WRINKLED, State, region_arrays, regions_at
from .cubic import CubicPieces
from .model import PI, free_map

def piola_tensions(material, reg: dict):
    """Piola tensions (meridional, hoop) the membrane carries in a region: (w_l, w_m) where it
    is taut, (N1(lam), 0) in a wrinkled zone."""
    if reg["region"] == WRINKLED:
        N1 = material.relaxed(reg["lam"])[0]
        return N1, np.zeros_like(N1)
    return material.tensions(reg["lam"], reg["mu"])


def material_mu(material, reg: dict):
    """Hoop stretch of the material: mu*(lam) in a wrinkled zone, the geometric mu elsewhere."""
    if reg["region"] == WRINKLED:
        return material.mu_star(reg["lam"])
    return reg["mu"]


def energy_density(material, reg: dict):
    """Strain energy per reference area: w*(lam) in a wrinkled zone, w(lam, mu) elsewhere."""
    if reg["region"] == WRINKLED:
        return material.w_relaxed(reg["lam"])
    return material.w(reg["lam"], reg["mu"])


def contact_pressure(state: State, reg: dict) -> np.ndarray:
    """Contact pressure p_c from (2.169): on the cap with tau' = -lam/rho, on the shank
    p + w_mu / (lam rho), p on the support, 0 on the free membrane."""
    pr = state.problem
    p = state.p
    code = reg["region"]
    if code == BASE:
        return np.full_like(reg["phi"], p)
    if code in (FREE, WRINKLED):
        return np.zeros_like(reg["phi"])
    lam, mu, tau, S = reg["lam"], reg["mu"], reg["tau"], reg["sin"]
    w_l, w_m = pr.material.tensions(lam, mu)
    if code == SHANK:
        return p + w_m / (lam * pr.rho)
    # w_m sin(tau)/sin(phi) -> w_m tau'(0) = -w_m lam / rho at the pole
    ratio = np.where(S > 0.0, np.sin(tau) / np.where(S > 0.0, S, 1.0), -lam / pr.rho)
    return p - (w_m * ratio - w_l * lam / pr.rho) / (lam * mu)


#: sub-intervals per mesh interval of the vectorised search for an extremum on the interpolant
_SUB = 8
#: Newton steps on the interpolant after that search (central differences of the sampled values)
_NEWTON_STEPS = 3
#: resamplings of the sample interval next to a bracket end when the best sample is that end
_ZOOMS = 4


def _region_rows(state: State) -> list[tuple]:
    """``(code, state rows, phi edges)`` of each region, parallel to :func:`regions_at`'s list:
    what a function of lam and mu needs at other points than the nodes, without the phi map."""
    pr = state.problem
    lay = pr.layout
    phs, a, b, _, _ = pr.edges(state.params)
    out = [(CAP, lay.cap, None)]
    if pr.shank:
        out.append((SHANK, lay.shank, (phs, a)))
    if pr.wrinkled:
        w1, w2 = pr.zone_edges(state.params)
        out += [(FREE, lay.free, (a, w1)), (WRINKLED, lay.zone, (w1, w2)), (FREE, lay.outer, (w2, b))]
    else:
        out.append((FREE, lay.free, (a, b)))
    out.append((BASE, lay.base, None))
    return out


def _light_region(state: State, spec: tuple, s, y) -> dict:
    """``region``, ``lam`` and ``mu`` of one region at mapped points s with states y: mu is a
    state except on the shank, where it is rho / sin(phi), phi linear in s."""
    code, rows, edges = spec
    if code == SHANK:
        phs, a = edges
        return dict(region=code, lam=y[rows[0]], mu=state.problem.rho / np.sin(phs + s * (a - phs)))
    return dict(region=code, lam=y[rows[0]], mu=y[rows[1]])


def _maximise(state: State, tasks):
    """Maxima of smooth functions on the solution's interpolant near mesh nodes, all at once.

    ``tasks`` holds ``(lo, mid, hi, g)``: a bracket of two mesh intervals around the best node
    ``mid`` and ``g(s, y)``, the values to maximise at points s with states y (shape
    (n, len(s))).  Each task is sampled on ``_SUB`` points per interval; a parabola through the
    best sample and its neighbours, then ``_NEWTON_STEPS`` Newton steps with central differences
    (offsets 1/20, 1/400, ... of the sample spacing) locate the maximum, and the best value seen
    is returned.  Every round evaluates the interpolant once for all tasks: a bounded scalar
    search per quantity (``minimize_scalar``) took two dozen single-point evaluations each and
    was a third of the time of a table row.  Returns ``[(s, value)]``.
    """

    def evaluate(points):  # one interpolant call for every task's points
        s_all = np.concatenate(points)
        y_all = state.sol(s_all)
        out, k = [], 0
        for (_, _, _, g), p in zip(tasks, points):
            out.append(np.asarray(g(p, y_all[:, k:k + p.size]), dtype=float) if p.size else p)
            k += p.size
        return out

    n = len(tasks)
    grids = [np.concatenate([np.linspace(lo, mid, _SUB + 1), np.linspace(mid, hi, _SUB + 1)[1:]])
             for lo, mid, hi, _ in tasks]
    best, centre, h = [(0.0, -np.inf)] * n, [None] * n, [0.0] * n
    for zoom in range(_ZOOMS + 1):
        if not n:
            break
        again = [np.empty(0)] * n
        for i, (grid, v) in enumerate(zip(grids, evaluate(grids))):
            if not grid.size:
                continue
            j = int(np.argmax(v))
            if v[j] > best[i][1]:
                best[i] = (float(grid[j]), float(v[j]))
            if 0 < j < grid.size - 1:
                centre[i] = _vertex(grid[j - 1:j + 2], v[j - 1:j + 2])
                h[i] = float(min(grid[j] - grid[j - 1], grid[j + 1] - grid[j]))
            elif zoom < _ZOOMS and v[j] > v[1 if j == 0 else -2]:
                # the best sample is a bracket end: the maximum may lie between it and the next
                # sample (the clearance dips next to a contact edge); sample that gap again
                k = 1 if j == 0 else grid.size - 2
                again[i] = np.linspace(min(grid[j], grid[k]), max(grid[j], grid[k]), _SUB + 1)
        grids = again
        if not any(g.size for g in grids):
            break
    for it in range(_NEWTON_STEPS + 1):
        for i in range(n):
            c, lo, hi = centre[i], tasks[i][0], tasks[i][2]
            if c is not None and not lo <= c <= hi:
                centre[i] = None
        live = [i for i in range(n) if centre[i] is not None]
        if not live:
            break
        last = it == _NEWTON_STEPS
        pts = [np.empty(0)] * n
        for i in live:
            c = centre[i]
            h[i] /= 20.0
            pts[i] = (np.array([c]) if last else
                      np.array([max(c - h[i], tasks[i][0]), c, min(c + h[i], tasks[i][2])]))
        for i, v in zip(range(n), evaluate(pts)):
            if i not in live:
                continue
            j = int(np.argmax(v))
            if v[j] > best[i][1]:
                best[i] = (float(pts[i][j]), float(v[j]))
            centre[i] = None if last else _vertex(pts[i], v)
    return best


def _vertex(x, v):
    """Abscissa of the vertex of the parabola through three points with increasing x, or None
    when they do not bend downwards (no maximum to step to)."""
    x0, x1, x2 = (float(t) for t in x)
    v0, v1, v2 = (float(t) for t in v)
    if not x0 < x1 < x2:
        return None
    a, b = (x1 - x0) * (v1 - v2), (x1 - x2) * (v1 - v0)
    if not (v1 - v0) / (x1 - x0) > (v2 - v1) / (x2 - x1):  # not concave
        return None
    return x1 - 0.5 * ((x1 - x0) * a - (x1 - x2) * b) / (a - b)


def _extrema(state: State, regs: list[dict], quantities) -> list[tuple[float, float]]:
    """Extrema of functions of the region dicts (lam, mu and the region code) over all regions:
    best node, then refined on the interpolant, all in one :func:`_maximise`.

    ``quantities`` holds ``(func, sign, skip)``: sign +1 for a maximum, -1 for a minimum, skip
    the region codes left out.  Returns ``[(value, phi)]``.
    """
    rows = _region_rows(state)
    nodes, tasks, owner = [], [], []
    for q, (func, sign, skip) in enumerate(quantities):
        best = (-np.inf, 0, 0)
        for k, reg in enumerate(regs):
            if reg["region"] in skip:
                continue
            v = sign * np.asarray(func(reg))
            i = int(np.argmax(v))
            if v[i] > best[0]:
                best = (float(v[i]), k, i)
        nodes.append(best)
        _, k, i = best
        x = regs[k]["s"]
        if 0 < i < x.size - 1:  # at a region end (s = 0, 1) the node's value is the extremum
            tasks.append((float(x[i - 1]), float(x[i]), float(x[i + 1]),
                          lambda sv, yv, f=func, sg=sign, spec=rows[k]:
                          sg * np.asarray(f(_light_region(state, spec, sv, yv)))))
            owner.append(q)
    out = [(sign * v, float(regs[k]["phi"][i])) for (v, k, i), (_, sign, _) in zip(nodes, quantities)]
    for q, (sv, v) in zip(owner, _maximise(state, tasks)):
        if v > nodes[q][0]:
            k = nodes[q][1]
            phi = regions_at(state, np.array([sv]), state.sol(np.array([sv])))[k]["phi"][0]
            out[q] = (quantities[q][1] * v, float(phi))
    return out


def measure(state: State, *, E_p: float | None, E_p_thesis: float | None, p0: float,
            d_bar: float) -> dict:
    """Scaled outputs and diagnostics of one converged state (the table row)."""
    pr = state.problem
    lay = pr.layout
    mat = pr.material
    r0, rho = pr.r0, pr.rho
    phs, a, b, p, h_d = pr.edges(state.params)
    y = state.y
    regs = region_arrays(state)

    u_c2 = y[lay.last_free[1], -1] * np.sin(b)
    F = p * PI * u_c2**2
    E = stored_energy(state)
    V = y[lay.last_free[4], -1]

    # max J and min tension over phi, wherever they are (refined on the interpolant); J is the
    # material's dilation (lam mu*(lam) in a wrinkled zone: local failure is a material limit).
    # The tensions the membrane carries: the hoop tension of a wrinkled zone is zero by
    # construction and not a minimum to look for (its taut neighbours reach 0 at the edges)
    (J_max, phi_J), (min_T1, _), (min_T2, _) = _extrema(state, regs, [
        (lambda r: r["lam"] * material_mu(mat, r), 1.0, ()),
        (lambda r: piola_tensions(mat, r)[0], -1.0, ()),
        (lambda r: piola_tensions(mat, r)[1], -1.0, (WRINKLED,)),
    ])
    J0 = mat.J_limit
    min_T = min(min_T1, min_T2)
    min_pc = _min_contact_pressure(state, regs)
    spread = _first_integral_spread(mat, regs, p)
    min_gap = _clearance(state, regs, h_d, rho)

    bc_res = float(np.max(np.abs(pr.bc(y[:, 0], y[:, -1], state.params))))
    row = {
        "d_bar": d_bar,
        "phi_c1_bar": a / PI,
        "phi_c2_bar": b / PI,
        "area_c1_pct": 100.0 * (1.0 - np.cos(a)) / 2.0,
        "area_c2_pct": 100.0 * (1.0 + np.cos(b)) / 2.0,
        "lambda_0_bar": y[lay.cap[0], 0] / r0,
        "lambda_pi_bar": y[lay.base[0], 0] / r0,
        "p_bar": p / p0,
        "F_bar": F / r0,
        "u_c2_over_rho": u_c2 / rho,
        "E_over_AG": E,
        "E_over_Ep": E / E_p if E_p else float("nan"),
        "E_over_Ep_thesis": E / E_p_thesis if E_p_thesis else float("nan"),
        "J_max_over_J0": J_max / J0 if J0 else float("nan"),
        "phi_J_max_bar": phi_J / PI,
        "V_over_V0": V,
        "lambda_0": y[lay.cap[0], 0],
        "lambda_pi": y[lay.base[0], 0],
        "p": p,
        "h_d": h_d,
        "tau_c1": y[lay.cap[2], -1] if not pr.shank else -PI / 2.0,
        "phi_s_bar": (phs / PI) if pr.shank else float("nan"),
        "min_tension": min_T,
        "min_contact_pressure": min_pc,
        "min_gap": min_gap,
        "first_integral_spread": spread,
        "volume_error": abs(V - 1.0) if pr.pressure == "volume" else 0.0,
        "bc_residual": bc_res,
        "rms_residual": state.rms_max,
        "tol": state.tol,
        "mesh_nodes": int(state.x.size),
        "solve_time_s": state.solve_time,
        "continuation": pr.control,
        "event": "",
    }
    row.update(wrinkle_measures(state, regs, min_T1, min_T2))
    return {k: (float(v) if isinstance(v, (np.floating, np.integer)) and k != "mesh_nodes" else v)
            for k, v in row.items()}


def _min_contact_pressure(state: State, regs: list[dict]) -> float:
    """Smallest contact pressure over the regions in contact (indenter, shank, support)."""
    min_pc = np.inf
    for reg in regs:
        if reg["region"] not in (FREE, WRINKLED):
            min_pc = min(min_pc, float(np.min(contact_pressure(state, reg))))
    return min_pc


def _first_integral_spread(mat, regs: list[dict], p: float) -> float:
    """Spread of the first integral (2.193) over the free membrane, relative to its terms."""
    frees = [r for r in regs if r["region"] in (FREE, WRINKLED)]  # path order
    # the first integral holds through a wrinkled zone too (2.193 needs only 2.190 and 2.174,
    # both of which hold with the relaxed tensions), so it spans the whole free membrane
    I = np.concatenate([PI * p * r["u"] ** 2
                        - 2.0 * PI * piola_tensions(mat, r)[0] * r["sin"] * np.sin(r["tau"])
                        for r in frees])
    # relative to the size of its terms (>= F): near first contact F -> 0 while the two terms
    # stay O(1) and cancel, so a spread relative to F would measure absolute error / F
    scale = float(max(np.max(PI * abs(p) * r["u"] ** 2) for r in frees))
    return float((I.max() - I.min()) / scale) if scale > 0 else float("nan")


def wrinkle_measures(state: State, regs: list[dict], min_T1: float, min_T2: float) -> dict:
    """Zone edges, wrinkled area and the tension-field checks of one state.

    ``wrinkle_phi1_bar``, ``wrinkle_phi2_bar`` (phi/pi of the zone's edges, NaN without one),
    ``wrinkled_area_pct`` (share of the reference area, NaN without one),
    ``min_meridional_tension`` and ``min_hoop_tension`` (smallest Piola tensions the membrane
    carries; the hoop one over the taut regions only), and ``wrinkle_margin``: max over the zone
    of mu / mu*(lam) - 1, which tension-field theory needs <= 0 (0 at the edges; NaN without a
    zone).
    """
    pr = state.problem
    out = {"min_meridional_tension": min_T1, "min_hoop_tension": min_T2}
    if not pr.wrinkled:
        out.update(wrinkle_phi1_bar=float("nan"), wrinkle_phi2_bar=float("nan"),
                   wrinkled_area_pct=float("nan"), wrinkle_margin=float("nan"))
        return out
    w1, w2 = pr.zone_edges(state.params)
    zone = next(r for r in regs if r["region"] == WRINKLED)
    ratio = zone["mu"] / pr.material.mu_star(zone["lam"]) - 1.0
    out.update(wrinkle_phi1_bar=w1 / PI, wrinkle_phi2_bar=w2 / PI,
               wrinkled_area_pct=100.0 * (np.cos(w1) - np.cos(w2)) / 2.0,
               wrinkle_margin=float(np.max(ratio)))
    return out


# Gauss-Legendre nodes and weights on [0, 1], 4 points: exact for degree 7, so the quadrature
# error stays below the O(h^4) error of the collocation solution itself.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


def stored_energy(state: State) -> float:
    """E / (A G) = (1/2) int_0^pi w sin(phi) dphi, by Gauss-Legendre on every mesh interval:
    in C where the problem's right-hand side is compiled and the solution's cubic lies on the
    state's mesh (:mod:`.kernel`), else :func:`stored_energy_numpy`."""
    compiled, sol = state.problem.compiled, state.sol
    if (compiled is not None and isinstance(sol, CubicPieces) and sol.x.shape == state.x.shape
            and np.array_equal(sol.x, state.x)):
        return float(compiled.stored_energy(sol.x, sol.c, state.params, _GL_X, _GL_W))
    return stored_energy_numpy(state)


def stored_energy_numpy(state: State) -> float:
    """:func:`stored_energy` in numpy: the reference the compiled one is held to."""
    x = state.x
    h = np.diff(x)
    s = (x[:-1, None] + h[:, None] * _GL_X[None, :]).ravel()
    wts = (h[:, None] * _GL_W[None, :]).ravel()
    mat = state.problem.material
    total = 0.0
    for reg in regions_at(state, s, state.sol(s)):
        total += np.dot(wts, energy_density(mat, reg) * reg["sin"] * reg["dphi"])
    return float(0.5 * total)


def _gap(u, h, h_d, rho):
    """Clearance of points (u, h) to indenter (cylinder on a hemispherical cap) and support."""
    zc = h_d + rho  # centre of the cap
    gap_ind = np.where(h > zc, u - rho, np.hypot(u, h - zc) - rho)
    return np.minimum(gap_ind, h)


def _clearance(state: State, regs: list[dict], h_d: float, rho: float) -> float:
    """Smallest clearance of the free membrane to indenter and support (< 0: interpenetration).

    The free membrane leaves both contacts tangentially, so the clearance is 0 at its two ends
    (phi_c1, phi_c2) and grows quadratically; those end nodes are excluded.  The smallest nodal
    value is refined on the interpolant (as max J is, :func:`_maximise`), so the event function
    does not follow the node placement.  A wrinkled state's free membrane is three regions
    (taut, zone, taut).
    """
    ks = [j for j, r in enumerate(regs) if r["region"] in (FREE, WRINKLED)]
    best = (np.inf, None, None)
    for n_k, k in enumerate(ks):
        r = regs[k]
        g = _gap(r["u"], r["h"], h_d, rho)
        lo_i = 1 if n_k == 0 else 0
        hi_i = g.size - 1 if n_k == len(ks) - 1 else g.size
        if hi_i <= lo_i:
            continue
        i = lo_i + int(np.argmin(g[lo_i:hi_i]))
        if g[i] < best[0]:
            best = (float(g[i]), k, i)
    g_min, k, i = best
    if k is None:
        return float("inf")
    if g_min > 1e-3 * rho:
        return g_min  # far from any contact: the nodal value is enough (a third of a
        #               failure-map path's time went into refining it)
    x = regs[k]["s"]
    lo, hi = x[max(i - 1, 0)], x[min(i + 1, x.size - 1)]  # the two intervals around node i
    _, rows, (phi_lo, phi_hi) = _region_rows(state)[k]

    def minus_gap(sv, yv):
        phi = free_map(sv, phi_lo, phi_hi)[0]
        return -_gap(yv[rows[1]] * np.sin(phi), yv[rows[3]], h_d, rho)

    ((_, v),) = _maximise(state, [(float(lo), float(x[i]), float(hi), minus_gap)])
    return float(min(g_min, -v))


def profile(state: State, n: int = 200) -> dict:
    """Profiles along the whole meridian: phi, u, h, lam, mu, J, Cauchy tensions, p_c, region.

    ``mu`` is the geometric hoop stretch u / sin(phi); ``mu_star`` the natural width mu*(lam)
    (where the hoop tension would vanish); ``wrinkled`` marks the hoop-wrinkled zone (region 5),
    where ``J`` is the material's dilation lam mu*(lam) and T1 = N1 / mu is the meridional force
    per unit length of the mean surface's parallel circle (u T1 = N1 sin(phi)).
    """
    pr = state.problem
    s = np.linspace(0.0, 1.0, n)
    cols = {k: [] for k in ("phi", "u", "h", "lam", "mu", "J", "T1", "T2", "p_c", "region",
                            "mu_star", "wrinkled")}
    ys = state.sol(s)
    tmp = State(pr, s, ys, state.params, state.sol, state.rms_max, 0.0)
    mat = pr.material
    for reg in region_arrays(tmp):
        order = slice(None) if reg["region"] != BASE else slice(None, None, -1)
        w_l, w_m = piola_tensions(mat, reg)
        vals = dict(phi=reg["phi"], u=reg["u"], h=reg["h"], lam=reg["lam"], mu=reg["mu"],
                    J=reg["lam"] * material_mu(mat, reg), T1=w_l / reg["mu"],
                    T2=w_m / reg["lam"], p_c=contact_pressure(tmp, reg),
                    region=np.full(n, reg["region"]), mu_star=mat.mu_star(reg["lam"]),
                    wrinkled=np.full(n, reg["region"] == WRINKLED))
        for k, v in vals.items():
            cols[k].append(np.asarray(v)[order])
    return {k: np.concatenate(v) for k, v in cols.items()}
