"""Solving one equilibrium state and measuring it.

``solve_state`` wraps scipy's ``solve_bvp`` for one :class:`~membrane_cli.core.model.Problem`;
``measure`` turns a converged solution into the thesis's scaled outputs (4.1-4.7, 4.11-4.13) and
the diagnostics (first-integral spread, volume error, boundary residual, contact pressures,
tensions, clearance).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_bvp
from scipy.optimize import minimize_scalar

from .model import H2, LAM1, LAM2, LAM3, MU1, MU2, MU3, PI, TAU1, TAU2, V2, Problem, free_map, phi_of

#: solve_bvp status codes, named (scipy's TERMINATION_MESSAGES, and what to change)
STATUS = {
    0: "converged",
    1: "the maximum number of mesh nodes was exceeded (loosen tol or raise max_nodes)",
    2: "a singular Jacobian was encountered (the state is degenerate: a contact region vanished?)",
    3: "the solver could not satisfy the boundary conditions to tolerance",
}


@dataclass
class State:
    """A converged equilibrium: the problem, the collocation solution and its measurements."""

    problem: Problem
    x: np.ndarray  # mesh in s, shape (m,)
    y: np.ndarray  # states, shape (N_STATES, m)
    params: np.ndarray
    sol: object  # callable cubic interpolant s -> y
    rms_max: float
    solve_time: float
    rms: np.ndarray | None = None  # per-interval relative rms residuals
    tol: float = 1e-6

    @property
    def phi_c1(self) -> float:
        return float(self.problem.unpack(self.params)[0])

    @property
    def phi_c2(self) -> float:
        return float(self.problem.unpack(self.params)[1])

    @property
    def p(self) -> float:
        return float(self.problem.unpack(self.params)[2])

    @property
    def h_d(self) -> float:
        return float(self.problem.unpack(self.params)[3])

    @property
    def lam0(self) -> float:
        return float(self.y[LAM1, 0])


class SolveFailure(Exception):
    """One solve did not converge; ``status`` is solve_bvp's, ``message`` says why."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


#: tolerance of the first, coarse pass of a two-pass solve
COARSE_TOL = 1e-5


def solve_state(problem: Problem, x, y, params, *, tol: float = 1e-6, max_nodes: int = 20000,
                bc_tol: float | None = None, two_pass: bool = True) -> State:
    """Solve the BVP from the initial guess ``(x, y, params)``; raise :class:`SolveFailure`.

    A tight tolerance is reached in two passes: a coarse solve from the guess, then a refining
    solve from the coarse solution.  Newton from a rough guess on a fine mesh at a tight
    tolerance can wander and inflate the mesh; the coarse pass converges on few nodes and the
    refining pass then only adds nodes where the converged solution needs them.
    """
    t0 = time.perf_counter()
    kw = dict(fun_jac=problem.jac, bc_jac=problem.bc_jac, max_nodes=max_nodes)
    if two_pass and tol < COARSE_TOL:
        res = solve_bvp(problem.fun, problem.bc, x, y, p=params, tol=COARSE_TOL,
                        bc_tol=COARSE_TOL, **kw)
        if res.status == 0:
            x, y, params = res.x, res.y, res.p
    res = solve_bvp(problem.fun, problem.bc, x, y, p=params, tol=tol,
                    bc_tol=tol if bc_tol is None else bc_tol, **kw)
    dt = time.perf_counter() - t0
    if res.status != 0:
        raise SolveFailure(res.status, STATUS.get(res.status, res.message))
    a, b = problem.unpack(res.p)[:2]
    if not (0.0 < a < b < PI) or not np.all(np.isfinite(res.y)):
        raise SolveFailure(3, f"converged to an unphysical state (phi_c1 = {a:.6g}, phi_c2 = {b:.6g})")
    if np.any(res.y[[LAM1, MU1, LAM2, MU2, LAM3, MU3]] <= 0.0):
        raise SolveFailure(3, "converged to a state with a non-positive stretch")
    return State(problem, res.x, res.y, res.p, res.sol, float(np.max(res.rms_residuals)), dt,
                 res.rms_residuals, tol)


def pruned_mesh(state: State, keep_below: float = 0.02) -> np.ndarray:
    """Indices of a coarser mesh: drop every other node where both neighbouring intervals
    have residuals below ``keep_below * tol``.

    solve_bvp only ever adds nodes; along a path the mesh would keep every node any earlier state
    needed.  Merging two intervals multiplies the residual of the 4th-order collocation by about
    2^4 to 2^5, so intervals well below the tolerance can be merged and the next solve re-adds
    nodes only where the new state needs them.
    """
    m = state.x.size
    if state.rms is None or m < 8:
        return np.arange(m)
    small = state.rms < keep_below * state.tol
    keep = np.ones(m, dtype=bool)
    i = 1
    while i < m - 1:
        if small[i - 1] and small[i]:
            keep[i] = False
            i += 2  # never drop two neighbours in a row
        else:
            i += 1
    return np.flatnonzero(keep)


# ------------------------------------------------------------------------------------------
# measurements


def region_arrays(state: State, n_extra: int = 0):
    """Per-region arrays on the mesh (plus midpoints when ``n_extra``): phi, lam, mu, tau, h."""
    x = state.x
    if n_extra:
        mids = 0.5 * (x[1:] + x[:-1])
        x = np.sort(np.concatenate([x, mids]))
        y = state.sol(x)
    else:
        y = state.y
    pr = state.problem
    a, b, p, h_d = pr.unpack(state.params)
    out = []
    # cap
    phi = x * a
    tau = y[TAU1]
    out.append(dict(region=1, s=x, phi=phi, sin=np.sin(phi), lam=y[LAM1], mu=y[MU1], tau=tau,
                    h=h_d + pr.rho * (1.0 - np.cos(tau))))
    phi = free_map(x, a, b)[0]
    out.append(dict(region=2, s=x, phi=phi, sin=np.sin(phi), lam=y[LAM2], mu=y[MU2], tau=y[TAU2],
                    h=y[H2]))
    c = PI - b
    phi = PI - x * c
    out.append(dict(region=3, s=x, phi=phi, sin=np.sin(x * c), lam=y[LAM3], mu=y[MU3],
                    tau=np.full_like(x, PI), h=np.zeros_like(x)))
    for r in out:
        r["u"] = r["mu"] * r["sin"]
    return out


def contact_pressure(state: State, reg: dict) -> np.ndarray:
    """Contact pressure p_c from (2.169): on the cap with tau' = -lam/rho; p on the support."""
    pr = state.problem
    p = state.p
    if reg["region"] == 3:
        return np.full_like(reg["phi"], p)
    if reg["region"] == 2:
        return np.zeros_like(reg["phi"])
    lam, mu, tau, S = reg["lam"], reg["mu"], reg["tau"], reg["sin"]
    w_l, w_m = pr.material.tensions(lam, mu)
    # w_m sin(tau)/sin(phi) -> w_m tau'(0) = -w_m lam / rho at the pole
    ratio = np.where(S > 0.0, np.sin(tau) / np.where(S > 0.0, S, 1.0), -lam / pr.rho)
    return p - (w_m * ratio - w_l * lam / pr.rho) / (lam * mu)


def _max_on_interpolant(state: State, region: int, func, s_guess: float, s_grid) -> tuple[float, float]:
    """Refine a maximum of ``func(region dict)`` near ``s_guess`` on the cubic interpolant."""
    i = int(np.searchsorted(s_grid, s_guess))
    lo = s_grid[max(i - 1, 0)]
    hi = s_grid[min(i + 1, len(s_grid) - 1)]
    if hi <= lo:
        return s_guess, func_at(state, region, func, s_guess)

    res = minimize_scalar(lambda s: -func_at(state, region, func, s), bounds=(lo, hi),
                          method="bounded", options={"xatol": 1e-12})
    return float(res.x), float(-res.fun)


def func_at(state: State, region: int, func, s: float) -> float:
    ys = state.sol(np.array([s]))
    a, b, p, h_d = state.problem.unpack(state.params)
    if region == 1:
        lam, mu = ys[LAM1], ys[MU1]
    elif region == 2:
        lam, mu = ys[LAM2], ys[MU2]
    else:
        lam, mu = ys[LAM3], ys[MU3]
    return float(func(lam, mu)[0]) if np.ndim(func(lam, mu)) else float(func(lam, mu))


def measure(state: State, *, E_p: float | None, E_p_thesis: float | None, p0: float,
            d_bar: float) -> dict:
    """Scaled outputs and diagnostics of one converged state (the table row, without ``event``)."""
    pr = state.problem
    mat = pr.material
    r0, rho = pr.r0, pr.rho
    a, b, p, h_d = pr.unpack(state.params)
    y = state.y
    regs = region_arrays(state)

    u_c2 = y[MU2, -1] * np.sin(b)
    F = p * PI * u_c2**2
    E = stored_energy(state)
    V = y[V2, -1]

    # max J over phi, wherever it is (refined on the interpolant around the best node)
    J_max, phi_J = -np.inf, 0.0
    J0 = mat.J_limit
    for reg in regs:
        Jr = reg["lam"] * reg["mu"]
        i = int(np.argmax(Jr))
        if Jr[i] > J_max:
            J_max, phi_J, best = float(Jr[i]), float(reg["phi"][i]), (reg["region"], reg["s"][i])
    region, s_best = best
    if 0.0 < s_best < 1.0:
        s_ref, J_ref = _max_on_interpolant(state, region, lambda l, m: l * m, s_best, state.x)
        if J_ref > J_max:
            J_max = J_ref
            phi_J = float(phi_of(np.array(s_ref), a, b, region))

    # tensions (wrinkling), contact pressures, first integral, clearance
    min_T = np.inf
    min_pc = np.inf
    for reg in regs:
        w_l, w_m = mat.tensions(reg["lam"], reg["mu"])
        min_T = min(min_T, float(np.min(w_l)), float(np.min(w_m)))
        if reg["region"] != 2:
            min_pc = min(min_pc, float(np.min(contact_pressure(state, reg))))
    free = regs[1]
    w_l, _ = mat.tensions(free["lam"], free["mu"])
    I = PI * p * free["u"] ** 2 - 2.0 * PI * w_l * free["sin"] * np.sin(free["tau"])
    spread = float((I.max() - I.min()) / abs(F)) if F != 0 else float("nan")
    min_gap = _clearance(free, h_d, rho)

    bc_res = float(np.max(np.abs(pr.bc(y[:, 0], y[:, -1], state.params))))
    row = {
        "d_bar": d_bar,
        "phi_c1_bar": a / PI,
        "phi_c2_bar": b / PI,
        "area_c1_pct": 100.0 * (1.0 - np.cos(a)) / 2.0,
        "area_c2_pct": 100.0 * (1.0 + np.cos(b)) / 2.0,
        "lambda_0_bar": y[LAM1, 0] / r0,
        "lambda_pi_bar": y[LAM3, 0] / r0,
        "p_bar": p / p0,
        "F_bar": F / r0,
        "u_c2_over_rho": u_c2 / rho,
        "E_over_AG": E,
        "E_over_Ep": E / E_p if E_p else float("nan"),
        "E_over_Ep_thesis": E / E_p_thesis if E_p_thesis else float("nan"),
        "J_max_over_J0": J_max / J0 if J0 else float("nan"),
        "phi_J_max_bar": phi_J / PI,
        "V_over_V0": V,
        "lambda_0": y[LAM1, 0],
        "lambda_pi": y[LAM3, 0],
        "p": p,
        "h_d": h_d,
        "tau_c1": y[TAU1, -1],
        "min_tension": min_T,
        "min_contact_pressure": min_pc,
        "min_gap": min_gap,
        "first_integral_spread": spread,
        "volume_error": abs(V - 1.0) if pr.pressure == "volume" else 0.0,
        "bc_residual": bc_res,
        "rms_residual": state.rms_max,
        "mesh_nodes": int(state.x.size),
        "solve_time_s": state.solve_time,
        "continuation": pr.control,
        "event": "",
    }
    return {k: (float(v) if isinstance(v, (np.floating, np.integer)) and k != "mesh_nodes" else v)
            for k, v in row.items()}


# Gauss-Legendre nodes and weights on [0, 1], 4 points: exact for degree 7, so the quadrature
# error stays below the O(h^4) error of the collocation solution itself.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(4)
_GL_X = 0.5 * (_GL_X + 1.0)
_GL_W = 0.5 * _GL_W


def stored_energy(state: State) -> float:
    """E / (A G) = (1/2) int_0^pi w sin(phi) dphi, by Gauss-Legendre on every mesh interval."""
    x = state.x
    h = np.diff(x)
    s = (x[:-1, None] + h[:, None] * _GL_X[None, :]).ravel()
    wts = (h[:, None] * _GL_W[None, :]).ravel()
    y = state.sol(s)
    a, b, _, _ = state.problem.unpack(state.params)
    c = PI - b
    w = state.problem.material.w
    total = a * np.dot(wts, w(y[LAM1], y[MU1]) * np.sin(s * a))
    phi2, D2 = free_map(s, a, b)
    total += np.dot(wts, w(y[LAM2], y[MU2]) * np.sin(phi2) * D2)
    total += c * np.dot(wts, w(y[LAM3], y[MU3]) * np.sin(s * c))
    return float(0.5 * total)


def _clearance(free: dict, h_d: float, rho: float) -> float:
    """Smallest clearance of the free membrane to indenter and support (< 0: interpenetration).

    The free region leaves both contacts tangentially, so the clearance is 0 at its two ends and
    grows quadratically; the end nodes are excluded.
    """
    u, h = free["u"][1:-1], free["h"][1:-1]
    if u.size == 0:
        return float("inf")
    zc = h_d + rho  # centre of the cap
    gap_ind = np.where(h > zc, u - rho, np.hypot(u, h - zc) - rho)
    return float(min(np.min(gap_ind), np.min(h)))


def profile(state: State, n: int = 200) -> dict:
    """Profiles along the whole meridian: phi, u, h, lam, mu, J, Cauchy tensions, p_c, region."""
    pr = state.problem
    s = np.linspace(0.0, 1.0, n)
    cols = {k: [] for k in ("phi", "u", "h", "lam", "mu", "J", "T1", "T2", "p_c", "region")}
    ys = state.sol(s)
    tmp = State(pr, s, ys, state.params, state.sol, state.rms_max, 0.0)
    for reg in region_arrays(tmp):
        order = slice(None) if reg["region"] != 3 else slice(None, None, -1)
        w_l, w_m = pr.material.tensions(reg["lam"], reg["mu"])
        vals = dict(phi=reg["phi"], u=reg["u"], h=reg["h"], lam=reg["lam"], mu=reg["mu"],
                    J=reg["lam"] * reg["mu"], T1=w_l / reg["mu"], T2=w_m / reg["lam"],
                    p_c=contact_pressure(tmp, reg), region=np.full(n, reg["region"]))
        for k, v in vals.items():
            cols[k].append(np.asarray(v)[order])
    return {k: np.concatenate(v) for k, v in cols.items()}
