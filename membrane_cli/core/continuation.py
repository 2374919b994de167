"""Continuation from the inflated sphere to a located stop.

The path is followed with a *local parametrisation*: each step prescribes whichever of the
indenter displacement d and the pole stretch lam(0) changes faster along the path (scaled as
d / (2 r0) and lam(0) / r0).  Near local failure lam(0) rises almost vertically against d and the
path may fold back in d (thesis Figs. 4.6, 4.12); there lam(0) is prescribed and the tip height
becomes an unknown parameter, so the run reaches the failure itself.

Each step has a secant predictor (the last two states extrapolated in arclength on the newer
mesh) and a step size set from the predictor error.  After each converged state every event
function is evaluated; an event whose function changes sign within a step is located by Brent's
method on the step's control parameter, each trial a BVP solve, so events are exact states and
not "the last step before".
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from . import penetration
from .bvp import COARSE_TOL, SolveFailure, State, measure, profile, pruned_mesh, solve_state
from .materials import Material
from .model import H2, LAM1, LAM2, LAM3, MU1, MU2, MU3, N_STATES, PI, TAU1, TAU2, V2, Problem, free_map
from .results import ALL_COLUMNS, Event, IndentResult, Stop

#: event kinds that end a run (energy failure only when asked)
#: longest continuation step, in the arclength of (d/(2 r0), lam(0)/r0)
MAX_STEP = 0.05
#: overlap beyond which the free membrane counts as touching indenter or support (R = 1)
GAP_SLACK = 1e-5
TERMINAL = ("local_failure", "wrinkling", "contact_loss", "shank_contact", "bottomed_out")


@dataclass
class _Point:
    """A converged state on the path with its row and path coordinates."""

    state: State
    row: dict
    d_bar: float
    l_bar: float  # lam(0) / r0


class _Path:
    def __init__(self, material: Material, r0: float, rho: float, pressure: str, tol: float,
                 max_nodes: int):
        self.material, self.r0, self.rho, self.pressure = material, r0, rho, pressure
        self.tol, self.max_nodes = tol, max_nodes
        self.p0 = float(material.inflation_pressure(r0))
        J0 = material.J_limit
        if J0 is not None:
            self.E_p = float(penetration.penetration_energy(J0, rho, formula="corrected"))
            self.E_p_thesis = float(penetration.penetration_energy(J0, rho, formula="thesis"))
        else:
            self.E_p = self.E_p_thesis = None
        self.n_solves = 0
        self.solve_time = 0.0
        self.shank = False  # four-region model once the contact has reached the shank

    # --- problems and solves ------------------------------------------------------------------
    def problem(self, control: str, value: float) -> Problem:
        r0 = self.r0
        kw = dict(material=self.material, r0=r0, rho=self.rho, pressure=self.pressure,
                  control=control, p_fixed=self.p0, shank=self.shank)
        if control == "d":
            kw["h_d"] = 2.0 * r0 * (1.0 - value)
        else:
            kw["lam0"] = value * r0
        return Problem(**kw)

    def solve(self, control: str, value: float, x, y, params, tol: float | None = None,
              cold: bool = False) -> _Point:
        """Solve at ``control = value`` from guess mesh x, states y, full params
        (phi_c1, phi_c2, p, h_d, phi_s).

        ``cold``: the guess is rough (first contact, model switch): solve in two passes.  A
        warm start from the predictor goes straight to the tolerance; if that fails it is
        retried in two passes before the step is given up.
        """
        pr = self.problem(control, value)
        params = _convert_params(params, pr)
        t0 = time.perf_counter()
        tol = self.tol if tol is None else tol
        try:
            try:
                st = solve_state(pr, x, y, params, tol=tol, max_nodes=self.max_nodes,
                                 two_pass=cold)
            except SolveFailure:
                if cold or tol >= COARSE_TOL:
                    raise
                st = solve_state(pr, x, y, params, tol=tol, max_nodes=self.max_nodes,
                                 two_pass=True)
        finally:
            self.n_solves += 1
            self.solve_time += time.perf_counter() - t0
        # a prescribed displacement is reported exactly as asked (not via 1 - h_d / (2 r0),
        # which rounds 0.1 to 0.09999999999999998 and would miss an exact --until)
        d_bar = float(value) if control == "d" else 1.0 - st.h_d / (2.0 * self.r0)
        row = measure(st, E_p=self.E_p, E_p_thesis=self.E_p_thesis, p0=self.p0, d_bar=d_bar)
        return _Point(st, row, d_bar, st.lam0 / self.r0)

    # --- the inflated sphere --------------------------------------------------------------
    def sphere_row(self) -> dict:
        """Exact row of the inflated sphere (d = 0): lam = mu = r0, p = p0 (3.28-3.31)."""
        mat, r0 = self.material, self.r0
        E = float(mat.w(r0, r0))
        w_l, w_m = mat.tensions(r0, r0)
        J0 = mat.J_limit
        row = {k: 0.0 for k in ALL_COLUMNS}
        row.update(
            d_bar=0.0, phi_c1_bar=0.0, phi_c2_bar=1.0, area_c1_pct=0.0, area_c2_pct=0.0,
            lambda_0_bar=1.0, lambda_pi_bar=1.0, p_bar=1.0, F_bar=0.0,
            u_c2_over_rho=0.0, E_over_AG=E,
            E_over_Ep=E / self.E_p if self.E_p else (math.inf if self.E_p == 0.0 else math.nan),
            E_over_Ep_thesis=E / self.E_p_thesis if self.E_p_thesis else math.nan,
            J_max_over_J0=r0**2 / J0 if J0 else math.nan, phi_J_max_bar=0.0, V_over_V0=1.0,
            lambda_0=r0, lambda_pi=r0, p=self.p0, h_d=2.0 * r0, tau_c1=0.0, phi_s_bar=math.nan,
            min_tension=float(min(w_l, w_m)), min_contact_pressure=self.p0,
            min_gap=0.0, first_integral_spread=0.0, volume_error=0.0, bc_residual=0.0,
            rms_residual=0.0, mesh_nodes=0, solve_time_s=0.0, continuation="exact", event="",
        )
        return row

    def first_contact(self, d_bar: float) -> _Point:
        """First state after contact, from the sphere.

        The contact edges open like sqrt(d) with the logarithm of a point-loaded membrane,
        pi - phi_c2 = sqrt(2 d_bar / (k ln(C / d_bar))), phi_c1 = (pi - phi_c2) sqrt(rho / (rho + r0)),
        k = 1.15, C = 2.2 r0^2 (fitted to converged states; see ``shooting.first_contact_guess``).
        A plain sqrt(d) guess puts the edge of a small indenter's contact beyond its equator.
        """
        r0, rho = self.r0, self.rho
        d = 2.0 * r0 * d_bar
        psi = math.sqrt(2.0 * d_bar / max(1.15 * math.log(2.2 * r0**2 / d_bar), 1.0))
        b = PI - psi
        a = psi * math.sqrt(rho / (rho + r0))
        h_d = 2.0 * r0 - d
        x, y = sphere_guess(self.material, r0, rho, a, b, h_d)
        return self.solve("d", d_bar, x, y, (a, b, self.p0, h_d), cold=True)

    def to_shank(self, pt: _Point, control: str, target: float) -> _Point:
        """Switch to the four-region model at a located shank contact and step past it.

        The guess puts a shank region of length 1e-3 phi_c1 after the cap; the cap, free and
        support states are the three-region ones at the contact.
        """
        from .model import LAYOUT3, LAYOUT4

        st = pt.state
        x, y3 = st.x, st.y
        m = x.size
        y4 = np.empty((LAYOUT4.n, m))
        for r3, r4 in ((LAYOUT3.cap, LAYOUT4.cap), (LAYOUT3.free, LAYOUT4.free),
                       (LAYOUT3.base, LAYOUT4.base)):
            y4[list(r4)] = y3[list(r3)]
        a, b, p, h_d = st.problem.unpack(st.params)
        eps = 1e-3 * a
        lam_e = y3[LAYOUT3.cap[0], -1]
        s_lam, s_h, s_v = LAYOUT4.shank
        y4[s_lam] = lam_e
        y4[s_h] = h_d + self.rho + x * eps * lam_e
        y4[s_v] = y3[LAYOUT3.cap[3], -1]
        self.shank = True
        return self.solve(control, target, x, y4, (a + eps, b, p, h_d, a), cold=True)

    # --- event functions (> 0 before the event, <= 0 at and after it) -----------------------
    def event_functions(self, row: dict, until: float | None, profiles: Sequence[float]):
        g = {}
        if self.material.J_limit is not None:
            g["local_failure"] = 1.0 - row["J_max_over_J0"]
            g["energy_failure:corrected"] = 1.0 - row["E_over_Ep"]
            g["energy_failure:thesis"] = 1.0 - row["E_over_Ep_thesis"]
        T0 = float(self.material.tensions(self.r0, self.r0)[0])
        g["wrinkling"] = row["min_tension"] / T0
        g["contact_loss"] = row["min_contact_pressure"] / self.p0
        if not self.shank:
            g["shank_contact"] = row["tau_c1"] + PI / 2.0
        # the free membrane leaves both contacts tangentially, so its clearance next to an edge
        # is O(distance^2) and within the solution's error of 0; an overlap counts from
        # GAP_SLACK on (positions of a path state at tol 1e-3 are ~1e-6 R off, and a real
        # overlap, past a contact the model does not hold, grows far beyond 1e-5 R)
        g["bottomed_out"] = min(row["h_d"], row["min_gap"] + GAP_SLACK) / self.r0
        if until is not None:
            g["end_reached"] = until - row["d_bar"]
        for i, dp in enumerate(profiles):
            g[f"profile:{i}"] = dp - row["d_bar"]
        return g


def sphere_events(row0: dict, g0: dict, stop_on_energy: bool, events: list,
                  recorded_energy: set) -> Stop | None:
    """Events the inflated sphere (d = 0) already meets: local failure (r0^2 >= J0) and energy
    failure under either formula.  Appends them to ``events``, marks ``row0["event"]``, adds the
    energy keys to ``recorded_energy`` and returns the terminal :class:`Stop`, if any.  Shared by
    the collocation core and the shooting baseline."""
    pre = []
    if g0.get("local_failure", 1.0) <= 0.0:
        pre.append(("local_failure", None))
    for key in ("energy_failure:corrected", "energy_failure:thesis"):
        if g0.get(key, 1.0) <= 0.0:
            pre.append(("energy_failure", key.split(":")[1]))
            recorded_energy.add(key)
    terminal0 = None
    for kind, formula in pre:
        term = kind == "local_failure" or (stop_on_energy and formula == "corrected")
        events.append(Event(kind, 0.0, formula, term, True, dict(row0)))
        if term and terminal0 is None:
            terminal0 = kind
    if pre:
        row0["event"] = ";".join(k if f is None else f"{k}:{f}" for k, f in pre)
    if terminal0 is None:
        return None
    return Stop(terminal0, 0.0, "already met by the inflated sphere, before indentation",
                dict(row0))


def sphere_guess(material: Material, r0: float, rho: float, a: float, b: float, h_d: float,
                 m: int = 41):
    """Initial guess from the inflated sphere with contact edges a, b and tip height h_d."""
    s = np.linspace(0.0, 1.0, m)
    y = np.zeros((N_STATES, m))

    def vol(phi):  # V(phi)/V0 of the sphere cut at phi
        return 0.75 * (2.0 / 3.0 - np.cos(phi) + np.cos(phi) ** 3 / 3.0)

    phi1 = s * a
    y[LAM1] = y[MU1] = r0
    y[TAU1] = -r0 * phi1 / rho
    t1 = -r0 * a / rho
    phi2 = free_map(s, a, b)[0]
    y[LAM2] = y[MU2] = r0
    y[TAU2] = phi2 + (1.0 - s) * (t1 - a) + s * (PI - b)
    h0 = h_d + rho * (1.0 - math.cos(t1))
    y[H2] = r0 * (1.0 + np.cos(phi2)) + (1.0 - s) * (h0 - r0 * (1.0 + math.cos(a))) \
        - s * r0 * (1.0 + math.cos(b))
    y[V2] = vol(phi2)
    y[LAM3] = y[MU3] = r0
    return s, y


def _convert_params(full, pr: Problem) -> np.ndarray:
    """Pack a full (phi_c1, phi_c2, p, h_d[, phi_s]) guess into ``pr``'s parameter vector."""
    full = np.asarray(full, dtype=float)
    return pr.pack(*full[:4], phi_s=full[4] if full.size > 4 else None)


def _full_params(pt: _Point) -> np.ndarray:
    """(phi_c1, phi_c2, p, h_d, phi_s) of a converged point, whatever its modes (phi_s is NaN
    without the shank)."""
    phs, a, b, p, h_d = pt.state.problem.edges(pt.state.params)
    return np.array([a, b, p, h_d, np.nan if phs is None else phs], dtype=float)


def _logit_full(v):
    z = np.array(v, dtype=float)
    for i in (0, 1, 4):
        z[i] = np.log(v[i] / (PI - v[i]))
    return z


def _unlogit_full(z):
    v = np.array(z, dtype=float)
    for i in (0, 1, 4):
        v[i] = PI / (1 + np.exp(-z[i]))
    return v


def _blend(p_old: _Point, p_new: _Point, t: float):
    """Guess (x, y, params) at ``new + t (new - old)`` on the newer mesh (t < 0 interpolates)."""
    idx = pruned_mesh(p_new.state)
    x = p_new.state.x[idx]
    y_new = p_new.state.y[:, idx]
    y_old = p_old.state.sol(x)
    y = y_new + t * (y_new - y_old)
    # contact angles extrapolated in logit space, as the solver sees them: stays in (0, pi)
    zn, zo = _logit_full(_full_params(p_new)), _logit_full(_full_params(p_old))
    return x, y, _unlogit_full(zn + t * (zn - zo))


def run_indentation(material: Material, *, r0: float, rho: float, pressure: str = "volume",
                    until: float | None = None, stop_on_energy: bool = False,
                    profiles_at: Sequence[float] = (), tol: float = 1e-6,
                    method: str = "collocation", on_state: Callable[[dict], None] | None = None,
                    path_tol: float | None = None, dense: bool = True, max_nodes: int = 20000,
                    first_d_bar: float = 1e-4, max_steps: int = 2000,
                    stop_at_shank: bool = False) -> IndentResult:
    """Indent one case from the inflated sphere to its first terminal stop.

    Parameters
    ----------
    material : Material
        ``Varga(J0)`` or ``NeoHookean()``.
    r0, rho : float
        Inflation r0/R > 1 and indenter radius rho/R (trusted: validated at the edge).
    pressure : {"volume", "constant"}
        Volume-controlled (V = V0) or permeable membrane (p = p0, thesis 4.0.3).
    until : float, optional
        End at this d / (2 r0) (stop reason ``end_reached``).
    stop_on_energy : bool
        End at energy failure (under the corrected E_p) as the thesis does.
    profiles_at : sequence of float
        Displacements d / (2 r0) at which a state is computed exactly and its profile kept.
    tol : float
        Collocation tolerance of every reported state and of event location.
    path_tol : float, optional
        Tolerance for the continuation steps between events (default ``tol``); with
        ``dense=False`` only event rows are reported, so a loose path costs no accuracy.
    on_state : callable, optional
        Called with each row as it is computed (arrival order).
    stop_at_shank : bool
        End the run when the contact reaches the cap's equator (the three-region model's limit).
        By default the run goes on with the four-region model (membrane on the cylinder) and
        records ``shank_contact`` as a non-terminal event.
    """
    if method == "shooting":
        from .shooting_adapter import run_indentation_shooting

        return run_indentation_shooting(material, r0=r0, rho=rho, pressure=pressure, until=until,
                                        stop_on_energy=stop_on_energy, profiles_at=profiles_at,
                                        on_state=on_state)
    t_start = time.perf_counter()
    path_tol = tol if path_tol is None else path_tol
    P = _Path(material, r0, rho, pressure, path_tol, max_nodes)
    profiles_at = [float(v) for v in profiles_at]
    rows: list[dict] = []
    events: list[Event] = []
    profiles: dict[float, dict] = {}
    warnings: list[str] = []
    done_profiles: set[int] = set()
    recorded_energy: set[str] = set()

    def emit(row: dict):
        rows.append(row)
        if on_state is not None:
            on_state(row)

    def result(stop: Stop) -> IndentResult:
        for i, dp in enumerate(profiles_at):
            if i not in done_profiles:
                warnings.append(f"--profiles-at {dp:g} lies beyond the end of the run "
                                f"(stop '{stop.reason}' at d/(2 r0) = {stop.d_bar:.6g}); no profile")
        return IndentResult(
            params=dict(J0=material.J_limit, rho=rho, r0=r0, pressure=pressure,
                        material=material.name, tol=tol, path_tol=path_tol),
            rows=rows, events=events, stop=stop, profiles=profiles, E_p=P.E_p,
            E_p_thesis=P.E_p_thesis, p0=P.p0, warnings=warnings,
            timings=dict(total_s=time.perf_counter() - t_start, solve_s=P.solve_time,
                         n_solves=P.n_solves, n_rows=len(rows)),
        )

    # --- d = 0: the inflated sphere, and events it already meets ------------------------------
    row0 = P.sphere_row()
    stop0 = sphere_events(row0, P.event_functions(row0, None, ()), stop_on_energy, events,
                          recorded_energy)
    emit(row0)
    if stop0 is not None:
        return result(stop0)

    # --- first contact ------------------------------------------------------------------------
    beyond = ""
    if pressure == "constant" and material.J_limit is not None:
        from .critical import pressure_maximum

        r0_max = float(pressure_maximum(material.J_limit)[0])
        if r0 > r0_max:
            # under a fixed pressure the inflated sphere is on the falling branch of p(r0):
            # unstable, and the permeable problem is singular or has no nearby indented state
            beyond = (f"; r0 = {r0:g} lies beyond the inflation-pressure maximum r0 = "
                      f"{r0_max:.6g} (J0 = {material.J_limit:g}), where a sphere held at fixed "
                      f"pressure is unstable")
            warnings.append("constant pressure" + beyond)
    try:
        cur = P.first_contact(min(first_d_bar, until) if until else first_d_bar)
    except SolveFailure as exc:
        return result(Stop("solver_failure", 0.0, f"first contact: {exc.message}{beyond}",
                           dict(row0)))
    prev: _Point | None = None
    ds = None  # arclength of the last step in (d_bar, l_bar)
    h = cur.d_bar  # next step length (arclength)
    restart = ("d", 1.0, 2.0 * cur.d_bar)  # zero-order step when there is no secant yet
    # predictor-error target of the step control: rows every few percent for tables and
    # figures; longer steps when only the located events are wanted
    target_err = 5e-2 if dense else 0.2
    flags = dict(stop_on_energy=stop_on_energy, stop_at_shank=stop_at_shank)

    def g_of(pt: _Point):
        return P.event_functions(pt.row, until, profiles_at)

    g_cur = g_of(cur)
    # events already crossed at the first state are located between the sphere and it
    emit_first = True
    step = 0
    while True:
        step += 1
        if emit_first:
            emit_first = False
            crossed = [k for k, v in g_cur.items() if v <= 0.0 and k not in recorded_energy]
            if crossed:
                # extremely early events: record at the first state's displacement
                stop = _record_crossings(P, None, cur, crossed, g_cur, events, profiles,
                                         done_profiles, recorded_energy, flags, until,
                                         profiles_at, emit, dense, tol)
                if isinstance(stop, _Switch):
                    return result(Stop("shank_contact", cur.d_bar,
                                       "contact reached the shank at first contact", cur.row))
                if stop is not None:
                    return result(stop)
            if dense:
                emit(cur.row)
        if step > max_steps:
            return result(Stop("solver_failure", cur.d_bar, f"step limit {max_steps} reached",
                               dict(cur.row)))
        # choose control and predictor
        if prev is None:
            control, direction, dsig = restart
            target = (cur.l_bar if control == "lambda_0" else cur.d_bar) + direction * dsig
            idx = pruned_mesh(cur.state)
            guess = (cur.state.x[idx], cur.state.y[:, idx], _full_params(cur))
        else:
            dd, dl = cur.d_bar - prev.d_bar, cur.l_bar - prev.l_bar
            control = "lambda_0" if abs(dl) > abs(dd) else "d"
            delta = dl if control == "lambda_0" else dd
            direction = 1.0 if delta > 0 else -1.0
            t = h / ds
            base = cur.l_bar if control == "lambda_0" else cur.d_bar
            target = base + t * delta
            guess = _blend(prev, cur, t)
        if control == "d" and until is not None and target > until and cur.d_bar < until:
            target = until  # land exactly on the requested end
        try:
            new = P.solve(control, target, *guess)
        except SolveFailure as exc:
            h *= 0.3
            restart = (restart[0], restart[1], restart[2] * 0.3)
            if h < 1e-9 or restart[2] < 1e-10:
                return result(Stop("solver_failure", cur.d_bar,
                                   f"continuation step failed at d/(2 r0) = {cur.d_bar:.6g}: "
                                   f"{exc.message}", dict(cur.row)))
            continue
        # step size from the predictor error
        err = _predictor_error(guess, new)
        new_ds = math.hypot(new.d_bar - cur.d_bar, new.l_bar - cur.l_bar)
        g_new = g_of(new)
        crossed = [k for k, v in g_new.items() if v <= 0.0 < g_cur.get(k, 1.0)
                   and k not in recorded_energy]
        if crossed:
            stop = _record_crossings(P, cur, new, crossed, g_cur, events, profiles, done_profiles,
                                     recorded_energy, flags, until, profiles_at, emit,
                                     dense, tol, control=control)
            if isinstance(stop, _Switch):
                # contact reached the shank: go on with the four-region model from there
                sw = stop.point
                # the first four-region state sits just past the contact (a shank 1e-3 phi_c1
                # long in the guess), so no event can hide between the two models
                dsig = 1e-4 * abs(_dir(cur, new, control))
                base = sw.l_bar if control == "lambda_0" else sw.d_bar
                try:
                    new = P.to_shank(sw, control, base + direction * dsig)
                except SolveFailure as exc:
                    return result(Stop("solver_failure", sw.d_bar,
                                       f"entering contact with the shank: {exc.message}",
                                       dict(sw.row)))
                g_sw, g_new = g_of(sw), g_of(new)
                crossed = [k for k, v in g_new.items() if v <= 0.0 < g_sw.get(k, 1.0)
                           and k not in recorded_energy]
                if crossed:  # within 1e-4 of a step of the contact: recorded at that state
                    stop = _record_crossings(P, None, new, crossed, g_sw, events, profiles,
                                             done_profiles, recorded_energy, flags, until,
                                             profiles_at, emit, dense, tol)
                    if isinstance(stop, Stop):
                        return result(stop)
                if dense:
                    emit(new.row)
                prev, cur, g_cur = None, new, g_new
                restart = (control, direction, 10.0 * dsig)
                continue
            if stop is not None:
                return result(stop)
        if dense:
            emit(new.row)
        prev, cur, g_cur = cur, new, g_new
        ds = new_ds if new_ds > 0 else (ds or 1e-6)
        fac = 0.9 * math.sqrt(target_err / max(err, 1e-12))
        # capped: a long step can cross several events, or one and back, unseen
        h = min(new_ds * min(3.0, max(0.25, fac)), MAX_STEP)


def _predictor_error(guess, pt: _Point) -> float:
    """Relative error of the predicted unknown parameters and pole stretches."""
    _, y, prm = guess
    got = _full_params(pt)[:4]
    e = np.abs(np.asarray(prm)[:4] - got) / (np.abs(got) + 1e-3)
    lay = pt.state.problem.layout
    if y.shape[0] != lay.n:
        return 1.0
    i0, ip = lay.cap[0], lay.base[0]
    e2 = abs(y[i0, 0] - pt.state.y[i0, 0]) / pt.state.y[i0, 0]
    e3 = abs(y[ip, 0] - pt.state.y[ip, 0]) / pt.state.y[ip, 0]
    return float(max(e.max(), e2, e3))


def _illinois(f, xa, fa, xb, fb, *, xtol: float, ftol: float, maxiter: int = 60):
    """Root of f in [xa, xb] by the Illinois variant of regula falsi, from known end values.

    The path already measured g at both ends of the step, so unlike ``brentq`` nothing is
    re-evaluated there: every evaluation here is a BVP solve.  Superlinear (order ~1.44) and
    always bracketed.
    """
    side = 0
    for _ in range(maxiter):
        xc = xb - fb * (xb - xa) / (fb - fa)
        fc = f(xc)
        if abs(fc) <= ftol or abs(xb - xa) <= xtol or abs(xc - xb) <= xtol:
            return xc
        if fc * fb < 0.0:
            xa, fa = xb, fb
            side = 0
        else:
            fa = fa * 0.5 if side == -1 else fa
            side = -1
        xb, fb = xc, fc
    return xb


def _locate(P: _Path, a: _Point, b: _Point, key: str, control: str, until, profiles_at, tol):
    """Locate the zero of event function ``key`` between path points a and b.

    Each trial is a BVP solve at the step's control parameter, warm-started by interpolating
    the two bracketing states.  When the path runs at a looser tolerance than ``tol``, the
    root is first bracketed and found at the path tolerance (cheap solves on coarse meshes),
    then polished at ``tol`` by secant steps from there: typically two or three tight solves
    instead of a whole tight root search.  Returns the located :class:`_Point`.
    """
    if control == "lambda_0":
        sa, sb = a.l_bar, b.l_bar
    else:
        sa, sb = a.d_bar, b.d_bar
    caches: dict[float, dict[float, _Point]] = {}

    def solve_at(sig, at_tol) -> _Point:
        cache = caches.setdefault(at_tol, {})
        if sig not in cache:
            t = (sig - sb) / (sb - sa)  # relative to b, in units of the step
            cache[sig] = P.solve(control, sig, *_blend(a, b, t), tol=at_tol)
        return cache[sig]

    def f_at(at_tol):
        return lambda sig: P.event_functions(solve_at(sig, at_tol).row, until, profiles_at)[key]

    if control == "d" and (key == "end_reached" or key.startswith("profile:")):
        # g = target - d_bar is linear in the control: land on it directly
        return solve_at(until if key == "end_reached" else profiles_at[int(key.split(":")[1])],
                        tol)
    ga = P.event_functions(a.row, until, profiles_at)[key]
    gb = P.event_functions(b.row, until, profiles_at)[key]
    if gb == 0.0 and P.tol == tol:
        return b
    scale = max(abs(sa), abs(sb), 1e-3)
    xtol = 1e-14 * scale
    sig = _illinois(f_at(P.tol), sa, ga, sb, gb, xtol=xtol, ftol=1e-12)
    if P.tol == tol:
        return solve_at(sig, tol)
    # polish at the reporting tolerance: secant from the loose root, slope from the bracket
    f = f_at(tol)
    slope = (gb - ga) / (sb - sa)
    x0, g0 = sig, f(sig)
    converged = abs(g0) <= 1e-12
    for _ in range(8):
        if converged:
            break
        x1 = x0 - g0 / slope
        lo, hi = min(sa, sb), max(sa, sb)
        x1 = min(max(x1, lo), hi)
        g1 = f(x1)
        converged = abs(g1) <= 1e-12 or abs(x1 - x0) <= xtol
        if g1 != g0:
            slope = (g1 - g0) / (x1 - x0)
        x0, g0 = x1, g1
    if not converged:
        # the event function differs between the tolerances more than the secant can bridge
        # (a mesh-sensitive function): a bracketed search at the reporting tolerance
        ga_t, gb_t = f(sa), f(sb)
        if ga_t * gb_t > 0:
            raise SolveFailure(3, f"event '{key}' is not bracketed at tol {tol:g} between "
                                  f"{sa:.9g} and {sb:.9g} (it is at the path tolerance)")
        x0 = _illinois(f, sa, ga_t, sb, gb_t, xtol=xtol, ftol=1e-12)
    return solve_at(x0, tol)


def _is_terminal(key: str, stop_on_energy: bool) -> bool:
    kind, _, sub = key.partition(":")
    if kind == "energy_failure":
        return stop_on_energy and sub == "corrected"
    return kind in TERMINAL or kind == "end_reached"


@dataclass
class _Switch:
    """Returned by :func:`_record_crossings` when the run goes on with the shank model."""

    point: _Point


def _record_crossings(P: _Path, a: _Point | None, b: _Point, crossed, g_a, events, profiles,
                      done_profiles, recorded_energy, flags, until, profiles_at, emit,
                      dense, tol, control: str = "d"):
    """Locate the events crossed between a and b and emit their rows in path order.

    Events are taken in the order a linear interpolation of their functions predicts.  Once a
    terminal event is located, an event whose function is still positive there crosses after
    the end of the run and is not located at all (no solve); the others are located inside the
    shortened bracket.  Shank contact shortens the bracket too: past it the three-region model
    does not hold.  Returns the terminal :class:`Stop`, a :class:`_Switch` to the shank model,
    or None.
    """
    stop_on_energy = flags["stop_on_energy"]
    g_b = P.event_functions(b.row, until, profiles_at)

    def estimate(key):
        ga, gb = g_a.get(key, 1.0), g_b[key]
        return ga / (ga - gb) if ga != gb else 1.0

    pending = sorted(crossed, key=estimate)
    end = b
    located = []
    for key in pending:
        if a is None:
            pt = b  # crossed before the first contact state: recorded there
        else:
            if end is not b and P.event_functions(end.row, until, profiles_at)[key] > 0.0:
                continue  # crosses after the terminal event already located
            try:
                pt = _locate(P, a, end, key, control, until, profiles_at, tol)
            except (SolveFailure, ValueError, ZeroDivisionError) as exc:
                return Stop("solver_failure", a.d_bar, f"locating {key}: {exc}", dict(a.row))
        located.append((key, pt))
        if _is_terminal(key, stop_on_energy) and a is not None:
            end = pt
    sgn = 1.0 if a is None or _dir(a, b, control) > 0 else -1.0
    located.sort(key=lambda t: sgn * (t[1].l_bar if control == "lambda_0" else t[1].d_bar))
    for key, pt in located:
        kind, _, sub = key.partition(":")
        row = dict(pt.row)
        if kind == "profile":
            i = int(sub)
            done_profiles.add(i)
            profiles[profiles_at[i]] = profile(pt.state)
            row["event"] = "profile"
            emit(row)
            continue
        if kind == "end_reached":
            row["event"] = "end_reached"
            emit(row)
            return Stop("end_reached", pt.d_bar, "requested end displacement", row)
        formula = sub or None
        if kind == "energy_failure":
            recorded_energy.add(key)
        terminal = _is_terminal(key, stop_on_energy)
        if kind == "shank_contact" and not flags["stop_at_shank"]:
            terminal = False
        row["event"] = kind if formula is None else f"{kind}:{formula}"
        events.append(Event(kind, pt.d_bar, formula, terminal, False, row))
        emit(row)
        if kind == "shank_contact" and not terminal:
            return _Switch(pt)
        if terminal:
            return Stop(kind, pt.d_bar, _STOP_TEXT.get(kind, kind), row)
    return None


def _dir(a: _Point, b: _Point, control: str) -> float:
    return (b.l_bar - a.l_bar) if control == "lambda_0" else (b.d_bar - a.d_bar)


_STOP_TEXT = {
    "local_failure": "max J reached J0: local loss of convexity (2.96)",
    "energy_failure": "stored energy reached the penetration energy",
    "wrinkling": "a principal tension reached zero: wrinkling (not modelled)",
    "contact_loss": "the contact pressure reached zero inside a contact region",
    "shank_contact": "the contact edge reached the cap's equator: the cylinder would touch",
    "bottomed_out": "the indenter reached the support, or the free membrane touched a rigid body",
}
