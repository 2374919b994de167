"""The thesis's RK4 shooting baseline behind the core's interface (``method="shooting"``).

:func:`run_indentation_shooting` follows a case the way section 3.4 did: the tip height
h_d = 2 r0 (1 - d_bar) is prescribed and stepped down from the inflated sphere (3.28-3.31), each
state a Newton solve of :mod:`membrane_cli.core.shooting` (RK4 over two halves, ``n_div``
divisions each, finite-difference Jacobian).  It returns the same :class:`IndentResult` as the
collocation core so that tables, figures and the benchmark treat both alike.

What the baseline measures (the rest of :data:`~membrane_cli.core.results.ALL_COLUMNS` is NaN)
------------------------------------------------------------------------------------------------
The shooting unknowns (phi_c1, phi_c2, lam0, lampi, p) and its integrals (V, E by the
trapezoidal rule, F = p pi u(phi_c2)^2), the cap-edge angle tau_c1, and what follows from them:
areas, scaled outputs, E / E_p under both formulas, volume error, and the matching residual max
|R_i| in ``bc_residual``.  The dilation is taken at the pole, J_max = lam0^2 (``phi_J_max_bar`` =
0): that is where the maximum sits near local failure, but early on it lies elsewhere and the
pole value is a lower bound (J0 = 15, rho = 0.5: the core's max J/J0 is 0.005-0.007 larger at
d_bar = 0.05-0.1), so the local-failure event is right and the column is not.  The RK4 loops
keep no profile, so min tension, contact pressure, clearance, first-integral spread and collocation
residual are NaN, and wrinkling, contact loss and bottoming out are not detected.
``mesh_nodes`` is the number of RK4 steps over both halves (2 n_div); ``continuation`` is
``"shooting"`` (the inflated-sphere row is ``"exact"``, as in the core).

Path and events
---------------
* First state at d_bar = min(2e-3, until) from :func:`~membrane_cli.core.shooting.first_contact_guess`,
  then steps in d_bar: doubling from the first state up to ``step`` (0.01), each predicted by
  linear extrapolation of x from the last two states with the last Jacobian passed on.  A failed
  Newton solve halves the step (at most ``max_halvings`` times in a row), as the thesis reduced
  the displacement step near failure; a successful one lets it double back towards ``step``.
  When the halvings run out the case stops with ``solver_failure`` and Newton's message: near
  local failure lam0 rises almost vertically in d (Fig. 4.6) and a d-controlled path may not
  reach J0 at all.
* ``until`` and ``profiles_at`` are displacements, the prescribed variable, so the path lands on
  them exactly.
* Events with a continuous event function g (> 0 before, <= 0 after): local failure
  g = 1 - lam0^2 / J0; energy failure g = 1 - E / E_p for the corrected and the printed E_p
  (:func:`~membrane_cli.core.penetration.penetration_energy`); shank contact g = tau_c1 + pi/2
  (the cap is a hemisphere: past its equator the cylinder would touch).  Shank contact is
  terminal here: the baseline is the thesis's three-region model, whereas the core goes on with
  the membrane on the cylinder (``run_indentation(stop_at_shank=True)`` is the like-for-like run).  A sign change between two states is located by the secant method on d_bar with the
  Illinois safeguard (regula falsi that keeps the bracket), every trial a shooting solve started
  from the linear interpolation of the bracketing states, until |g| <= 1e-12 or the bracket is
  below 1e-13.  Energy failure ends the run only with ``stop_on_energy`` (corrected formula),
  as in the core.

Profiles at ``profiles_at`` are drawn by the DOP853 integration of :mod:`ivp_check` from the
baseline's converged unknowns (the RK4 loops store nothing); they agree with the RK4 state to its
discretisation error.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Sequence

import numpy as np

from ..errors import SolverError
from . import penetration
from .materials import Material
from .results import ALL_COLUMNS, Event, IndentResult, Stop
from .continuation import sphere_events
from .shooting import (
    PI,
    ShootingState,
    _pressure_mode,
    _Scene,
    _solve,
    _state_from,
    contact_pressure_cap,
    first_contact_guess,
)

#: exceptions of one shooting solve that mean "no state here" (everything else is a bug)
_NO_STATE = (SolverError, FloatingPointError, ZeroDivisionError, OverflowError, np.linalg.LinAlgError)

_STOP_TEXT = {
    "local_failure": "J = lam0^2 at the pole reached J0: local loss of convexity (2.96)",
    "energy_failure": "stored energy reached the penetration energy",
    "shank_contact": "the contact edge reached the cap's equator: the cylinder would touch",
}


class _Node:
    """A converged shooting state with its row (the path's unit)."""

    __slots__ = ("state", "row", "d_bar")

    def __init__(self, state: ShootingState, row: dict):
        self.state, self.row, self.d_bar = state, row, state.d_bar


class _Baseline:
    """One case: solves, rows and event functions."""

    def __init__(self, material: Material, r0: float, rho: float, pressure: str, n_div: int,
                 tol: float, max_iter: int):
        self.material, self.r0, self.rho = material, float(r0), float(rho)
        self.pressure = _pressure_mode(pressure)
        self.n_div, self.tol, self.max_iter = int(n_div), tol, max_iter
        self.p0 = float(material.inflation_pressure(r0))
        J0 = material.J_limit
        if J0 is not None:
            self.E_p = float(penetration.penetration_energy(J0, rho, formula="corrected"))
            self.E_p_thesis = float(penetration.penetration_energy(J0, rho, formula="thesis"))
        else:
            self.E_p = self.E_p_thesis = None
        self.n_solves = 0
        self.n_failed = 0
        self.solve_time = 0.0

    # --- solves ---------------------------------------------------------------------------
    def solve(self, d_bar: float, x0, jac0=None) -> _Node:
        """Shooting state at ``d_bar`` from unknowns x0 (raises one of ``_NO_STATE``)."""
        scene = _Scene(self.material, self.r0, self.rho, float(d_bar), self.pressure == "volume")
        t0 = time.perf_counter()
        try:
            x, R, ex, n_iter, J = _solve(scene, np.asarray(x0, float), self.n_div, self.tol,
                                         self.max_iter, jac0)
        except _NO_STATE:
            self.n_failed += 1
            raise
        finally:
            self.n_solves += 1
            dt = time.perf_counter() - t0
            self.solve_time += dt
        st = _state_from(scene, self.pressure, x, R, ex, n_iter, J, "rk4", self.n_div)
        return _Node(st, self.row(st, ex, dt))

    def first(self, d_bar: float) -> _Node:
        x0 = first_contact_guess(self.material, r0=self.r0, rho=self.rho, d_bar=d_bar,
                                 pressure=self.pressure)
        return self.solve(d_bar, x0)

    # --- rows -----------------------------------------------------------------------------
    def row(self, st: ShootingState, ex: dict, solve_time: float) -> dict:
        nan = math.nan
        r0, J0 = self.r0, self.material.J_limit
        a, b = st.phi_c1, st.phi_c2
        V_ratio = st.V / st.V0
        row = {k: nan for k in ALL_COLUMNS}
        row.update(
            d_bar=st.d_bar, phi_c1_bar=a / PI, phi_c2_bar=b / PI,
            area_c1_pct=100.0 * (1.0 - math.cos(a)) / 2.0,
            area_c2_pct=100.0 * (1.0 + math.cos(b)) / 2.0,
            lambda_0_bar=st.lam0 / r0, lambda_pi_bar=st.lampi / r0, p_bar=st.p / st.p0,
            F_bar=st.F / r0, u_c2_over_rho=st.u_c2 / self.rho, E_over_AG=st.E,
            E_over_Ep=st.E / self.E_p if self.E_p else nan,
            E_over_Ep_thesis=st.E / self.E_p_thesis if self.E_p_thesis else nan,
            J_max_over_J0=st.lam0**2 / J0 if J0 else nan, phi_J_max_bar=0.0,
            V_over_V0=V_ratio, lambda_0=st.lam0, lambda_pi=st.lampi, p=st.p, h_d=st.h_d,
            tau_c1=float(ex["tau_c1"]),
            volume_error=abs(V_ratio - 1.0) if self.pressure == "volume" else 0.0,
            bc_residual=st.residual_norm, mesh_nodes=2 * self.n_div, solve_time_s=solve_time,
            continuation="shooting", event="",
        )
        return row

    def sphere_row(self) -> dict:
        """Exact row of the inflated sphere (d = 0): lam = mu = r0, p = p0 (3.28-3.31)."""
        mat, r0 = self.material, self.r0
        E = float(mat.w(r0, r0))
        J0 = mat.J_limit
        row = {k: math.nan for k in ALL_COLUMNS}
        row.update(
            d_bar=0.0, phi_c1_bar=0.0, phi_c2_bar=1.0, area_c1_pct=0.0, area_c2_pct=0.0,
            lambda_0_bar=1.0, lambda_pi_bar=1.0, p_bar=1.0, F_bar=0.0, u_c2_over_rho=0.0,
            E_over_AG=E,
            E_over_Ep=E / self.E_p if self.E_p else (math.inf if self.E_p == 0.0 else math.nan),
            E_over_Ep_thesis=E / self.E_p_thesis if self.E_p_thesis else math.nan,
            J_max_over_J0=r0**2 / J0 if J0 else math.nan, phi_J_max_bar=0.0, V_over_V0=1.0,
            lambda_0=r0, lambda_pi=r0, p=self.p0, h_d=2.0 * r0, tau_c1=0.0, volume_error=0.0,
            bc_residual=0.0, mesh_nodes=0, solve_time_s=0.0, continuation="exact", event="",
        )
        return row

    # --- events (> 0 before, <= 0 at and after) -----------------------------------------
    def event_functions(self, row: dict) -> dict[str, float]:
        g = {}
        if self.material.J_limit is not None:
            g["local_failure"] = 1.0 - row["J_max_over_J0"]
            g["energy_failure:corrected"] = 1.0 - row["E_over_Ep"]
            g["energy_failure:thesis"] = 1.0 - row["E_over_Ep_thesis"]
        g["shank_contact"] = row["tau_c1"] + PI / 2.0
        return g


def _interp_x(a: _Node, b: _Node, d: float) -> np.ndarray:
    """Unknowns at d by linear inter-/extrapolation of the states a and b (the thesis's predictor)."""
    xa, xb = a.state.x, b.state.x
    if b.d_bar == a.d_bar:
        return xb.copy()
    return xb + (d - b.d_bar) / (b.d_bar - a.d_bar) * (xb - xa)


def _locate(B: _Baseline, a: _Node, b: _Node, key: str, ga: float, gb: float, *,
            ftol: float = 1e-12, maxiter: int = 40) -> _Node:
    """Zero of event function ``key`` between states a and b: secant on d_bar with the Illinois
    safeguard, each trial a shooting solve from the interpolated bracket."""
    lo, hi = (a, ga), (b, gb)  # g(lo) > 0 >= g(hi)
    best = b
    side = 0
    for _ in range(maxiter):
        (na, fa), (nb, fb) = lo, hi
        if fb == 0.0 or abs(nb.d_bar - na.d_bar) <= 1e-13:
            return nb
        d = nb.d_bar - fb * (nb.d_bar - na.d_bar) / (fb - fa)
        if not (min(na.d_bar, nb.d_bar) < d < max(na.d_bar, nb.d_bar)):
            d = 0.5 * (na.d_bar + nb.d_bar)
        near = na if abs(d - na.d_bar) < abs(d - nb.d_bar) else nb
        node = B.solve(d, _interp_x(na, nb, d), near.state.jac)
        g = B.event_functions(node.row)[key]
        best = node
        if abs(g) <= ftol:
            return node
        if g > 0.0:
            lo = (node, g)
            if side == 1:  # the same end moved twice: halve the other one's value (Illinois)
                hi = (hi[0], 0.5 * hi[1])
            side = 1
        else:
            hi = (node, g)
            if side == -1:
                lo = (lo[0], 0.5 * lo[1])
            side = -1
    return best


def run_indentation_shooting(material: Material, *, r0: float, rho: float,
                             pressure: str = "volume", until: float | None = None,
                             stop_on_energy: bool = False, profiles_at: Sequence[float] = (),
                             on_state: Callable[[dict], None] | None = None, n_div: int = 5000,
                             step: float = 0.01, tol: float = 1e-10, max_halvings: int = 8,
                             d_first: float = 2e-3, max_iter: int = 50,
                             max_steps: int = 5000) -> IndentResult:
    """Indent one case with the thesis's RK4 multiple shooting (section 3.4), continuation in d.

    Parameters are those of :func:`membrane_cli.core.continuation.run_indentation`, plus
    ``n_div`` (RK4 divisions per half, 5000 in the thesis), ``step`` (nominal d_bar step),
    ``tol`` (Newton: max |R_i|), ``max_halvings`` (consecutive step halvings before
    ``solver_failure``), ``d_first`` (d_bar of the first state) and ``max_iter`` (Newton).
    """
    t_start = time.perf_counter()
    B = _Baseline(material, r0, rho, pressure, n_div, tol, max_iter)
    profiles_req = sorted({float(v) for v in profiles_at})
    rows: list[dict] = []
    events: list[Event] = []
    profiles: dict[float, dict] = {}
    warnings: list[str] = []
    recorded_energy: set[str] = set()

    def emit(row: dict):
        rows.append(row)
        if on_state is not None:
            on_state(row)

    def result(stop: Stop) -> IndentResult:
        for dp in profiles_req:
            if dp not in profiles:
                warnings.append(f"--profiles-at {dp:g} lies beyond the end of the run "
                                f"(stop '{stop.reason}' at d/(2 r0) = {stop.d_bar:.6g}); no profile")
        return IndentResult(
            params=dict(J0=material.J_limit, rho=rho, r0=r0, pressure=pressure,
                        material=material.name, method="shooting", n_div=int(n_div), tol=tol),
            rows=rows, events=events, stop=stop, profiles=profiles, E_p=B.E_p,
            E_p_thesis=B.E_p_thesis, p0=B.p0, warnings=warnings,
            timings=dict(total_s=time.perf_counter() - t_start, solve_s=B.solve_time,
                         n_solves=B.n_solves, n_failed_solves=B.n_failed, n_rows=len(rows)),
        )

    # --- d = 0: the inflated sphere and the events it already meets ------------------------
    row0 = B.sphere_row()
    stop0 = sphere_events(row0, B.event_functions(row0), stop_on_energy, events, recorded_energy)
    emit(row0)
    if stop0 is not None:
        return result(stop0)

    # --- the path ---------------------------------------------------------------------------
    end = 1.0 if until is None else float(until)
    pending = [d for d in profiles_req if d < end]  # displacements to land on, ascending

    def land(node: _Node) -> Stop | None:
        """Record the row of a converged path state (profile / end)."""
        row = dict(node.row)
        if pending and abs(node.d_bar - pending[0]) <= 1e-15:
            profiles[pending.pop(0)] = shooting_profile(material, node.state)
            row["event"] = "profile"
        if until is not None and node.d_bar >= end:
            row["event"] = "end_reached"
            emit(row)
            return Stop("end_reached", node.d_bar, "requested end displacement", row)
        emit(row)
        return None

    d0 = min(d_first, end, *(pending[:1] or [d_first]))
    try:
        cur = B.first(d0)
    except _NO_STATE as exc:
        return result(Stop("solver_failure", 0.0, f"first contact at d/(2 r0) = {d0:.6g}: {exc}"))
    g_cur = B.event_functions(cur.row)
    crossed = [k for k, v in g_cur.items() if v <= 0.0 and k not in recorded_energy]
    if crossed:  # between the sphere and the first state: recorded at the first state
        stop = _record(B, None, cur, crossed, g_cur, g_cur, events, recorded_energy,
                       stop_on_energy, emit)
        if stop is not None:
            return result(stop)
    stop = land(cur)
    if stop is not None:
        return result(stop)

    prev: _Node | None = None
    dd = min(step, cur.d_bar)
    halvings = 0
    for _ in range(max_steps):
        target = cur.d_bar + dd
        if pending and target >= pending[0]:
            target = pending[0]
        if target >= end:
            target = end
        if target >= 1.0:
            target = 0.5 * (cur.d_bar + 1.0)
        x0 = cur.state.x if prev is None else _interp_x(prev, cur, target)
        try:
            new = B.solve(target, x0, cur.state.jac)
        except _NO_STATE as exc:
            halvings += 1
            if halvings > max_halvings:
                return result(Stop(
                    "solver_failure", cur.d_bar,
                    f"continuation stopped at d/(2 r0) = {cur.d_bar:.6g}: no state at "
                    f"d/(2 r0) = {target:.6g} after {max_halvings} step halvings ({exc}); near "
                    "local failure lam0 rises almost vertically in d (Fig. 4.6)", dict(cur.row)))
            dd *= 0.5
            continue
        halvings = 0
        g_new = B.event_functions(new.row)
        crossed = [k for k, v in g_new.items()
                   if v <= 0.0 < g_cur.get(k, 1.0) and k not in recorded_energy]
        if crossed:
            try:
                stop = _record(B, cur, new, crossed, g_cur, g_new, events, recorded_energy,
                               stop_on_energy, emit)
            except _NO_STATE as exc:
                return result(Stop("solver_failure", cur.d_bar,
                                   f"locating {', '.join(crossed)} after d/(2 r0) = "
                                   f"{cur.d_bar:.6g}: {exc}", dict(cur.row)))
            if stop is not None:
                return result(stop)
        stop = land(new)
        if stop is not None:
            return result(stop)
        prev, cur, g_cur = cur, new, g_new
        dd = min(step, 2.0 * dd)
    return result(Stop("solver_failure", cur.d_bar, f"step limit {max_steps} reached",
                       dict(cur.row)))


def _record(B: _Baseline, a: _Node | None, b: _Node, crossed, g_a, g_b, events, recorded_energy,
            stop_on_energy: bool, emit) -> Stop | None:
    """Locate the events crossed between a and b, emit their rows in path order, and return
    the terminal :class:`Stop` if one of them ends the run."""

    def estimate(key):
        ga, gb = g_a.get(key, 1.0), g_b[key]
        return ga / (ga - gb) if ga != gb else 1.0

    located = []
    end = b
    for key in sorted(crossed, key=estimate):
        if a is None:
            node = b
        else:
            if end is not b and B.event_functions(end.row)[key] > 0.0:
                continue  # crosses only after the terminal event already located
            node = _locate(B, a, end, key, g_a[key], B.event_functions(end.row)[key])
        located.append((key, node))
        if _is_terminal(key, stop_on_energy) and a is not None:
            end = node
    located.sort(key=lambda t: t[1].d_bar)
    for key, node in located:
        kind, _, formula = key.partition(":")
        formula = formula or None
        if kind == "energy_failure":
            recorded_energy.add(key)
        terminal = _is_terminal(key, stop_on_energy)
        row = dict(node.row)
        row["event"] = kind if formula is None else f"{kind}:{formula}"
        events.append(Event(kind, node.d_bar, formula, terminal, False, row))
        emit(row)
        if terminal:
            return Stop(kind, node.d_bar, _STOP_TEXT.get(kind, kind), row)
    return None


def _is_terminal(key: str, stop_on_energy: bool) -> bool:
    kind, _, sub = key.partition(":")
    if kind == "energy_failure":
        return stop_on_energy and sub == "corrected"
    return True  # local failure, shank contact


def shooting_profile(material: Material, state: ShootingState, n: int = 200) -> dict:
    """Profile columns (tables.PROFILE_COLUMNS) of a baseline state, drawn by DOP853 from its
    unknowns (:func:`membrane_cli.core.ivp_check.ivp_profile`)."""
    from .ivp_check import ivp_profile

    prof = ivp_profile(material, state, n=n)
    lam, mu, tau, phi, reg = prof["lam"], prof["mu"], prof["tau"], prof["phi"], prof["region"]
    w_l, w_m = material.tensions(lam, mu)
    p_c = np.where(reg == 3, state.p, 0.0)
    cap = reg == 1
    if np.any(cap):
        p_c[cap] = contact_pressure_cap(material, lam[cap], mu[cap], tau[cap], phi[cap], state.p,
                                        state.rho)
    return {"phi": phi, "u": prof["u"], "h": prof["h"], "lam": lam, "mu": mu, "J": lam * mu,
            "T1": w_l / mu, "T2": w_m / lam, "p_c": p_c, "region": reg}
