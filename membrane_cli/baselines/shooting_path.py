"""The thesis's RK4 shooting baseline behind the core's interface (``method="shooting"``).

:func:`run_indentation_shooting` follows a case the way section 3.4 did: the tip height
h_d = 2 r0 (1 - d_bar) is prescribed and stepped down from the inflated sphere (3.28-3.31), each
state a Newton solve of :mod:`membrane_cli.baselines.shooting` (RK4 over two halves, ``n_div``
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
* First state at d_bar = min(2e-3, until) from :func:`~membrane_cli.baselines.shooting.first_contact_guess`,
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
  the membrane on the cylinder (``run_indentation(stop_at_shank=True)`` is the like-for-like
  run).  A sign change between two states is located by the secant method on d_bar with the
  Illinois safeguard (regula falsi that keeps the bracket), every trial a shooting solve started
  from the linear interpolation of the bracketing states, until |g| <= 1e-12 or the bracket is
  below 1e-13.  Energy failure ends the run only with ``stop_on_energy`` (corrected formula),
  as in the core.

Profiles at ``profiles_at`` are drawn by the DOP853 integration of
:mod:`membrane_cli.baselines.dop853` from the baseline's converged unknowns (the RK4 loops store
nothing); they agree with the RK4 state to its discretisation error.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Sequence

import numpy as np

from membrane_cli.core import events as ev
from membrane_cli.core import results as R
from membrane_cli.core.continuation import at_sphere
from membrane_cli.core.materials import Material
from membrane_cli.core.results import ALL_COLUMNS, Event, IndentResult, PathRecord, Stop
from membrane_cli.core.sphere import penetration_energies, sphere_row
from membrane_cli.errors import SolverError

from .shooting import (
    PI,
    Scene,
    ShootingState,
    contact_pressure_cap,
    first_contact_guess,
    newton_solve,
    pressure_mode,
    state_from,
)

#: exceptions of one shooting solve that mean "no state here" (everything else is a bug)
_NO_STATE = (SolverError, FloatingPointError, ZeroDivisionError, OverflowError, np.linalg.LinAlgError)

#: the baseline measures J at the pole only (the RK4 loops keep no profile)
_STOP_TEXT = {**ev.STOP_TEXT,
              R.LOCAL_FAILURE: "J = lam0^2 at the pole reached J0: local loss of convexity (2.96)"}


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
        self.pressure = pressure_mode(pressure)
        self.n_div, self.tol, self.max_iter = int(n_div), tol, max_iter
        self.p0 = float(material.inflation_pressure(r0))
        self.E_p, self.E_p_thesis = penetration_energies(material, rho)
        self.n_solves = 0
        self.n_failed = 0
        self.solve_time = 0.0

    # --- solves ---------------------------------------------------------------------------
    def solve(self, d_bar: float, x0, jac0=None) -> _Node:
        """Shooting state at ``d_bar`` from unknowns x0 (raises one of ``_NO_STATE``)."""
        scene = Scene(self.material, self.r0, self.rho, float(d_bar), self.pressure == "volume")
        t0 = time.perf_counter()
        try:
            x, R, ex, n_iter, J = newton_solve(scene, np.asarray(x0, float), self.n_div, self.tol,
                                         self.max_iter, jac0)
        except _NO_STATE:
            self.n_failed += 1
            raise
        finally:
            self.n_solves += 1
            dt = time.perf_counter() - t0
            self.solve_time += dt
        st = state_from(scene, self.pressure, x, R, ex, n_iter, J, "rk4", self.n_div)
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
        """Exact row of the inflated sphere, without the profile diagnostics (NaN here)."""
        return sphere_row(self.material, self.r0, self.E_p, self.E_p_thesis, with_profile=False)

    def sphere_start(self, rec: PathRecord, stop_on_energy: bool | str) -> Stop | None:
        """d = 0: the inflated sphere's row, its events and its stop, as the collocation path
        has them (:func:`~membrane_cli.core.continuation.at_sphere`): a constant-pressure
        sphere past the inflation-pressure maximum is ``unstable_sphere`` here too, where the
        shooting path went on along the unstable branch (J0 12, rho 0.6, r0 2: a local failure
        at d/(2 r0) 0.3726)."""
        return at_sphere(self, rec, stop_on_energy)

    def result(self, rec: PathRecord, stop: Stop, params: dict) -> IndentResult:
        """The run's :class:`IndentResult`, with this case's E_p, p0 and solve counts."""
        return rec.result(stop, params=params, E_p=self.E_p, E_p_thesis=self.E_p_thesis,
                          p0=self.p0, timings=dict(solve_s=self.solve_time,
                                                   n_solves=self.n_solves,
                                                   n_failed_solves=self.n_failed))

    # --- events (> 0 before, <= 0 at and after) -----------------------------------------
    def event_functions(self, row: dict) -> dict[str, float]:
        g = ev.failure_functions(row, self.material)
        g[R.SHANK_CONTACT] = ev.shank_function(row)
        return g


def _interp_x(a: _Node, b: _Node, d: float) -> np.ndarray:
    """Unknowns at d by linear inter-/extrapolation of the states a and b (the thesis's predictor)."""
    xa, xb = a.state.x, b.state.x
    if b.d_bar == a.d_bar:
        return xb.copy()
    return xb + (d - b.d_bar) / (b.d_bar - a.d_bar) * (xb - xa)


def _locate(B: _Baseline, a: _Node, b: _Node, key: str, ga: float, gb: float, *,
            ftol: float = 1e-12, maxiter: int = 40) -> _Node:
    """Zero of event function ``key`` between states a and b: regula falsi with the Illinois
    safeguard on d_bar (:func:`membrane_cli.core.events.illinois`), each trial a shooting solve
    from the unknowns interpolated between the nearest solved states on either side."""
    nodes = {a.d_bar: a, b.d_bar: b}

    def g(d: float) -> float:
        below = max((n for n in nodes.values() if n.d_bar <= d), key=lambda n: n.d_bar, default=a)
        above = min((n for n in nodes.values() if n.d_bar >= d), key=lambda n: n.d_bar, default=b)
        near = below if d - below.d_bar < above.d_bar - d else above
        node = B.solve(d, _interp_x(below, above, d), near.state.jac)
        nodes[d] = node
        return B.event_functions(node.row)[key]

    if gb == 0.0:
        return b
    d = ev.illinois(g, a.d_bar, ga, b.d_bar, gb, xtol=1e-13, ftol=ftol, maxiter=maxiter)
    return nodes.get(d, b)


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
    B = _Baseline(material, r0, rho, pressure, n_div, tol, max_iter)
    profiles_req = sorted({float(v) for v in profiles_at})
    rec = PathRecord(on_state, profiles_req)
    profiles, emit = rec.profiles, rec.emit
    params = dict(J0=material.J_limit, rho=rho, r0=r0, pressure=pressure,
                  material=material.name, method="shooting", n_div=int(n_div), tol=tol)
    if material.stretch_limit is not None:
        params["stretch_limit"] = material.stretch_limit

    def result(stop: Stop) -> IndentResult:
        return B.result(rec, stop, params)

    stop0 = B.sphere_start(rec, stop_on_energy)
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
            return Stop(R.END_REACHED, node.d_bar, ev.STOP_TEXT[R.END_REACHED], row)
        emit(row)
        return None

    d0 = min(d_first, end, *(pending[:1] or [d_first]))
    try:
        cur = B.first(d0)
    except _NO_STATE as exc:
        return result(Stop("solver_failure", 0.0, f"first contact at d/(2 r0) = {d0:.6g}: {exc}"))
    g_cur = B.event_functions(cur.row)
    crossed = [k for k, v in g_cur.items() if v <= 0.0 and k not in rec.recorded_energy]
    if crossed:  # between the sphere and the first state: recorded at the first state
        stop = _record(B, None, cur, crossed, g_cur, g_cur, rec, stop_on_energy)
        if stop is not None:
            return result(stop)
    stop = land(cur)
    if stop is not None:
        return result(stop)

    return result(_walk(B, rec, cur, g_cur, land, pending, end=end, step=step,
                        max_halvings=max_halvings, max_steps=max_steps,
                        stop_on_energy=stop_on_energy))


def _walk(B: _Baseline, rec: PathRecord, cur: _Node, g_cur: dict, land, pending: list, *,
          end: float, step: float, max_halvings: int, max_steps: int,
          stop_on_energy: bool | str) -> Stop:
    """Continuation in d from the first state ``cur`` to the terminal stop: steps doubling up
    to ``step``, halved on a failed solve, landing on the ``pending`` displacements and ``end``;
    ``land(node)`` records each accepted state."""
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
                return Stop(
                    R.SOLVER_FAILURE, cur.d_bar,
                    f"continuation stopped at d/(2 r0) = {cur.d_bar:.6g}: no state at "
                    f"d/(2 r0) = {target:.6g} after {max_halvings} step halvings ({exc}); near "
                    "local failure lam0 rises almost vertically in d (Fig. 4.6)", dict(cur.row))
            dd *= 0.5
            continue
        halvings = 0
        g_new = B.event_functions(new.row)
        crossed = [k for k, v in g_new.items()
                   if v <= 0.0 < g_cur.get(k, 1.0) and k not in rec.recorded_energy]
        if crossed:
            try:
                stop = _record(B, cur, new, crossed, g_cur, g_new, rec, stop_on_energy)
            except _NO_STATE as exc:
                return Stop(R.SOLVER_FAILURE, cur.d_bar,
                            f"locating {', '.join(crossed)} after d/(2 r0) = "
                            f"{cur.d_bar:.6g}: {exc}", dict(cur.row))
            if stop is not None:
                return stop
        stop = land(new)
        if stop is not None:
            return stop
        prev, cur, g_cur = cur, new, g_new
        dd = min(step, 2.0 * dd)
    return Stop(R.SOLVER_FAILURE, cur.d_bar, f"step limit {max_steps} reached", dict(cur.row))


def _record(B: _Baseline, a: _Node | None, b: _Node, crossed, g_a, g_b, rec: PathRecord,
            stop_on_energy: bool | str) -> Stop | None:
    """Locate the events crossed between a and b, emit their rows in path order, and return
    the terminal :class:`Stop` if one of them ends the run (the core's rule:
    :func:`membrane_cli.core.events.is_terminal`; shank contact always ends the baseline)."""
    located = []
    end = b
    for key in ev.crossing_order(crossed, g_a, g_b):
        if a is None:
            node = b
        else:
            if end is not b and B.event_functions(end.row)[key] > 0.0:
                continue  # crosses only after the terminal event already located
            node = _locate(B, a, end, key, g_a[key], B.event_functions(end.row)[key])
        located.append((key, node))
        if ev.is_terminal(key, stop_on_energy) and a is not None:
            end = node
    located.sort(key=lambda t: t[1].d_bar)
    for key, node in located:
        kind, _, formula = key.partition(":")
        formula = formula or None
        if kind == R.ENERGY_FAILURE:
            rec.recorded_energy.add(key)
        terminal = ev.is_terminal(key, stop_on_energy)
        row = dict(node.row)
        row["event"] = kind if formula is None else f"{kind}:{formula}"
        rec.events.append(Event(kind, node.d_bar, formula, terminal, False, row))
        rec.emit(row)
        if terminal:
            text = (ev.stop_text(kind, B.material) if kind == R.STRETCH_LIMIT
                    else _STOP_TEXT.get(kind, kind))
            return Stop(kind, node.d_bar, text, row)
    return None


def shooting_profile(material: Material, state: ShootingState, n: int = 200) -> dict:
    """Profile columns (tables.PROFILE_COLUMNS) of a baseline state, drawn by DOP853 from its
    unknowns (:func:`membrane_cli.baselines.dop853.ivp_profile`)."""
    from .dop853 import ivp_profile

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
