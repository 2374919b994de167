"""The fit's search: its variables, the objective with G projected out, the start, the optimizer.

Residual and parameters
    The relative force residual r_i = F_model(d_i) / F_i - 1 over the points with d > 0 (a
    point at d = 0 has F = 0 by definition and carries no information), minimised by
    ``scipy.optimize.least_squares`` (trust-region reflective, bounds).  G is projected out
    (variable projection: for given (J0, r0) the best G is closed-form, :class:`Objective`), so
    the optimizer works on the path parameters c = 2/(J0 - 1) and ln(r0 - 1) only (see
    :func:`to_internal` for why c), with a forward-difference Jacobian, one path per column.
    Paths move smoothly with the parameters (forward differences of steps 1e-6 to 1e-4 agree
    to 1e-5).

Start
    A grid of coarse paths (tol ``GRID_TOL`` = 1e-3) over J0 and r0 within the model's domain,
    G by projection at each; the optimizer starts from the best point (:func:`grid_start`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np

from membrane_cli.errors import SolverError

from .data import FitData
from .model import Curve, ForwardModel, model_domain

#: tolerance of the start grid's paths, and the largest inflation it tries
GRID_TOL = 1e-3
GRID_R0_MAX = 2.0
#: forward-difference step in the fit variables c = 2/(J0 - 1) (relative, fd_scale) and ln(r0 - 1)
FD_STEP = 1e-3
#: search bounds: J0 - 1 in [a/A, J0_MAX - 1] (J0 - 1 >= rho, 2.232), r0 - 1 >= R0_MIN_STRAIN.
#: J0 = 100 is an areal stretch of 100 before local failure, beyond any membrane; data that push
#: the fit there do not identify J0 (it says so), and the core's path to failure grows long with
#: J0 (J0 = 1e4: 1600 states, 25 s, measured)
J0_MAX = 100.0
R0_MIN_STRAIN = 1e-4
#: relative decrease of the cost below which the optimizer stops: with noise sigma the cost is
#: n sigma^2 / 2, so 1e-6 of it moves the parameters by far less than 1% of their interval (the
#: last steps before an xtol stop were 7 rejected trials, a path each); noise-free data, whose
#: cost falls by orders per step, still stop on xtol
FTOL = 1e-6
#: trials in a row without progress, within the forward-difference step of the best point,
#: that end the search (see Objective.residual)
STALL_TRIALS = 3
#: most residual evaluations of the optimizer (each a path; the Jacobian costs one per
#: free path parameter more)
MAX_NFEV = 30


#: the fit's variable for each parameter (for the result's ``optimizer.variables``)
VARIABLES = {"G": "ln(G)", "J0": "c = 2/(J0 - 1)", "r0": "ln(r0 - 1)"}


def to_internal(name: str, value: float) -> float:
    """The fit's variable: ln G, c = 2 / (J0 - 1), ln(r0 - 1).

    c because the Varga energy is affine in it: w = G [2(lam + mu) - 4 - 2 ln J +
    c (J - 1 - ln J)] (2.117 with J0 = 1 + 2/c), so the model is close to linear in c and
    Gauss-Newton steps along the G-J0 valley land (in ln(J0 - 1) the optimizer crawled along it:
    22 residual evaluations instead of 7, measured).  c -> 0 is J0 -> infinity, a finite limit
    of the material, so an interval of c reaching 0 is one of J0 without an upper end.
    """
    if name == "G":
        return math.log(value)
    if name == "J0":
        return 2.0 / (value - 1.0)
    return math.log(value - 1.0)


def from_internal(name: str, z: float) -> float:
    if name == "J0":
        return 1.0 + 2.0 / z if z > 0 else math.inf
    if not math.isfinite(z) or abs(z) > 700.0:  # exp overflows: an unbounded interval
        return (math.inf if z > 0 else (0.0 if name == "G" else 1.0))
    return math.exp(z) if name == "G" else 1.0 + math.exp(z)


def interval(name: str, z: float, half: float) -> list[float]:
    """The parameter interval of the fit-variable interval z +- half (J0 decreases with c)."""
    a, b = from_internal(name, z - half), from_internal(name, z + half)
    return [min(a, b), max(a, b)]


def fd_scale(name: str, z: float) -> float:
    """Size of the fit variable the forward difference is relative to."""
    return max(abs(z), 1e-2) if name == "J0" else 1.0


class _Stalled(Exception):
    """Raised by :meth:`Objective.residual` to end a search that no longer makes progress."""


class Objective:
    """The relative force misfit as a function of the path parameters z (c = 2/(J0 - 1),
    ln(r0 - 1), whichever are free), with G projected out.

    G only scales the model force, so for given (J0, r0) the best G is closed-form (variable
    projection, Golub and Pereyra): with q_i = A F_bar_i / F_i, G* = sum q / sum q^2.  The
    optimizer then works on the projected residual r(z) = G*(z) q(z) - 1, which removes the
    long curved valley G ~ J0^0.2 (the fit of all three at once took 100 paths noise-free,
    this one 23; measured).
    """

    def __init__(self, model: ForwardModel, data: FitData, path_free: Sequence[str],
                 fixed: Mapping[str, float], upper: np.ndarray):
        self.model, self.data = model, data
        self.path_free, self.fixed = tuple(path_free), dict(fixed)
        self.mask = data.fitted
        # q_i = A F_bar_i / F_i: the model force per unit G over the measured force
        self.scale = data.A / np.where(self.mask, data.F, 1.0)
        self.upper = upper
        self.best: tuple[float, np.ndarray] | None = None  # (cost, z) of the optimizer's best trial
        self.stalled = 0
        self.n_jac = 0

    def values(self, z) -> dict[str, float]:
        v = dict(self.fixed)
        for name, zi in zip(self.path_free, z):
            v[name] = from_internal(name, float(zi))
        return v

    def curve(self, z, tol=None) -> Curve:
        v = self.values(z)
        return self.model(v.get("J0"), v["r0"], tol)

    def q(self, cur: Curve) -> np.ndarray:
        return (cur.F_bar * self.scale)[self.mask]

    def G_of(self, q) -> float:
        """G: fixed, or the best G for this curve (variable projection)."""
        if "G" in self.fixed:
            return self.fixed["G"]
        s = float(np.dot(q, q))
        return float(np.sum(q) / s) if s > 0 else math.nan

    def _residual(self, z) -> np.ndarray:
        q = self.q(self.curve(z))
        G = self.G_of(q)
        return (G * q - 1.0) if math.isfinite(G) else -np.ones_like(q)

    def residual(self, z) -> np.ndarray:
        """The optimizer's residual; raises :class:`_Stalled` after ``STALL_TRIALS`` trials in a
        row that lower the best cost by less than 1e-9 of it, all closer to the best point than
        the forward-difference step.  There the Jacobian (error ~ the step) no longer resolves
        the cost, and the trust region would only keep shrinking, a path per trial (10 such
        trials ended a constant-pressure fit before, measured)."""
        z = np.asarray(z, dtype=float)
        r = self._residual(z)
        cost = 0.5 * float(np.dot(r, r))
        if self.best is None or cost < self.best[0] * (1 - 1e-9):
            self.best, self.stalled = (cost, z.copy()), 0
        else:
            near = np.all(np.abs(z - self.best[1]) <= FD_STEP * np.array(
                [fd_scale(n, v) for n, v in zip(self.path_free, self.best[1])]))
            self.stalled = self.stalled + 1 if near else 0
            if self.stalled >= STALL_TRIALS:
                raise _Stalled()
        return r

    def _step(self, z, k) -> float:
        h = FD_STEP * fd_scale(self.path_free[k], z[k])
        return h if z[k] + h <= self.upper[k] else -h

    def jacobian(self, z) -> np.ndarray:
        """Forward differences of the projected residual (each column one path)."""
        self.n_jac += 1
        z = np.asarray(z, dtype=float)
        r = self._residual(z)
        J = np.empty((r.size, len(self.path_free)))
        for k in range(len(self.path_free)):
            h = self._step(z, k)
            zp = z.copy()
            zp[k] += h
            J[:, k] = (self._residual(zp) - r) / h
        return J

    def full_jacobian(self, z, free: Sequence[str]) -> np.ndarray:
        """Jacobian of r = G q(z) - 1 in (ln G, z) at G = G*(z), the free parameters in the
        order of ``free``: the one the confidence intervals need.  The paths are the ones
        :meth:`jacobian` followed at the same z (cached)."""
        z = np.asarray(z, dtype=float)
        q = self.q(self.curve(z))
        G = self.G_of(q)
        J = np.empty((q.size, len(free)))
        for c, name in enumerate(free):
            if name == "G":
                J[:, c] = G * q  # dr/d(ln G) = F_model / F
                continue
            k = self.path_free.index(name)
            h = self._step(z, k)
            zp = z.copy()
            zp[k] += h
            J[:, c] = G * (self.q(self.curve(zp)) - q) / h
        return J


def grid_start(obj: Objective, lower: np.ndarray, upper: np.ndarray, on_progress) -> np.ndarray:
    """A start from a grid of coarse paths (tol ``GRID_TOL``, about half a fit path's cost), G
    at each by variable projection: J0 in {3, 10, 30} (or the fixed J0) times r0 at 0.2, 0.5
    and 0.85 of its range up to ``GRID_R0_MAX`` (or the fixed r0).  Returns the start z."""
    free = obj.path_free
    model = obj.model
    varga = model.material == "varga"

    def r0_top(J0):
        # largest r0 the core can follow for this J0 (model_domain's rules), and rho <= 1
        top = 1.0 / model.a_over_A
        if varga:
            top = min(top, math.sqrt(J0))
            if model.pressure == "constant":
                from membrane_cli.core.critical import pressure_maximum

                top = min(top, pressure_maximum(J0)[0])
        return top

    tried: list[tuple[float, float | None, float, float]] = []  # (cost, J0, r0, G)

    def score(J0, r0):
        cur = model(J0, r0, GRID_TOL)
        q = obj.q(cur)
        G = obj.G_of(q)
        cost = math.inf
        if cur.defined and math.isfinite(G) and G > 0:
            cost = float(np.sum((G * q - 1.0) ** 2))
        tried.append((cost, J0, r0, G))
        if on_progress:
            on_progress(f"start: J0 = {J0}, r0 = {r0:.5g}: sum of squares {cost:.4g}")
        return cost

    J0s = [obj.fixed["J0"]] if "J0" in obj.fixed else ([3.0, 10.0, 30.0] if varga else [None])
    for J0 in J0s:
        if "r0" in obj.fixed:
            r0s = [obj.fixed["r0"]]
        else:
            # an inflation beyond r0 = 2 (stretch 100%) is possible, but no place to start
            top = min(r0_top(J0 if varga else math.inf), GRID_R0_MAX)
            r0s = [1.0 + (top - 1.0) * f for f in (0.2, 0.5, 0.85)]
        for r0 in r0s:
            if J0 is None or model_domain(model.material, model.pressure, J0, r0,
                                          model.a_over_A * r0) == "":
                score(J0, r0)
    if "r0" in obj.fixed and "J0" in free:
        r0 = obj.fixed["r0"]
        for J0 in (1.5 * r0 * r0, 100.0):
            if not model_domain(model.material, model.pressure, J0, r0, model.a_over_A * r0):
                score(J0, r0)
    best = min(tried, key=lambda t: t[0]) if tried else (math.inf, None, None, None)
    cost, J0, r0, _ = best
    if not math.isfinite(cost):
        raise SolverError("no start point of the fit lets the model reach the data (every "
                        "trial is outside the model's domain or fails to solve)")
    vals = {"J0": J0, "r0": r0}
    z = np.zeros(len(free))
    for k, n in enumerate(free):
        z[k] = min(max(to_internal(n, vals[n]), lower[k] + 1e-9), upper[k] - 1e-9)
    return z


def search_bounds(path_free: Sequence[str], fixed: Mapping[str, float], a_over_A: float,
                  pressure: str) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of the free path parameters' fit variables (``J0_MAX``, ``R0_MIN_STRAIN``): the
    model's domain rho <= min(J0 - 1, 1) (2.232), r0^2 < J0, and under constant pressure r0
    below the inflation-pressure maximum, as far as the fixed parameters decide them."""
    lower, upper = [], []
    for n in path_free:
        if n == "J0":  # J0 - 1 >= rho = a r0 / A > a / A, and J0 > r0^2
            bottom = a_over_A
            if "r0" in fixed:
                bottom = max(a_over_A * fixed["r0"], fixed["r0"] ** 2 - 1.0) * (1 + 1e-6)
            # in c = 2 / (J0 - 1): J0 <= J0_MAX and J0 - 1 >= bottom
            lower.append(2.0 / (J0_MAX - 1.0)), upper.append(2.0 / bottom)
        else:  # r0: rho = a r0 / A <= min(J0 - 1, 1), r0^2 < J0, below the pressure maximum
            top = 1.0 / a_over_A
            if "J0" in fixed:
                J0f = fixed["J0"]
                top = min(top, math.sqrt(J0f), (J0f - 1.0) / a_over_A)
                if pressure == "constant":
                    from membrane_cli.core.critical import pressure_maximum

                    top = min(top, pressure_maximum(J0f)[0])
                top = 1.0 + (top - 1.0) * (1 - 1e-6)
            lower.append(math.log(R0_MIN_STRAIN)), upper.append(math.log(top - 1.0))
    return np.array(lower), np.array(upper)


@dataclass
class Search:
    """Where the search ended and what it cost."""

    z: np.ndarray  # fit variables of the free path parameters at the optimum, shape (k,)
    sol: Any  # least_squares' result (or its stand-in after a stall); None: nothing to search
    start_s: float  # wall time of the start (grid), s
    optimize_s: float  # wall time of the optimizer, s
    n_paths_start: int  # paths the start took


def minimise(obj: Objective, lower: np.ndarray, upper: np.ndarray,
             start: Mapping[str, float] | None, on_progress) -> Search:
    """Minimise the projected residual over the free path parameters, from ``start`` (the free
    parameters' values) or from :func:`grid_start`.  With J0 and r0 both fixed there is nothing
    to search (G is closed-form) and ``sol`` is None."""
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    path_free, model = obj.path_free, obj.model
    if not path_free:
        return Search(np.zeros(0), None, 0.0, time.perf_counter() - t0, 0)
    if start:
        z0 = np.array([to_internal(n, float(start[n])) for n in path_free])
    else:
        z0 = grid_start(obj, lower, upper, on_progress)
    n_paths_grid = model.n_paths
    if on_progress:
        on_progress("start: " + ", ".join(f"{n} = {from_internal(n, v):.6g}"
                                          for n, v in zip(path_free, z0)))
    z0 = np.minimum(np.maximum(z0, lower + 1e-9), upper - 1e-9)
    t_grid = time.perf_counter() - t0
    n_res = [0]

    def fun(zz):
        n_res[0] += 1
        return obj.residual(zz)

    try:
        sol = least_squares(fun, z0, jac=obj.jacobian, bounds=(lower, upper), method="trf",
                            x_scale=1.0, xtol=1e-8, ftol=FTOL, gtol=1e-8, max_nfev=MAX_NFEV)
    except _Stalled:
        sol = SimpleNamespace(
            x=obj.best[1], status=2, success=True, nfev=n_res[0], njev=None,
            message=f"no decrease of the cost in {STALL_TRIALS} trials closer to the best "
                    f"point than the forward-difference step: converged to its resolution")
    return Search(sol.x, sol, t_grid, time.perf_counter() - t0 - t_grid, n_paths_grid)
