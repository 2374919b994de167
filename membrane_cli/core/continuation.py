"""Continuation from the inflated sphere to a located stop.

The path is followed with a *local parametrisation*: each step prescribes whichever of the
indenter displacement d and the pole stretch lam(0) changes faster along the path (scaled as
d / (2 r0) and lam(0) / r0).  Near local failure lam(0) rises almost vertically against d and the
path may fold back in d (thesis Figs. 4.6, 4.12); there lam(0) is prescribed and the tip height
becomes an unknown parameter, so the run reaches the failure itself.

Each step has a secant predictor (the last two states extrapolated in arclength on the newer
mesh) and a step size set from the predictor error.  After each converged state every event
function (:mod:`membrane_cli.core.events`) is evaluated; an event whose function changes sign
within a step is located by the Illinois variant of regula falsi on the step's control parameter,
each trial a BVP solve, so events are exact states and not "the last step before".

When the contact edge reaches the cap's equator the run switches to the four-region model
(membrane on the cylinder, :mod:`membrane_cli.core.model`) and goes on.  When the hoop tension
reaches zero (wrinkling onset) the run, with ``wrinkling="relax"``, switches the same way to the
model with a hoop-wrinkled zone (tension-field theory, docs/tension_field.md) and goes on to the
real failure; a meridional tension reaching zero stays terminal (``slack_meridian``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from . import densify
from . import events as ev
from . import results as R
from .bvp import COARSE_TOL, SolveFailure, State, measure, profile, pruned_mesh, solve_state
from .materials import Material
from .model import LAYOUT3, LAYOUT3W, LAYOUT4, LAYOUT4W, PI, Problem, _expit, _logit
from .results import Event, IndentResult, PathRecord, Stop
from .sphere import first_contact_edges, penetration_energies, sphere_events, sphere_guess, sphere_row
from .wrinkling import edge_slopes, merge_free, zone_guess

#: predictor-error target and longest step of a dense run's continuation (its rows for the
#: figures are added by :mod:`.densify`)
DENSE_TARGET, DENSE_MAX_STEP = 1.0, 0.2
#: relative secant step below which a polished event is taken as converged
POLISH_STEP = 1e-11
#: longest continuation step, in the arclength of (d/(2 r0), lam(0)/r0): a long step can cross
#: several events, or one and back, unseen
MAX_STEP = 0.05


@dataclass
class Point:
    """A converged state on the path with its row and path coordinates."""

    state: State
    row: dict
    d_bar: float
    l_bar: float  # lam(0) / r0

    def coordinate(self, control: str) -> float:
        """The path coordinate prescribed by ``control`` ("d" or "lambda_0")."""
        return self.l_bar if control == "lambda_0" else self.d_bar


class Continuation:
    """One case's solves, rows and event functions (the path's state between steps).

    ``until`` and ``profiles_at`` are the displacements the run lands on; ``shank`` is True once
    the contact has reached the shank (four-region model), ``wrinkled`` once a hoop-wrinkled
    zone has opened (``wrinkling="relax"``; ``"stop"`` ends the run at onset instead).
    """

    def __init__(self, material: Material, r0: float, rho: float, pressure: str, tol: float,
                 max_nodes: int, until: float | None = None, profiles_at: Sequence[float] = (),
                 wrinkling: str = "relax"):
        self.material, self.r0, self.rho, self.pressure = material, r0, rho, pressure
        self.wrinkling = wrinkling
        self.wrinkled = False
        self.closing_watched = False  # the zone has been wide enough to watch it close
        self.tol, self.max_nodes = tol, max_nodes
        self.until, self.profiles_at = until, [float(v) for v in profiles_at]
        self.p0 = float(material.inflation_pressure(r0))
        self.E_p, self.E_p_thesis = penetration_energies(material, rho)
        # tension scale of the wrinkling function: the inflated sphere's meridional tension
        self.T0 = float(material.tensions(r0, r0)[0])
        self.n_solves = 0
        self.solve_time = 0.0  # in solve_bvp
        self.measure_time = 0.0  # in measuring the converged states
        self.shank = False

    # --- problems and solves ------------------------------------------------------------------
    def problem(self, control: str, value: float) -> Problem:
        r0 = self.r0
        kw = dict(material=self.material, r0=r0, rho=self.rho, pressure=self.pressure,
                  control=control, p_fixed=self.p0, shank=self.shank, wrinkled=self.wrinkled)
        if control == "d":
            kw["h_d"] = 2.0 * r0 * (1.0 - value)
        else:
            kw["lam0"] = value * r0
        return Problem(**kw)

    def solve(self, control: str, value: float, x, y, params, tol: float | None = None,
              cold: bool = False) -> Point:
        """Solve at ``control = value`` from guess mesh x, states y, full params
        (phi_c1, phi_c2, p, h_d, phi_s, phi_w1, phi_w2).

        ``cold``: the guess is rough (first contact, model switch): solve in two passes.  A
        warm start from the predictor goes straight to the tolerance; if that fails it is
        retried in two passes before the step is given up.
        """
        pr = self.problem(control, value)
        params = convert_params(params, pr)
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
        if pr.wrinkled and min(edge_slopes(st)) < 0.0:
            # a zero-width zone at a zero of a compressed taut hoop solves the zone model too
            # (wrinkling.edge_slopes): not the physical branch, so the step is cut and retried
            raise SolveFailure(3, "converged to a spurious wrinkled zone (compressed hoop next "
                                  "to its edge)")
        # a prescribed displacement is reported exactly as asked (not via 1 - h_d / (2 r0),
        # which rounds 0.1 to 0.09999999999999998 and would miss an exact --until)
        d_bar = float(value) if control == "d" else 1.0 - st.h_d / (2.0 * self.r0)
        t0 = time.perf_counter()
        row = measure(st, E_p=self.E_p, E_p_thesis=self.E_p_thesis, p0=self.p0, d_bar=d_bar)
        self.measure_time += time.perf_counter() - t0
        return Point(st, row, d_bar, st.lam0 / self.r0)

    def sphere_row(self) -> dict:
        return sphere_row(self.material, self.r0, self.E_p, self.E_p_thesis)

    def first_contact(self, d_bar: float) -> Point:
        """First state after contact, from the sphere cut at the point-load contact edges of
        :func:`~membrane_cli.core.sphere.first_contact_edges`."""
        r0, rho = self.r0, self.rho
        a, b = first_contact_edges(r0, rho, d_bar)
        h_d = 2.0 * r0 - 2.0 * r0 * d_bar
        x, y = sphere_guess(r0, rho, a, b, h_d)
        return self.solve("d", d_bar, x, y, (a, b, self.p0, h_d), cold=True)

    def to_shank(self, pt: Point, control: str, target: float, x=None) -> Point:
        """Switch to the four-region model at a located shank contact and step past it.

        The guess puts a shank region of length 1e-3 phi_c1 after the cap; the cap, free and
        support states are the three-region ones at the contact, on the mesh ``x`` if given
        (a coarser one than the contact state's, for a path looser than the reporting tolerance).
        """
        st = pt.state
        x, y3 = (st.x, st.y) if x is None else (x, st.sol(x))
        l3, l4 = (LAYOUT3W, LAYOUT4W) if self.wrinkled else (LAYOUT3, LAYOUT4)
        y4 = np.empty((l4.n, x.size))
        pairs = [(l3.cap, l4.cap), (l3.free, l4.free), (l3.base, l4.base)]
        if self.wrinkled:
            pairs += [(l3.zone, l4.zone), (l3.outer, l4.outer)]
        for r3, r4 in pairs:
            y4[list(r4)] = y3[list(r3)]
        full = full_params(pt)
        a = full[0]
        eps = 1e-3 * a
        lam_e = y3[l3.cap[0], -1]
        s_lam, s_h, s_v = l4.shank
        y4[s_lam] = lam_e
        y4[s_h] = full[3] + self.rho + x * eps * lam_e
        y4[s_v] = y3[l3.cap[3], -1]
        self.shank = True
        full[0], full[4] = a + eps, a
        return self.solve(control, target, x, y4, full, cold=True)

    def to_wrinkled(self, pt: Point, control: str, target: float) -> Point:
        """Switch to the zone model at a located wrinkling onset and step past it.

        The zone model is singular at zero width, so its first state sits a small step past the
        onset.  The taut model solved at that step has a negative hoop tension on an interval
        ~ sqrt(step) wide: that interval and the taut states are the zone model's guess
        (:func:`~membrane_cli.core.wrinkling.zone_guess`).
        """
        idx = pruned_mesh(pt.state)
        taut = self.solve(control, target, pt.state.x[idx], pt.state.y[:, idx], full_params(pt))
        x, y, (w1, w2) = zone_guess(taut.state)
        full = full_params(taut)
        full[5], full[6] = w1, w2
        self.wrinkled, self.closing_watched = True, False
        try:
            return self.solve(control, target, x, y, full, cold=True)
        except SolveFailure:
            self.wrinkled = False
            raise

    def to_taut(self, pt: Point, control: str, target: float) -> Point:
        """Back to the taut model where the wrinkled zone has closed, a small step past it."""
        x = pt.state.x
        y = merge_free(pt.state, x)
        full = full_params(pt)
        full[5] = full[6] = np.nan
        self.wrinkled = False
        try:
            return self.solve(control, target, x, y, full, cold=True)
        except SolveFailure:
            self.wrinkled = True
            raise

    # --- event functions (> 0 before the event, <= 0 at and after it) -----------------------
    def event_functions(self, row: dict) -> dict[str, float]:
        g = ev.failure_functions(row, self.material.J_limit is not None)
        if self.wrinkled:
            # the zone model holds while the meridians stay taut (a zone's T2 = 0 is no event),
            # the zone stays inside the free membrane and has not closed
            g[R.SLACK_MERIDIAN] = row["min_meridional_tension"] / self.T0
            g.update(ev.wrinkle_functions(row, self.closing_watched))
        else:
            # onset located as with wrinkling="stop": min of both tensions; which one reached
            # zero decides between the zone model and a slack meridian (_Run.emit_event)
            g[R.WRINKLING] = row["min_tension"] / self.T0
        g[R.CONTACT_LOSS] = row["min_contact_pressure"] / self.p0
        if not self.shank:
            g[R.SHANK_CONTACT] = ev.shank_function(row)
        g[R.BOTTOMED_OUT] = min(row["h_d"], row["min_gap"] + ev.GAP_SLACK) / self.r0
        g.update(ev.target_functions(row, self.until, self.profiles_at))
        return g


# --- guesses between states --------------------------------------------------------------------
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
        z[5], z[6] = _logit((w1 - a) / (b - a)), _logit((w2 - w1) / (b - w1))
    return z


def _unlogit_full(z):
    v = np.array(z, dtype=float)
    for i in _ANGLES:
        v[i] = PI / (1 + np.exp(-z[i]))
    if v.size > 5 and np.isfinite(z[5]):
        a, b = v[0], v[1]
        v[5] = a + (b - a) * _expit(z[5])
        v[6] = v[5] + (b - v[5]) * _expit(z[6])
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


# --- locating events ---------------------------------------------------------------------------
def locate(P: Continuation, a: Point, b: Point, key: str, control: str, tol: float) -> Point:
    """Locate the zero of event function ``key`` between path points a and b, at ``tol``.

    Each trial is a BVP solve at the step's control parameter, warm-started by interpolating
    the two bracketing states.  When the path runs at a looser tolerance than ``tol``, the
    root is first bracketed and found at the path tolerance (cheap solves on coarse meshes),
    then polished at ``tol`` by secant steps from there: typically two or three tight solves
    instead of a whole tight root search.  :class:`Locator` does the two apart, so a run
    polishes only the events it reports.
    """
    loc = Locator(P, a, b, key, control, tol)
    return loc.polish(loc.root())


class Locator:
    """The root of one event function between path points a and b: :meth:`root` at the path
    tolerance, then :meth:`polish` at the reporting tolerance (one cache of solves per
    tolerance, so a trial is never solved twice)."""

    def __init__(self, P: Continuation, a: Point, b: Point, key: str, control: str, tol: float):
        self.P, self.a, self.b, self.key, self.control, self.tol = P, a, b, key, control, tol
        self.sa, self.sb = a.coordinate(control), b.coordinate(control)
        self.caches: dict[float, dict[float, Point]] = {}
        # g = target - d_bar is linear in d: a requested displacement is landed on directly
        self.target = None
        if control == "d" and (key == R.END_REACHED or key.startswith("profile:")):
            self.target = P.until if key == R.END_REACHED else P.profiles_at[int(key.split(":")[1])]

    def solve_at(self, sig: float, at_tol: float) -> Point:
        P, a, b, sa, sb = self.P, self.a, self.b, self.sa, self.sb
        cache = self.caches.setdefault(at_tol, {})
        if sig not in cache:
            if cache and at_tol < P.tol:
                # polishing: start from the nearest state at this tolerance, moved along the
                # bracket's secant, on its (already refined) mesh; from a blend of the two loose
                # path states every tight solve refined a coarse mesh again, at 3-6 times the cost
                near = min(cache, key=lambda v: abs(v - sig))
                guess = shifted(cache[near], a, b, (sig - near) / (sb - sa))
            else:
                guess = blend(a, b, (sig - sb) / (sb - sa))  # relative to b, in steps
            cache[sig] = P.solve(self.control, sig, *guess, tol=at_tol)
        return cache[sig]

    def f_at(self, at_tol: float):
        return lambda sig: self.P.event_functions(self.solve_at(sig, at_tol).row)[self.key]

    def root(self) -> float:
        """The control value of the root at the path tolerance."""
        if self.target is not None:
            return self.target
        P, key = self.P, self.key
        ga = P.event_functions(self.a.row)[key]
        gb = P.event_functions(self.b.row)[key]
        if gb == 0.0:
            self.caches.setdefault(P.tol, {})[self.sb] = self.b
            return self.sb
        return ev.illinois(self.f_at(P.tol), self.sa, ga, self.sb, gb, xtol=self.xtol,
                           ftol=1e-12)

    @property
    def xtol(self) -> float:
        return 1e-14 * max(abs(self.sa), abs(self.sb), 1e-3)

    def loose(self, sig: float) -> Point:
        """The path-tolerance state at a root (for the event's place among the others); a
        requested displacement is solved at the reporting tolerance at once."""
        return self.solve_at(sig, self.P.tol if self.target is None else self.tol)

    def polish(self, sig: float) -> Point:
        """The state at the root at the reporting tolerance, from the path tolerance's root."""
        P, tol = self.P, self.tol
        if self.target is not None or P.tol == tol:
            return self.solve_at(sig, tol)
        ga = P.event_functions(self.a.row)[self.key]
        gb = P.event_functions(self.b.row)[self.key]
        return self.solve_at(_polish(self.f_at(tol), sig, self.sa, ga, self.sb, gb, self.xtol,
                                     self.key, tol), tol)


def _polish(f, sig, sa, ga, sb, gb, xtol, key, tol) -> float:
    """Root of f (the event function at the reporting tolerance) from the path tolerance's root
    ``sig``: secant steps with the bracket's slope, a bracketed search if they do not converge."""
    slope = (gb - ga) / (sb - sa)
    lo, hi = min(sa, sb), max(sa, sb)
    x0, g0 = sig, f(sig)
    converged = abs(g0) <= 1e-12
    # a secant step this short moves the event by less than the reporting tolerance's own
    # scatter (~1e-9): the state at x0 is kept instead of being solved again to confirm it
    step_tol = POLISH_STEP * max(abs(sa), abs(sb), 1e-3)
    for _ in range(8):
        if converged or abs(g0 / slope) <= step_tol:
            break
        x1 = min(max(x0 - g0 / slope, lo), hi)
        g1 = f(x1)
        converged = abs(g1) <= 1e-12 or abs(x1 - x0) <= xtol
        if g1 != g0:
            slope = (g1 - g0) / (x1 - x0)
        x0, g0 = x1, g1
    if converged or abs(g0 / slope) <= step_tol:
        return x0
    # the event function differs between the tolerances more than the secant can bridge
    # (a mesh-sensitive function): a bracketed search at the reporting tolerance
    ga_t, gb_t = f(sa), f(sb)
    if ga_t * gb_t > 0:
        raise SolveFailure(3, f"event '{key}' is not bracketed at tol {tol:g} between "
                              f"{sa:.9g} and {sb:.9g} (it is at the path tolerance)")
    return ev.illinois(f, sa, ga_t, sb, gb_t, xtol=xtol, ftol=1e-12)


def _model(pt: Point) -> tuple[bool, bool]:
    """(shank, wrinkled): which model a state solves."""
    return pt.state.problem.shank, pt.state.problem.wrinkled


@dataclass
class _Switch:
    """Returned by :meth:`_Run.record` when the run goes on with another model: ``kind`` is
    ``shank_contact`` (four-region model) or ``wrinkling`` (zone model)."""

    point: Point
    kind: str = R.SHANK_CONTACT


# --- one run --------------------------------------------------------------------------------
class _Run:
    """The loop of :func:`run_indentation`: the path between its steps and what it recorded."""

    def __init__(self, P: Continuation, rec: PathRecord, *, tol: float, dense: bool,
                 stop_on_energy: bool | str, stop_at_shank: bool, max_steps: int):
        self.P, self.rec, self.tol, self.dense = P, rec, tol, dense
        self.stop_on_energy, self.stop_at_shank, self.max_steps = (stop_on_energy, stop_at_shank,
                                                                   max_steps)
        # step control: the predictor-error target and the longest step.  A dense table gets
        # the rows its figures need afterwards (:meth:`densify`), so its steps need only serve
        # Newton and the events; in the main case 0.2 and 0.05 gave it 69 rows, most of them
        # early (geometric steps) and next to local failure (the cap), for figures that need ~25
        self.target_err, self.max_step = (DENSE_TARGET, DENSE_MAX_STEP) if dense else (0.2, MAX_STEP)
        self.states: dict[int, Point] = {}  # id(row) -> the state of each emitted row
        self.prev: Point | None = None
        self.cur: Point | None = None
        self.g_cur: dict = {}
        self.ds: float | None = None  # arclength of the last step in (d_bar, l_bar)
        self.h = 0.0  # next step length (arclength)
        self.restart = ("d", 1.0, 0.0)  # zero-order step (control, direction, length)

    def new_crossings(self, g_old: dict | None, g_new: dict) -> list[str]:
        """Keys whose function reached 0 at the new state (and was > 0 at the old one)."""
        done = self.rec.recorded_energy
        return [k for k, v in g_new.items()
                if v <= 0.0 and (g_old is None or g_old.get(k, 1.0) > 0.0) and k not in done]

    def start(self, cur: Point) -> Stop | None:
        """Take the first contact state; events already crossed there are recorded at it."""
        self.cur, self.g_cur = cur, self.P.event_functions(cur.row)
        self.h = cur.d_bar
        self.restart = ("d", 1.0, 2.0 * cur.d_bar)
        crossed = self.new_crossings(None, self.g_cur)
        if crossed:
            stop = self.record(None, cur, crossed, self.g_cur)
            if isinstance(stop, _Switch):
                what = ("contact reached the shank" if stop.kind == R.SHANK_CONTACT
                        else "the hoop tension was already compressive")
                return Stop(stop.kind, cur.d_bar, f"{what} at first contact", cur.row)
            if stop is not None:
                return stop
        if self.dense:
            self.emit(cur.row, cur)
        return None

    def predict(self):
        """Control, direction, target value and guess of the next step."""
        cur, prev = self.cur, self.prev
        if prev is None:
            control, direction, dsig = self.restart
            target = cur.coordinate(control) + direction * dsig
            idx = pruned_mesh(cur.state)
            return control, direction, target, (cur.state.x[idx], cur.state.y[:, idx],
                                                full_params(cur))
        dd, dl = cur.d_bar - prev.d_bar, cur.l_bar - prev.l_bar
        control = "lambda_0" if abs(dl) > abs(dd) else "d"
        delta = dl if control == "lambda_0" else dd
        t = self.h / self.ds
        target = cur.coordinate(control) + t * delta
        until = self.P.until
        if control == "d" and until is not None and target > until and cur.d_bar < until:
            target = until  # land exactly on the requested end
        return control, (1.0 if delta > 0 else -1.0), target, blend(prev, cur, t)

    def step(self) -> Stop | None:
        """One continuation step: solve, locate what it crossed, accept it and size the next."""
        cur = self.cur
        control, direction, target, guess = self.predict()
        try:
            new = self.P.solve(control, target, *guess)
        except SolveFailure as exc:
            self.h *= 0.3
            c, dr, dsig = self.restart
            self.restart = (c, dr, dsig * 0.3)
            if self.h < 1e-9 or self.restart[2] < 1e-10:
                return Stop(R.SOLVER_FAILURE, cur.d_bar,
                            f"continuation step failed at d/(2 r0) = {cur.d_bar:.6g}: "
                            f"{exc.message}", dict(cur.row))
            return None
        err = predictor_error(guess, new)
        new_ds = math.hypot(new.d_bar - cur.d_bar, new.l_bar - cur.l_bar)
        g_new = self.P.event_functions(new.row)
        crossed = self.new_crossings(self.g_cur, g_new)
        if crossed:
            stop = self.record(cur, new, crossed, self.g_cur, control)
            if isinstance(stop, _Switch):
                return self.enter(stop, new, control, direction)
            if stop is not None:
                return stop
        if self.dense:
            self.emit(new.row, new)
        if self.P.wrinkled and not self.P.closing_watched \
                and ev.zone_width(new.row) > ev.UNWRINKLE_ARMED:
            self.P.closing_watched = True
            g_new = self.P.event_functions(new.row)
        self.prev, self.cur, self.g_cur = cur, new, g_new
        self.ds = new_ds if new_ds > 0 else (self.ds or 1e-6)
        fac = 0.9 * math.sqrt(self.target_err / max(err, 1e-12))
        self.h = min(new_ds * min(3.0, max(0.25, fac)), self.max_step)
        return None

    def enter(self, switch: _Switch, new: Point, control: str, direction: float) -> Stop | None:
        """A located event changes the model at ``switch.point``: go on with the four-region
        model (shank contact) or the zone model (wrinkling onset) from there.

        The first state of the new model sits just past the event (1e-4 of the step that crossed
        it; a shank 1e-3 phi_c1 long, or a zone ~sqrt of that step wide, in the guess), so no
        event can hide between the two models.
        """
        sw = switch.point
        g_sw = self.P.event_functions(sw.row)
        step = abs(new.coordinate(control) - self.cur.coordinate(control))
        dsig = 1e-4 * step
        target = sw.coordinate(control) + direction * dsig
        # the contact state is polished at the reporting tolerance, its mesh fit for that; the
        # path goes on at its own tolerance, so the switch to the shank starts on the path's
        # mesh (the refined one made the switch and the next steps 2-3 times dearer)
        x = self.cur.state.x if self.cur.state.x.size < sw.state.x.size else None
        to, what = {R.SHANK_CONTACT: (lambda *a: self.P.to_shank(*a, x), "entering contact with the shank"),
                    R.WRINKLING: (self.P.to_wrinkled, "opening the wrinkled zone"),
                    R.UNWRINKLING: (self.P.to_taut, "closing the wrinkled zone")}[switch.kind]
        try:
            new = to(sw, control, target)
        except SolveFailure as exc:
            return Stop(R.SOLVER_FAILURE, sw.d_bar, f"{what}: {exc.message}", dict(sw.row))
        g_new = self.P.event_functions(new.row)
        if switch.kind == R.UNWRINKLING:
            # the taut state next to a just-closed zone has a hoop tension ~0 (a zone 1e-5
            # wide has just gone): a new onset is a later sign change, not this one
            g_sw = dict(g_sw, **{R.WRINKLING: g_new[R.WRINKLING]})
        crossed = self.new_crossings(g_sw, g_new)
        if crossed:  # within 1e-4 of a step of the switch: recorded at that state
            stop = self.record(None, new, crossed, g_sw)
            if isinstance(stop, Stop):
                return stop
            if isinstance(stop, _Switch):  # the other switch, right after this one
                self.cur = new
                return self.enter(stop, new, control, direction)
        if self.dense:
            self.emit(new.row, new)
        self.prev, self.cur, self.g_cur = None, new, g_new
        # the next step has no secant yet (zero order): past the shank a tenth of the step that
        # met it (with 1e-3 of it, three or four steps went by before the path was under way
        # again); a newly opened or closed zone, whose model is singular at zero width, at 1e-3
        self.restart = (control, direction, 0.1 * step if switch.kind == R.SHANK_CONTACT
                        else 10.0 * dsig)
        return None

    def record(self, a: Point | None, b: Point, crossed, g_a, control: str = "d"):
        """Locate the events crossed between a and b and emit their rows in path order.

        Events are taken in the order a linear interpolation of their functions predicts.  Once
        a terminal event is located, an event whose function is still positive there crosses
        after the end of the run and is not located at all (no solve); the others are located
        inside the shortened bracket.  Shank contact shortens the bracket too: past it the
        three-region model does not hold.  ``a`` None: crossed before the first contact state,
        recorded there.  Returns the terminal :class:`Stop`, a :class:`_Switch` to the shank
        model, or None.
        """
        P = self.P
        end, located = b, []
        order = ev.crossing_order(crossed, g_a, P.event_functions(b.row))
        if a is not None:
            # past a change of model (the shank, a wrinkled zone opening or closing) this
            # model's states do not hold: located first, such an event ends the bracket and no
            # event beyond it is searched for in this model
            switches = (R.SHANK_CONTACT, R.WRINKLING, R.UNWRINKLING)
            order = [k for k in order if k in switches] + [k for k in order if k not in switches]
        for key in order:
            if a is None:
                located.append((key, None, b))
                continue
            if end is not b and P.event_functions(end.row)[key] > 0.0:
                continue  # crosses after the terminal event already located
            try:
                loc = Locator(P, a, end, key, control, self.tol)
                sig = loc.root()
                pt = loc.loose(sig)
            except (SolveFailure, ValueError, ZeroDivisionError) as exc:
                return Stop(R.SOLVER_FAILURE, a.d_bar, f"locating {key}: {exc}", dict(a.row))
            located.append((key, (loc, sig), pt))
            if ev.is_terminal(key, self.stop_on_energy) or key == R.UNWRINKLING:
                end = pt  # past it the run ends, or another model holds
        sgn = 1.0 if a is None or b.coordinate(control) > a.coordinate(control) else -1.0
        located.sort(key=lambda t: sgn * t[2].coordinate(control))
        # polished at the reporting tolerance in path order, as far as the run gets: an event
        # past the stop or past a change of model (where this model's states no longer hold)
        # is never reported, so never polished
        for key, found, pt in located:
            if found is not None:
                loc, sig = found
                try:
                    pt = loc.polish(sig)
                except (SolveFailure, ValueError, ZeroDivisionError) as exc:
                    return Stop(R.SOLVER_FAILURE, a.d_bar, f"locating {key}: {exc}", dict(a.row))
            out = self.emit_event(key, pt)
            if out is not None:
                return out
        return None

    def emit(self, row: dict, pt: Point) -> None:
        """Emit a row and keep its state (:meth:`densify` solves between them)."""
        self.rec.emit(row, pt.state)
        self.states[id(row)] = pt

    def densify(self, passes: int = 2) -> None:
        """Add rows where the drawn curves would show their chords (:mod:`.densify`).

        Rows are added between two states of one model (not across a switch to the shank or
        to or from a wrinkled zone), evenly in the control parameter of that stretch of path,
        each a solve at the path tolerance from the two neighbours' blend.  A row whose event
        function is below zero while both neighbours' are above means the path stepped over an
        event and back: it is kept, and the run says so in a warning.
        """
        P, rec = self.P, self.rec
        model = (P.shank, P.wrinkled, P.closing_watched)
        try:
            for _ in range(passes):
                added = []
                for i, k in densify.inserts(rec.rows):
                    a = self.states.get(id(rec.rows[i]))
                    b = self.states.get(id(rec.rows[i + 1]))
                    if a is None or b is None or _model(a) != _model(b):
                        continue
                    added.append((i, self._between(a, b, k)))
                if not any(pts for _, pts in added):
                    break
                for i, pts in reversed(added):
                    for pt in reversed(pts):
                        rec.insert(i + 1, pt.row, pt.state)
                        self.states[id(pt.row)] = pt
        finally:
            P.shank, P.wrinkled, P.closing_watched = model

    def _between(self, a: Point, b: Point, k: int) -> list[Point]:
        """k states evenly spaced between a and b (fewer if a solve fails)."""
        P = self.P
        dd, dl = b.d_bar - a.d_bar, b.l_bar - a.l_bar
        control = "lambda_0" if abs(dl) > abs(dd) else "d"
        sa, sb = a.coordinate(control), b.coordinate(control)
        P.shank, P.wrinkled = _model(a)
        g_a, g_b = P.event_functions(a.row), P.event_functions(b.row)
        out = []
        for j in range(1, k + 1):
            sig = sa + j * (sb - sa) / (k + 1)
            # on the coarser of the two meshes (an event row next to a path row is refined)
            lo, hi = (a, b) if a.state.x.size >= b.state.x.size else (b, a)
            s_lo, s_hi = lo.coordinate(control), hi.coordinate(control)
            try:
                pt = P.solve(control, sig, *blend(lo, hi, (sig - s_hi) / (s_hi - s_lo)))
            except SolveFailure:
                continue
            for key, g in P.event_functions(pt.row).items():
                if g <= 0.0 < min(g_a.get(key, 1.0), g_b.get(key, 1.0)):
                    self.rec.warnings.append(
                        f"{key}: its function is below zero at d/(2 r0) = {pt.d_bar:.6g}, "
                        f"between two path states above it ({a.d_bar:.6g}, {b.d_bar:.6g}): "
                        "the path stepped over that event and back (not located)")
            out.append(pt)
        return out

    def emit_event(self, key: str, pt: Point):
        """Emit the row of a located event; a :class:`Stop` or :class:`_Switch` if it ends the
        run or changes the model."""
        rec = self.rec
        kind, _, sub = key.partition(":")
        row = dict(pt.row)
        if kind == "profile":
            rec.profiles[self.P.profiles_at[int(sub)]] = profile(pt.state)
            row["event"] = "profile"
            self.emit(row, pt)
            return None
        if kind == R.END_REACHED:
            row["event"] = R.END_REACHED
            self.emit(row, pt)
            return Stop(R.END_REACHED, pt.d_bar, ev.STOP_TEXT[R.END_REACHED], row)
        formula = sub or None
        if kind == R.ENERGY_FAILURE:
            rec.recorded_energy.add(key)
        terminal = ev.is_terminal(key, self.stop_on_energy, self.stop_at_shank)
        if kind == R.WRINKLING and self.P.wrinkling == "relax":
            if row["min_meridional_tension"] <= row["min_hoop_tension"]:
                kind = R.SLACK_MERIDIAN  # the meridian, not the hoop, lost its tension
            else:
                terminal = False
        row["event"] = kind if formula is None else f"{kind}:{formula}"
        rec.events.append(Event(kind, pt.d_bar, formula, terminal, False, row))
        self.emit(row, pt)
        if kind in (R.SHANK_CONTACT, R.WRINKLING, R.UNWRINKLING) and not terminal:
            return _Switch(pt, kind)
        if terminal:
            return Stop(kind, pt.d_bar, ev.STOP_TEXT.get(kind, kind), row)
        return None


def _unstable_sphere_note(material: Material, r0: float, pressure: str) -> str:
    """Why first contact may fail: under a fixed pressure a sphere inflated past the
    inflation-pressure maximum is on the falling branch of p(r0), unstable, and the permeable
    problem is singular or has no nearby indented state.  "" where that does not apply."""
    if pressure != "constant" or material.J_limit is None:
        return ""
    from .critical import pressure_maximum

    r0_max = float(pressure_maximum(material.J_limit)[0])
    if r0 <= r0_max:
        return ""
    return (f"; r0 = {r0:g} lies beyond the inflation-pressure maximum r0 = {r0_max:.6g} "
            f"(J0 = {material.J_limit:g}), where a sphere held at fixed pressure is unstable")


def run_indentation(material: Material, *, r0: float, rho: float, pressure: str = "volume",
                    until: float | None = None, stop_on_energy: bool | str = False,
                    profiles_at: Sequence[float] = (), tol: float = 1e-6,
                    on_state: Callable[[dict], None] | None = None,
                    path_tol: float | None = None, dense: bool = True, max_nodes: int = 20000,
                    first_d_bar: float = 1e-4, max_steps: int = 2000,
                    stop_at_shank: bool = False, keep_states: bool = False,
                    wrinkling: str = "relax") -> IndentResult:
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
    stop_on_energy : bool or {"corrected", "thesis"}
        End at energy failure as the thesis does, under the given E_p formula (True: the
        corrected one).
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
    keep_states : bool
        Keep each row's converged :class:`~membrane_cli.core.bvp.State` in ``result.states``
        (memory only, no solve), so profiles can be evaluated afterwards at any computed state
        (:func:`~membrane_cli.core.bvp.profile`) or solved between two of them.
    wrinkling : {"relax", "stop"}
        At wrinkling onset (hoop tension zero, located and recorded as ``wrinkling``): go on
        with a hoop-wrinkled zone (tension-field theory) to the first terminal stop, or end
        the run there.  A meridional tension reaching zero ends a ``relax`` run as
        ``slack_meridian``.
    """
    path_tol = tol if path_tol is None else path_tol
    P = Continuation(material, r0, rho, pressure, path_tol, max_nodes, until, profiles_at,
                     wrinkling=wrinkling)
    rec = PathRecord(on_state, profiles_at, keep_states)

    def result(stop: Stop) -> IndentResult:
        return rec.result(stop, params=dict(J0=material.J_limit, rho=rho, r0=r0,
                                            pressure=pressure, material=material.name, tol=tol,
                                            path_tol=path_tol, wrinkling=wrinkling),
                          E_p=P.E_p, E_p_thesis=P.E_p_thesis, p0=P.p0,
                          timings=dict(solve_s=P.solve_time, measure_s=P.measure_time,
                                       n_solves=P.n_solves))

    # d = 0: the inflated sphere, and the events it already meets
    row0 = P.sphere_row()
    stop = sphere_events(row0, P.event_functions(row0), stop_on_energy, rec.events,
                         rec.recorded_energy)
    rec.emit(row0)
    if stop is not None:
        return result(stop)

    beyond = _unstable_sphere_note(material, r0, pressure)
    if beyond:
        rec.warnings.append("constant pressure" + beyond)
    try:
        first = P.first_contact(min(first_d_bar, until) if until else first_d_bar)
    except SolveFailure as exc:
        return result(Stop(R.SOLVER_FAILURE, 0.0, f"first contact: {exc.message}{beyond}",
                           dict(row0)))
    run = _Run(P, rec, tol=tol, dense=dense, stop_on_energy=stop_on_energy,
               stop_at_shank=stop_at_shank, max_steps=max_steps)
    stop = run.start(first)
    n_step = 0
    while stop is None:
        n_step += 1
        if n_step > max_steps:
            stop = Stop(R.SOLVER_FAILURE, run.cur.d_bar, f"step limit {max_steps} reached",
                        dict(run.cur.row))
            break
        stop = run.step()
    if dense:
        run.densify()
    return result(stop)
