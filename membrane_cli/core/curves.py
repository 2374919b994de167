"""Failure events as curves in the inflation r0: one (J0, rho) of a failure map at a time.

For fixed J0 and rho each event of the indentation path (local failure, energy failure under
either E_p, wrinkling onset, shank contact, contact loss, bottoming out, ...) is a curve in the
(r0, d/(2 r0)) plane.  A point on it is the state of the event itself: the path's own event
condition with the path's control parameter as the unknown, solved by the same collocation
problem the path solves (:meth:`~membrane_cli.core.continuation.Continuation.solve`), as
continuation packages (AUTO-07p, BifurcationKit.jl) follow a fold in a second parameter:

* local failure at the pole: lam(0) = sqrt(J0) prescribed, the tip height unknown, one solve
  (``Problem(control="lambda_0")``); off the pole, the root of 1 - max J / J0 in lam(0);
* a fold of the path in d (``limit_point``): the largest d over lam(0), by parabolas through
  three states at prescribed lam(0) (:func:`locate_fold_mark`);
* every other event: the root of its event function (:mod:`.events`) in the control the path
  located it in (d, or lam(0) near local failure), by secant steps from a predicted root, each
  step one solve warm-started from the previous one.

Each curve is followed in r0 by natural-parameter continuation with a secant predictor (the
event's state and control value extrapolated from the two previous r0 on the newer mesh), from
the event states of a path computed once (the *anchor*: :func:`run_indentation` with its
states kept; a coarse path's, whose events are then located again at the reporting tolerance
at the anchor's own r0, or a path's at that tolerance).

Symbols: r0 inflation r0/R, rho indenter radius rho/R, J0 Varga parameter (2.117), d_bar =
d/(2 r0), l_bar = lam(0)/r0 (the path's two control coordinates, ``Point.coordinate``).

Certification
-------------
The lowest curve is the path's answer only where the path meets the same events in the same
order.  A case computed from curves is *certified* when (i) every event of the anchor's
sequence was solved, (ii) they keep the anchor's order along the path with a margin
:data:`ORDER_MARGIN` in d/(2 r0), (iii) at each located state every event function that has not
been met yet is > 0 (nothing else crossed first), (iv) no event sits below the path's first
contact displacement (the path records such an event at its first state, not at its root), and
(v) where the case ends at a fold after a switch of model, the path still rises in d at the
switch (:func:`rises`).
A case that fails any of these is walked by the path method from the last event of its
certified beginning (:func:`tail_case`: the anchor's sequence changed after that event, and
the walk meets what the path meets from there); where nothing before the change is certified,
or the walk ends where the path's own stop depends on the steps that led there, the case
becomes a new anchor of the following cases: decided from its own coarse path, or by the path
method from first contact (a *fallback*; :mod:`membrane_cli.core.curve_map`, which adds the
coarse paths that check the ends of each stretch of certified cases).

Bottoming out with the indenter's tip at the support is the line d/(2 r0) = 1, but no sign at
the tip's state shows an overlap of the free membrane on the way there, so the stretch of path
from the last located event to the support is walked (:func:`tail_to_tip`; from a switch of
model, in the next model), and must meet the tip and nothing else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import events as ev
from . import results as R
from .bvp import SolveFailure, pruned_mesh
from .continuation import MAX_NODES, path_tol_cap, run_indentation
from .guesses import blend, full_params
from .path_run import FOLD_NOISE, LAST_STATE, MAX_STEP, PathRun, Switch, Unresolved
from .path_state import Continuation
from .point import Point
from .materials import Material
from .results import Event, IndentResult, PathRecord, Stop

#: least gap in d/(2 r0) between two consecutive events of a certified case: closer than this
#: the path's order of the two (and a tie between local and energy failure) is not decided by
#: the curves' state alone; 1e-6 is the agreement the map promises
ORDER_MARGIN = 1e-6
#: marks of a curve its next root is predicted from (:func:`_predict`: a parabola in r0 through
#: three, a line through two)
PREDICT_MARKS = 3
#: secant steps of one event root (a predicted root from the neighbouring r0 is ~1e-5 off and
#: the steps converge superlinearly: two or three solves)
MAX_SECANT = 12
#: relative step below which a bracketed root is taken as converged (:func:`_past_the_kink`; the
#: path's own polish stops at 1e-11)
ROOT_STEP = 1e-11
#: relative secant step below which a root is taken as converged, in units of the reporting
#: tolerance (:func:`_secant`): a state at tol scatters by ~1e-3 tol in d (PathRun's FOLD_NOISE),
#: and a smaller step chases that noise.  Measured at tol 1e-6 (J0 15, rho 0.5; J0 5, rho 1;
#: J0 10, rho 0.2 at r0 step 0.01): with 1e-11 the secant iterated until a step fell below it
#: by chance (energy failure's function scatters by ~1e-9); with 1e-3 tol, 4 % fewer solves,
#: every event within 8e-9 of before
SECANT_STEP = 1e-3
#: least distance (relative to the control) of the iterate whose chord to the root is the slope
#: :func:`_secant` returns
SLOPE_SPAN = 1e-6
#: events whose crossing does not change the path (energy failure is not terminal on a map)
PASSIVE = ("energy_failure:corrected", "energy_failure:thesis")
#: event functions that stay flat up to their root (bottoming out: the clearance of the
#: membrane pinched between cap and support is ~0 until it overlaps by GAP_SLACK), found by a
#: bracket when secant steps fail
FLAT = (R.BOTTOMED_OUT,)
#: keys of the event functions that never enter a signature (requested displacements)
_IGNORED = (R.END_REACHED,)


class NotCertified(Exception):
    """The curves do not decide this case: the path method must."""


class Walked(NotCertified):
    """A walk to the tip (:func:`tail_to_tip`) that met more than the tip: the walk from
    ``start`` (its record ``rec`` and stop ``stop``) is kept for :func:`tail_case`."""

    def __init__(self, message: str, start, rec, stop):
        super().__init__(message)
        self.start, self.rec, self.stop = start, rec, stop


@dataclass
class Mark:
    """One event of a case: its event-function key, the model it was met in, its state.

    ``point`` is None for an event the inflated sphere already meets (d = 0).  ``slope`` is the
    event function's derivative in the control at the root (the next r0's first secant step).
    """

    key: str
    kind: str
    formula: str | None
    model: tuple[bool, bool] = (False, False)  # (shank, wrinkled)
    control: str = "d"
    point: Point | None = None
    slope: float | None = None

    @property
    def d_bar(self) -> float:
        return 0.0 if self.point is None else float(self.point.d_bar)

    @property
    def sig(self) -> float:
        return self.point.coordinate(self.control)


@dataclass
class Case:
    """The events of one case, in path order, its stop and how it was decided."""

    r0: float
    marks: list[Mark]
    stop: Stop
    method: str  # "path" or "curve"
    n_solves: int
    result: IndentResult | None = None  # the path's result (method "path")
    curvable: bool = True  # its marks can seed curves (every event's state is known)
    why: str = ""  # why a curve case was not certified (the fallback's reason)
    #: a new anchor from its own coarse path (curve_map._anchored_case), which met its events
    anchored: bool = False

    def signature(self) -> tuple:
        return tuple(m.key for m in self.marks) + (self.stop.reason,)

    def mark(self, key: str) -> Mark | None:
        return next((m for m in self.marks if m.key == key), None)


def event_key(e: Event, wrinkled_state: bool) -> str:
    """The event function behind an event: ``kind[:formula]``; a slack meridian met in the taut
    model is the wrinkling function's root (:meth:`_Run.emit_event` names it by which tension
    vanished)."""
    if e.kind == R.SLACK_MERIDIAN and not wrinkled_state:
        return R.WRINKLING
    return e.kind if e.formula is None else f"{e.kind}:{e.formula}"


def path_case(material: Material, r0: float, rho: float, *, tol: float, path_tol: float,
              wrinkling: str) -> Case:
    """The path method's case (:func:`run_indentation`), with its event states as marks."""
    res = run_indentation(material, r0=r0, rho=rho, pressure="volume", tol=tol,
                          path_tol=path_tol, dense=False, keep_states=True, wrinkling=wrinkling)
    n = int(res.timings.get("n_solves", 0))
    marks, curvable = _recorded_marks(r0, res.events, res.rows, res.states or [], res.stop)
    return Case(r0, marks, res.stop, "path", n, res, curvable)


def _recorded_marks(r0: float, events: list[Event], rows: list[dict], states: list, stop: Stop):
    """The marks of the events a path recorded (``rows`` and ``states``: its event rows, in
    order), and whether they can seed curves (every event on the path has its state, and the
    stop is the last event, a terminal one)."""
    marks, curvable = [], stop.reason != R.SOLVER_FAILURE
    located = [(row, st) for row, st in zip(rows, states) if st is not None]
    on_path = [e for e in events if not e.before_indentation]
    if len(located) != len(on_path):
        curvable = False  # an event without its own state: nothing to start a curve from
    for e in events:
        marks.append(Mark(event_key(e, False), e.kind, e.formula))
    if curvable:
        marks = [m for m, e in zip(marks, events) if e.before_indentation]
        for e, (row, st) in zip(on_path, located):
            pr = st.problem
            marks.append(Mark(event_key(e, pr.wrinkled), e.kind, e.formula, (pr.shank, pr.wrinkled),
                              row.get("continuation", "d"),
                              Point(st, row, float(e.d_bar), st.lam0 / r0)))
    if curvable and (not events or stop.reason != events[-1].kind or not events[-1].terminal):
        curvable = False  # a stop that is not a located event (step limit, ...)
    if stop.reason == R.UNSTABLE_SPHERE:
        curvable = False  # an unstable sphere: no state for a curve to follow
    return marks, curvable


@dataclass
class Group:
    """The curves of one (J0, rho): the material, the tolerances and the solve count."""

    material: Material
    rho: float
    tol: float
    wrinkling: str
    n_solves: int = 0
    #: the tolerance of a tail path's steps (:func:`tail_to_tip`; the map's ``path_tol``)
    path_tol: float = 1e-2
    #: a curve's state is a warm start from its neighbour's: one that does not converge on
    #: 1000 nodes (states at tol 1e-6 take 130-300) is given up quickly and the path decides
    max_nodes: int = 1000

    @property
    def J0(self) -> float:
        return float(self.material.J_limit)

    def continuation(self, r0: float) -> Continuation:
        return Continuation(self.material, r0, self.rho, "volume", self.tol, self.max_nodes,
                            wrinkling=self.wrinkling)

    def coarse_tol(self, r0: float) -> float:
        """The tolerance of a coarse path and of a walk at ``r0``: the map's path tolerance, capped
        as every path's is in proportion to the inflation strain (:func:`path_tol_cap`)."""
        return min(self.path_tol, path_tol_cap(self.tol, r0))

    def take_solves(self, P: Continuation) -> None:
        """Add ``P``'s solves to the group's count and reset P's (P is reused for the next root)."""
        self.n_solves += P.n_solves
        P.n_solves = 0

    def functions(self, P: Continuation, pt: Point, model: tuple[bool, bool]) -> dict:
        """Every event function at ``pt`` in ``model`` (the zone's closing always watched)."""
        P.shank, P.wrinkled = model
        P.closing_watched = model[1]
        return {k: v for k, v in P.event_functions(pt.row).items() if k not in _IGNORED}


def _history(history: list[Case], key: str, model) -> list[Mark]:
    """The marks of ``key`` in ``model`` at the last PREDICT_MARKS r0 that have it, one after the
    other (oldest first)."""
    out = []
    for c in reversed(history):
        m = c.mark(key)
        if m is None or m.point is None or m.model != model:
            break
        out.insert(0, m)
        if len(out) == PREDICT_MARKS:
            break
    return out


def _predict(prev: list[Mark], r0s: list[float], r0: float, fixed: float | None):
    """Guess (x, y, params), control value and event-function slope at ``r0`` from the curve's
    last marks ``prev`` at ``r0s``: the state extrapolated linearly from the last two (on the newer
    mesh), the control value through the last three (a parabola in r0) and the slope linearly.

    The parabola is kept where its correction of the line is less than the line's own move from
    the last root (near a curve's steep end a parabola can overshoot more than the line).
    Measured at J0 15, rho 0.5, r0 step 0.01: the line misses shank contact's lam(0)/r0 by ~6e-4,
    the parabola by ~6e-6, and its secant then takes 3-4 solves instead of 5.
    """
    b = prev[-1]
    if len(prev) == 1:
        st = b.point.state
        return (st.x, st.y, full_params(b.point)), (b.sig if fixed is None else fixed), b.slope
    a = prev[-2]
    t = (r0 - r0s[-1]) / (r0s[-1] - r0s[-2])
    slope = b.slope
    if a.slope is not None and b.slope is not None and math.isfinite(a.slope * b.slope) \
            and a.slope * b.slope > 0.0:
        slope = b.slope + t * (b.slope - a.slope)
        slope = slope if slope * b.slope > 0.0 else b.slope
    sig = fixed if fixed is not None else extrapolate([m.sig for m in prev], r0s, r0)
    return blend(a.point, b.point, t), sig, slope


def extrapolate(sigs: list[float], r0s: list[float], r0: float) -> float:
    """A curve's control value at ``r0`` from its values ``sigs`` at ``r0s`` (two or more): the
    parabola through the last three, or the line through the last two where the parabola's
    correction of the line exceeds the line's own move from the last value (:func:`_predict`)."""
    (r2, r3), (s2, s3) = r0s[-2:], sigs[-2:]
    line = s3 + (r0 - r3) * (s3 - s2) / (r3 - r2)
    if len(sigs) < 3:
        return line
    r1, s1 = r0s[-3], sigs[-3]
    quad = (s1 * (r0 - r2) * (r0 - r3) / ((r1 - r2) * (r1 - r3))
            + s2 * (r0 - r1) * (r0 - r3) / ((r2 - r1) * (r2 - r3))
            + s3 * (r0 - r1) * (r0 - r2) / ((r3 - r1) * (r3 - r2)))
    return quad if abs(quad - line) <= abs(line - s3) else line


_CONTROL_TEXT = {"d": "d/(2 r0)", "lambda_0": "lam(0)/r0"}


def in_range(control: str, value: float) -> bool:
    """Is ``value`` of the path's control a physical state: 0 < d/(2 r0) <= 1 (in contact, the
    indenter not below the support), lam(0)/r0 > 0?  A secant step outside it is not solved:
    such solves fail, and slowly (measured on the step-0.005 thesis grid: 33 of them at d < 0,
    d > 1 or lam(0) < 0, 8.6 s of 305 s of solves, up to 0.6 s each, every one a failure)"""
    if not math.isfinite(value):
        return False
    return 0.0 < value <= 1.0 if control == "d" else value > 0.0


def locate_mark(G: Group, P: Continuation, m: Mark, prev: list[Mark], r0s: list[float]) -> Mark:
    """The state of event ``m`` at ``P.r0``, continued from its marks ``prev`` at ``r0s``.

    Local failure with the maximum of J at the pole is one solve at lam(0) = sqrt(J0); every
    other event (and local failure off the pole) is the root of its event function in the
    control it was located in, by secant steps.  Raises :class:`NotCertified`.
    """
    r0 = P.r0
    if m.key == R.LIMIT_POINT:
        try:
            return locate_fold_mark(G, P, m, prev, r0s)
        finally:
            G.take_solves(P)
    pole = m.key == R.LOCAL_FAILURE and m.control == "lambda_0" \
        and prev[-1].point.row.get("phi_J_max_bar", 1.0) == 0.0
    fixed = math.sqrt(G.J0) / r0 if pole else None
    guess, sig0, slope0 = _predict(prev, r0s, r0, fixed)
    guess_tol = _guess_tol(prev)
    solved: dict[float, Point] = {}

    def f(sig: float) -> float:
        if not in_range(m.control, sig):
            raise NotCertified(f"{m.key} at r0 = {r0:.9g}: the root's iterate left the physical states "
                               f"({_CONTROL_TEXT[m.control]} = {sig:.6g})")
        if solved:
            near = solved[min(solved, key=lambda v: abs(v - sig))]
            g, g_tol = (near.state.x, near.state.y, full_params(near)), near.state.tol
        else:
            g, g_tol = guess, guess_tol
        P.shank, P.wrinkled = m.model
        try:
            solved[sig] = P.solve(m.control, sig, *g, guess_tol=g_tol)
        except SolveFailure as exc:
            raise NotCertified(f"{m.key} at r0 = {r0:.9g}: {exc.message}") from None
        return G.functions(P, solved[sig], m.model)[m.key]

    try:
        edge = (_at_cap_equator(G, P, m, guess, guess_tol) if m.key == R.SHANK_CONTACT and not m.model[0]
                else None)
        if edge is not None:
            # the secant goes on from the equator's state where its function is not yet ~0
            sig0 = edge.coordinate(m.control)
            solved[sig0] = edge
            g0 = G.functions(P, edge, m.model)[m.key]
        else:
            g0 = f(sig0)
        if (pole or edge is not None) and abs(g0) <= 1e-12:
            sig, slope = sig0, slope0
        else:
            try:
                sig, slope = _secant(f, sig0, g0, slope0, SECANT_STEP * G.tol)
            except NotCertified:
                if m.key not in FLAT:
                    raise
                # a function flat before its root (the clearance of a pinched membrane stays ~0
                # until it overlaps): secant steps overshoot, a bracket does not
                solved = {sig0: solved[sig0]}
                # the bracket starts at a tenth of how far the predicted root moved since the last
                # r0 (a fine r0 grid predicts it closely, and each halving of the bracket is a
                # solve); from one state only (no secant yet) at 1e-3 of the control
                moved = abs(sig0 - prev[-1].sig)
                h0 = max(0.1 * moved, 1e-7 * max(abs(sig0), 1e-3)) if len(prev) > 1 and moved > 0.0 \
                    else 1e-3 * max(abs(sig0), 1e-3)
                sig, slope = _bracketed(f, sig0, g0, h0), None
    finally:
        G.take_solves(P)
    return Mark(m.key, m.kind, m.formula, m.model, m.control, solved[sig], slope)


def _guess_tol(prev: list[Mark]) -> float:
    """The tolerance the states of a curve's predicted guess were converged at (a coarse path's
    events anchor a case at their path tolerance, :func:`~.curve_map._anchored_case`): a warm
    solve's Newton is judged against it (:meth:`~.path_state.Continuation.solve`)."""
    return max(m.point.state.tol for m in prev[-2:])


def _at_cap_equator(G: Group, P: Continuation, m: Mark, guess, guess_tol: float) -> Point | None:
    """Shank contact at ``P.r0`` in one solve: the three-region state with the contact edge at
    the cap's equator and the tip height unknown (``control="cap_equator"``), from the curve's
    predicted state ``guess``.  None where that solve fails (the secant steps then decide).

    The shank function is the solve's own boundary condition there, so its root is the state
    itself, where the secant in the path's control took 2-5 solves (measured on the step-0.005
    thesis grid, J0 10, rho 0.5: 74 roots, 212 solves)."""
    P.shank, P.wrinkled = m.model
    try:
        return P.solve("cap_equator", 0.0, *guess, guess_tol=guess_tol)
    except SolveFailure:
        return None


#: a fold's three first states lie this far apart in lam(0)/r0 (relative), at least: the
#: fold's d is quadratic in lam(0) over ~1e-2 around it (J0 15, rho 0.01-0.2), so the parabola
#: through them already lands within ~1e-4 of the vertex
FOLD_SPREAD = 2e-3
#: moves of the three states towards larger d before a fold is given up to the path
FOLD_SHIFTS = 6


def locate_fold_mark(G: Group, P: Continuation, m: Mark, prev: list[Mark], r0s: list[float]) -> Mark:
    """The fold of the path in d (``limit_point``: the largest d over lam(0)) at ``P.r0``: three
    states at prescribed lam(0) around the fold's predicted lam(0), shifted towards larger d
    until the middle one is the largest, then the path's own successive parabolas
    (:func:`~membrane_cli.core.locate.locate_fold`) at the reporting tolerance.

    The fold is no event function's root, so :func:`certify` checks it as the path would meet
    it: every event function is > 0 at the fold (nothing ends the path before it), and the
    stretch's coarse path must stop at a fold too.  Raises :class:`NotCertified`.
    """
    from .locate import locate_fold

    r0 = P.r0
    P.shank, P.wrinkled = m.model
    guess, l_mid, _ = _predict(prev, r0s, r0, None)
    moved = abs(l_mid - prev[-1].point.l_bar) if len(prev) > 1 else 0.0
    h = max(FOLD_SPREAD * l_mid, 0.5 * moved)
    pts: dict[float, Point] = {}

    def at(l: float) -> Point:
        if not in_range("lambda_0", l):
            raise NotCertified(f"limit_point at r0 = {r0:.9g}: the fold's states left the physical ones "
                               f"(lam(0)/r0 = {l:.6g})")
        if l not in pts:
            if pts:
                near = pts[min(pts, key=lambda v: abs(v - l))]
                g, g_tol = (near.state.x, near.state.y, full_params(near)), near.state.tol
            else:
                g, g_tol = guess, _guess_tol(prev)
            try:
                pts[l] = P.solve("lambda_0", l, *g, max_nodes=G.max_nodes, guess_tol=g_tol)
            except SolveFailure as exc:
                raise NotCertified(f"limit_point at r0 = {r0:.9g}: {exc.message}") from None
        return pts[l]

    lo, mid, hi = (at(l) for l in (l_mid, l_mid - h, l_mid + h))
    lo, mid, hi = sorted((lo, mid, hi), key=lambda q: q.l_bar)
    for _ in range(FOLD_SHIFTS):
        if mid.d_bar >= max(lo.d_bar, hi.d_bar):
            break
        # d still rises towards one end: the fold moved further than predicted (from one
        # state only, J0 15, rho 0.01: 3 % of lam(0) per 0.05 of r0, 14 spacings).  d is
        # quadratic in lam(0) there, so the three states' parabola's vertex is the next centre
        # (a jump of at most 8 spacings; towards the larger end where the parabola is convex)
        (l1, d1), (l2, d2), (l3, d3) = ((q.l_bar, q.d_bar) for q in (lo, mid, hi))
        den = (l2 - l1) * (d2 - d3) - (l2 - l3) * (d2 - d1)
        towards = 1.0 if d3 > d1 else -1.0
        lv = l2 - 0.5 * ((l2 - l1) ** 2 * (d2 - d3) - (l2 - l3) ** 2 * (d2 - d1)) / den if den else l2
        if den == 0.0 or (lv - l2) * towards <= 0.0:
            lv = l2 + 8.0 * h * towards
        lv = l2 + max(min(lv - l2, 8.0 * h), -8.0 * h)
        lo, mid, hi = (at(l) for l in (lv - h, lv, lv + h))
    else:
        raise NotCertified(f"limit_point at r0 = {r0:.9g}: no largest d within {FOLD_SHIFTS} shifts "
                           "(the fold has left the predicted neighbourhood, or gone)")
    try:
        f = locate_fold(P, [lo, mid, hi], G.tol)
    except SolveFailure as exc:
        raise NotCertified(f"limit_point at r0 = {r0:.9g}: {exc.message}") from None
    return Mark(m.key, m.kind, m.formula, m.model, "lambda_0", f, None)


def _secant(f, x0: float, g0: float, slope: float | None, xtol: float) -> tuple[float, float]:
    """Root of f from x0 (f(x0) = g0): secant steps, the first with ``slope`` if known, until a
    step is below ``xtol`` relative to x0.

    Returns the root and the slope of f there, for the next r0's first step: the chord from the
    root to the nearest iterate at least SLOPE_SPAN away (relative), not the last secant's: the
    last two iterates lie ~1e-8 apart, where the function's noise at tol 1e-6 (~1e-11) makes
    their slope ~0.5 % off (J0 15, rho 0.5, shank contact), and the next first step misses by as
    much.
    """
    scale = max(abs(x0), 1e-3)
    seen = [(x0, g0)]
    if slope is None or not math.isfinite(slope) or slope == 0.0:
        x1 = x0 + 1e-6 * scale
        g1 = f(x1)
        if g1 == g0:
            raise NotCertified("the event function does not change with the control")
        slope, x0, g0 = (g1 - g0) / (x1 - x0), x1, g1
        seen.append((x0, g0))
    for _ in range(MAX_SECANT):
        step = -g0 / slope
        if abs(g0) <= 1e-13 or abs(step) <= xtol * scale:
            far = [(x, g) for x, g in seen if abs(x - x0) >= SLOPE_SPAN * scale]
            if far:
                x, g = min(far, key=lambda t: abs(t[0] - x0))
                slope = (g - g0) / (x - x0)
            return x0, slope
        x1 = x0 + step
        g1 = f(x1)
        if g1 != g0:
            slope = (g1 - g0) / (x1 - x0)
        x0, g0 = x1, g1
        seen.append((x0, g0))
    raise NotCertified(f"no converged root after {MAX_SECANT} secant steps")


def _bracketed(f, x0: float, g0: float, h0: float) -> float:
    """Root of f near x0 (f(x0) = g0) by a bracket grown from x0 on both sides (from h0, by 4 each
    time), then :func:`_past_the_kink`."""
    scale = max(abs(x0), 1e-3)
    h = h0
    for k in range(8):
        h = h0 * 4.0**k
        for x1 in (x0 + h, x0 - h):
            try:
                g1 = f(x1)
            except NotCertified:
                continue
            if g1 * g0 <= 0.0:
                return _past_the_kink(f, (x0, g0), (x1, g1), scale)
    raise NotCertified(f"no sign change of the event function within {h:.3g} of {x0:.9g}")


def _past_the_kink(f, a: tuple[float, float], b: tuple[float, float], scale: float) -> float:
    """Root in the bracket [a, b] (points (x, f)) of a function flat before a kink and smooth after
    it: bisection until the positive end is below half the plateau (on the smooth part), then
    Illinois, which on the kink itself crawls (40-100 solves per root, measured)."""
    (lo, g_lo), (hi, g_hi) = (a, b) if a[1] > 0.0 else (b, a)
    plateau = g_lo
    for _ in range(40):
        # ROOT_STEP: the path's own polish stops there too (the state's scatter is ~1e-9 in d)
        if g_lo < 0.5 * plateau or abs(hi - lo) <= ROOT_STEP * scale:
            break
        mid = 0.5 * (lo + hi)
        g_mid = f(mid)
        if g_mid > 0.0:
            lo, g_lo = mid, g_mid
        else:
            hi, g_hi = mid, g_mid
    return ev.illinois(f, lo, g_lo, hi, g_hi, xtol=ROOT_STEP * scale, ftol=1e-12)


def at_tip(m: Mark) -> bool:
    """Bottoming out with the tip at the support (not the membrane pinched elsewhere)."""
    return (m.key == R.BOTTOMED_OUT and m.point is not None
            and m.point.row["h_d"] <= m.point.row["min_gap"] + ev.GAP_SLACK)


#: events after which the path goes on in another model (PathRun.enter)
SWITCHES = (R.SHANK_CONTACT, R.WRINKLING, R.UNWRINKLING)
#: steps of a tail path at most (a whole path takes 40-90)
TAIL_STEPS = 400
#: a tail path's first step, in d/(2 r0), from the event it starts at (zero order: the event's
#: own state is the guess; the path's steps there are about MAX_STEP long)
TAIL_FIRST_STEP = 0.4 * MAX_STEP


def _walk_from(G: Group, r0: float, marks: list[Mark], start: Mark) -> tuple[PathRecord, Stop | None]:
    """The path method from ``start``'s state (the last event located by the curves, ``marks``
    those located up to it) on to the path's end: at the map's path tolerance, every event
    function watched as the path watches it, events located at the reporting tolerance.  From
    a switch of model (shank contact, a wrinkled zone opening or closing) the walk enters the
    next model first, as the path does.  Returns the walk's record (its events' rows and
    states) and its stop (None: no stop within TAIL_STEPS); raises :class:`NotCertified` for
    a stop the path tolerance does not resolve (the path method repeats a run tighter)."""
    # the path method's own path tolerance and node cap
    P = Continuation(G.material, r0, G.rho, "volume", G.coarse_tol(r0), MAX_NODES, wrinkling=G.wrinkling)
    P.shank, P.wrinkled = start.model
    P.closing_watched = start.model[1]
    rec = PathRecord(keep_states=True)
    rec.recorded_energy.update(m.key for m in marks if m.kind == R.ENERGY_FAILURE)
    run = PathRun(P, rec, tol=G.tol, dense=False, stop_on_energy=False, stop_at_shank=False,
                  max_steps=TAIL_STEPS)
    run.cur, run.g_cur = start.point, P.event_functions(start.point.row)
    run.recent = [(start.point, 0)]
    run.restart = ("d", 1.0, TAIL_FIRST_STEP)
    stop = None
    try:
        if start.kind in SWITCHES:
            # on with the next model as the path goes on (PathRun.enter: its first state just
            # past the event, events crossed in between recorded), from the event's own state
            # and a step of the tail's first length
            stop = run.enter(Switch(start.point, start.kind), start.point, start.control, 1.0,
                             step=TAIL_FIRST_STEP)
        for _ in range(TAIL_STEPS if stop is None else 0):
            stop = run.step()
            if stop is not None:
                break
    except Unresolved as exc:
        raise NotCertified(f"the path from {start.key} to its end: {exc}") from None
    finally:
        G.take_solves(P)
    return rec, stop


def _tail_start(marks: list[Mark], what: str) -> Mark:
    """The last event located on the path (``marks``), where a walk can start (:func:`_walk_from`:
    an energy failure, which does not change the path, or a switch of model); raises
    :class:`NotCertified` (``what``: the stop the walk is for) where there is none."""
    on_path = [m for m in marks if m.point is not None]
    if not on_path:
        raise NotCertified(f"{what} and no event before it on the path: the path from first contact "
                           "decides it")
    start = on_path[-1]
    if start.kind not in (R.ENERGY_FAILURE,) + SWITCHES:
        raise NotCertified(f"{what} after {start.key}: the path from first contact decides it")
    return start


def tail_to_tip(G: Group, r0: float, marks: list[Mark]) -> Mark:
    """Bottoming out with the tip at the support at ``r0``, reached by the path method from the
    last event the curves located (``marks``) on to the path's end (:func:`_walk_from`).

    The tip's curve is the line d/(2 r0) = 1, but no sign at the tip's state shows an overlap
    of the free membrane on the way there (see :func:`certify`), so that stretch of the path
    is walked, and must meet the tip and nothing else (where it meets more, :func:`curve_case`
    takes the walk's events as the case's, :func:`tail_case`).  Measured on the thesis grid
    (J0 15, rho 1, r0 1.2): the tail from energy failure at 0.769 takes 9 solves, the case
    15-17 with the energy failure's curve, where the whole path takes 49.  From a switch of
    model: at low inflation (J0 10, rho 0.5, r0 1.045-1.085) the cases then take 23-33 solves,
    where the path from first contact, through the wrinkled zone, takes ~105.  A tip with no
    event located before it on the path (energy failure already at the sphere) has no stretch
    the curves saved: raises too.
    """
    start = _tail_start(marks, "bottoming out with the tip at the support")
    rec, stop = _walk_from(G, r0, marks, start)
    kinds = [e.kind for e in rec.events]
    if stop is None or kinds != [R.BOTTOMED_OUT] or stop.reason != R.BOTTOMED_OUT:
        met = ", ".join(kinds) or "nothing"
        raise Walked(f"the path from {start.key} at d/(2 r0) = {start.d_bar:.9g} met {met} "
                     f"and stopped {stop.reason if stop else 'nowhere'}, not only at the tip", start, rec, stop)
    row, st = rec.rows[-1], rec.states[-1]
    mark = Mark(R.BOTTOMED_OUT, R.BOTTOMED_OUT, None, (st.problem.shank, st.problem.wrinkled), "d",
                Point(st, row, float(stop.d_bar), st.lam0 / r0))
    if not at_tip(mark):
        raise NotCertified(f"the path from {start.key} bottomed out at d/(2 r0) = {stop.d_bar:.9g} "
                           "with the membrane pinched, not the tip at the support")
    return mark


def tip_at_tol(G: Group, P: Continuation, m: Mark) -> Mark:
    """The tip at the support (``m``, a path's at its path tolerance) at the reporting tolerance:
    one solve at d/(2 r0) = 1 from the path's state there."""
    st = m.point.state
    P.shank, P.wrinkled = m.model
    try:
        pt = P.solve("d", 1.0, st.x, st.y, full_params(m.point), guess_tol=st.tol)
    except SolveFailure as exc:
        raise NotCertified(f"the tip at the support at r0 = {P.r0:.9g}: {exc.message}") from None
    finally:
        G.take_solves(P)
    mark = Mark(R.BOTTOMED_OUT, R.BOTTOMED_OUT, None, m.model, "d", pt)
    if not at_tip(mark):
        raise NotCertified("the tip at the support: the membrane is pinched there at the reporting "
                           "tolerance")
    return mark


def tail_case(G: Group, P: Continuation, r0: float, marks: list[Mark], first_d_bar: float,
              why: NotCertified) -> Case:
    """The case at ``r0`` where the curves' events do not make the anchor's sequence (``why``):
    the longest run of them from the start that the curves do certify (:func:`certified_prefix`),
    then the path method from the last of them on (:func:`_walk_from`), whatever it meets.

    The walk is the path itself from a state the path passes through having met exactly those
    events: the stretch from first contact to it is the curves', the rest the path's.  Where
    two curves cross after a located event (J0 15, rho 1, r0 1.65 on the thesis grid: local
    failure now before shank contact, after the energy failure at d/(2 r0) 0.85) the walk is
    the stretch after that event; where nothing before the change is certified, or the walk
    does not end in a located terminal event, raises ``why`` and the path method decides the
    case from first contact.
    """
    prefix = certified_prefix(G, P, marks, first_d_bar)
    try:
        start = _tail_start(prefix, "a change of the event sequence")
    except NotCertified:
        raise why from None
    if not rises(G, P, start):
        # the event's curve went on past a fold of the path, where d falls as lam(0) rises:
        # the path folds before it (J0 15, rho 0.2, r0 1.165: shank contact at d/(2 r0)
        # 0.536357, past the three-region model's fold at 0.5363594), and a walk from it would
        # enter the next model beyond the path's end
        raise why
    if isinstance(why, Walked) and why.start is start:
        rec, stop = why.rec, why.stop  # the walk to the tip met more: it is this walk
    else:
        rec, stop = _walk_from(G, r0, prefix, start)
    if stop is None or rec.warnings or stop.reason == R.WRINKLED_CONTACT or LAST_STATE in stop.message:
        # a stop where the steps could go no further, or a walk that warns of an event it
        # stepped over or of a zone closing unlocated: where these lie depends on the steps
        # that led there (J0 10, rho 0.5, r0 1.035 at the map's path tolerance: the zone model
        # converged to d/(2 r0) 0.3121 on the path from first contact, to 0.3569 on the walk
        # from wrinkling onset), and the path from first contact (run_indentation, which
        # repeats such runs at another path tolerance) is the map's answer
        raise why
    walked, curvable = _recorded_marks(r0, rec.events, rec.rows, rec.states or [], stop)
    if not curvable or not walked:
        raise why
    out = prefix[:prefix.index(start) + 1] + walked
    return Case(r0, out, stop, "curve", 0)


def certified_prefix(G: Group, P: Continuation, marks: list[Mark], first_d_bar: float) -> list[Mark]:
    """The longest run of ``marks`` from the start (the events the inflated sphere meets, then
    those located on the path, in order) that :func:`certify` would pass as the beginning of a
    case: each event at least ORDER_MARGIN after the one before, none before the first contact
    state, and at each located state every event function not met yet > 0."""
    out: list[Mark] = []
    met: set[str] = set()
    last = None
    for m in marks:
        if m.point is None:
            out.append(m)
            met.add(m.key)
            continue
        if (last is not None and m.d_bar - last.d_bar <= ORDER_MARGIN) or m.d_bar < first_d_bar \
                or m.key == R.LIMIT_POINT or at_tip(m):
            break
        seen = met | {m.key}
        if any(g <= 0.0 for key, g in G.functions(P, m.point, m.model).items()
               if key not in seen and not key.startswith("profile:")):
            break
        out.append(m)
        met, last = seen, m
    return out


def curve_case(G: Group, r0: float, history: list[Case], first_d_bar: float = 1e-4,
               walk: bool = True) -> Case:
    """The case at ``r0`` from the curves of the anchor's events, certified; raises
    :class:`NotCertified` with the reason when the path method must decide it.  ``walk``: where
    the anchor's sequence does not hold, walk on from its certified beginning (:func:`tail_case`);
    not for an anchor at this r0, whose coarse path has walked the path already (measured on
    the step-0.005 grid: the seven anchors that failed, six fallbacks and one unit's first case,
    took 117-311 solves with their paths, 92-275 without such walks; J0 10, rho 0.5, r0 1.09:
    9.8 -> 4.0 s; the path decided every one of them either way)."""
    last = history[-1]
    P = G.continuation(r0)
    row0 = P.sphere_row()
    g0 = P.event_functions(row0)
    marks: list[Mark] = []
    # events the inflated sphere already meets, in the order the path records them
    for key in ("local_failure",) + PASSIVE:
        if g0.get(key, 1.0) <= 0.0:
            kind, _, formula = key.partition(":")
            marks.append(Mark(key, kind, formula or None))
    met = {m.key for m in marks}
    tail = False
    try:
        for m in last.marks:
            if m.key in met:
                continue
            if m.point is None:
                raise NotCertified(f"{m.key} is no longer met by the inflated sphere")
            if m is last.marks[-1] and at_tip(m):
                # the stretch to the tip walked by the path method: by the anchor itself where it
                # is this r0's own coarse path (curve_map._anchored_case), else from here on
                marks.append(tip_at_tol(G, P, m) if last.r0 == r0 else tail_to_tip(G, r0, marks))
                tail = True
                continue
            prev = _history(history, m.key, m.model)
            try:
                marks.append(locate_mark(G, P, m, prev, [c.r0 for c in history[-len(prev):]]))
            except NotCertified:
                if m.key not in PASSIVE:
                    raise
                # an energy failure whose curve does not reach this r0 is found again from the
                # states located here (with_new_energy_failures), or is not met at all: E_p - E
                # falls along the path, so > 0 at the last located state is > 0 before it
        marks = with_new_energy_failures(G, P, with_earlier_local_failure(G, P, marks))
        certify(G, P, marks, first_d_bar, tail=tail)
    except NotCertified as exc:
        if not walk:
            raise
        # the anchor's sequence does not hold here: the events it certifies, then the path
        return tail_case(G, P, r0, marks, first_d_bar, exc)
    stop_mark = marks[-1]
    row = dict(stop_mark.point.row, event=stop_mark.kind)
    text = ev.STOP_TEXT.get(stop_mark.kind, stop_mark.kind)
    if stop_mark.kind == R.LIMIT_POINT:  # the path's message (PathRun.fold)
        text += (f": d_max/(2 r0) = {stop_mark.d_bar:.9g}, F/(G r0) = {row['F_bar']:.9g} at "
                 f"lam(0)/r0 = {stop_mark.point.l_bar:.9g}")
    stop = Stop(stop_mark.kind, stop_mark.d_bar, text, row)
    return Case(r0, marks, stop, "curve", 0)


def with_earlier_local_failure(G: Group, P: Continuation, marks: list[Mark]) -> list[Mark]:
    """``marks`` ending at local failure where the path now fails locally, at the pole, before
    one of its located events: the marks before that event, then local failure located in the
    event's model (one solve, lam(0) = sqrt(J0) prescribed, from the event's state).

    Local failure ends the path, so where its function is <= 0 at a located state the path
    failed on the stretch that ends there, in that state's model.  Measured on the thesis grid:
    local failure coming before the fold (J0 15, rho 0.01-0.2, r0 1.4) or before shank contact
    (its curve, continued in the four-region model, then lay below the contact: J0 5, 10, 15
    at rho 0.5 and 1) made 7 fallbacks.  Where the solve fails, or the maximum of J is not at
    the pole, or the state does not lie on that stretch, the marks stay as they are and
    :func:`certify` raises as before.
    """
    on_path = [m for m in marks if m.point is not None]
    for i, m in enumerate(on_path):
        if m.key == R.LOCAL_FAILURE:
            return marks
        if G.functions(P, m.point, m.model)[R.LOCAL_FAILURE] > 0.0:
            continue
        P.shank, P.wrinkled = m.model
        st = m.point.state
        try:
            pt = P.solve("lambda_0", math.sqrt(G.J0) / P.r0, st.x, st.y, full_params(m.point))
        except SolveFailure:
            return marks
        finally:
            G.take_solves(P)
        low = on_path[i - 1].d_bar if i else 0.0
        g = G.functions(P, pt, m.model)[R.LOCAL_FAILURE]
        if pt.row["phi_J_max_bar"] != 0.0 or abs(g) > 1e-12 or not low < pt.d_bar <= m.d_bar:
            return marks
        local = Mark(R.LOCAL_FAILURE, R.LOCAL_FAILURE, None, m.model, "lambda_0", pt, None)
        return marks[:marks.index(m)] + [local]
    return marks


def with_new_energy_failures(G: Group, P: Continuation, marks: list[Mark]) -> list[Mark]:
    """``marks`` with each energy failure they lack (the anchor's sequence did not have it, or
    its curve did not reach this r0) but the path meets before one of its located events,
    located and put in its place.

    E_p - E falls along the path (dE/dd = F > 0), so an energy function <= 0 at a located state
    has its one root between that state and the located state before it (or the sphere, where
    it is > 0: it would be a mark otherwise), in the later state's model (the model a mark was
    located in is the one of the stretch that ends at it).  Energy failure changes no path, so
    the events around it stay as located, and :func:`certify` checks the sequence as usual.
    The root is taken in d, from the later state, the first secant step along the analytic slope
    d(1 - E/E_p)/d(d/(2 r0)) = -r0^2 F_bar / (2 pi E_p) (in the row's scaled units).  Not before
    a fold (d is no coordinate of the path there) and not where a solve fails: then certify
    raises as before, and the path decides.  Measured on the thesis grid: the printed E_p's
    failure appearing before local failure or shank contact (J0 5, 10, 15 at r0 1.6-1.8) made 6
    fallbacks.
    """
    out = list(marks)
    for key in PASSIVE:
        if any(m.key == key for m in out):
            continue
        on_path = [m for m in out if m.point is not None]
        for i, m in enumerate(on_path):
            if m.key == R.LIMIT_POINT:
                break
            g_hi = G.functions(P, m.point, m.model)[key]
            if g_hi > 0.0:
                continue
            low = on_path[i - 1].d_bar if i else 0.0
            try:
                mark = _energy_root(G, P, key, m, g_hi, low)
            except NotCertified:
                break
            out.insert(out.index(m), mark)
            break
    return out


def _energy_slope(row: dict, key: str, r0: float) -> float:
    """d(1 - E/E_p)/d(d/(2 r0)) at a state, from dE/dd = F: E/(A G) changes by r0^2 F_bar / (2 pi)
    per unit d/(2 r0) (A = 4 pi R^2, d = 2 r0 d_bar, F = r0 F_bar)."""
    ratio = row["E_over_Ep_thesis"] if key.endswith(":thesis") else row["E_over_Ep"]
    return -(ratio / row["E_over_AG"]) * r0**2 * row["F_bar"] / (2.0 * math.pi)


#: longest move in d/(2 r0) of one warm solve of :func:`_energy_root` (twice the path's step cap)
ENERGY_JUMP = 2.0 * MAX_STEP


def _energy_root(G: Group, P: Continuation, key: str, m: Mark, g_hi: float, low: float) -> Mark:
    """Energy failure ``key`` between d/(2 r0) ``low`` and mark ``m`` (its function ``g_hi`` <= 0
    at m), in m's model, by secant steps in d from m's state (:func:`with_new_energy_failures`)."""
    P.shank, P.wrinkled = m.model
    hi = m.d_bar
    solved = {hi: m.point}

    def f(d: float) -> float:
        if not low < d <= hi:
            raise NotCertified(f"{key} at r0 = {P.r0:.9g}: its root's iterate left the stretch before "
                               f"{m.key} (d/(2 r0) = {d:.6g})")
        while d not in solved:
            start = min(solved, key=lambda v: abs(v - d))
            # a root far from the state (J0 15, rho 0.5, r0 1.8: 0.17 below local failure) is
            # reached in moves of at most ENERGY_JUMP: from 0.17 away the warm solve stalled
            to = d if abs(d - start) <= ENERGY_JUMP else start + math.copysign(ENERGY_JUMP, d - start)
            near = solved[start]
            idx = pruned_mesh(near.state)
            try:
                solved[to] = P.solve("d", to, near.state.x[idx], near.state.y[:, idx], full_params(near))
            except SolveFailure as exc:
                raise NotCertified(f"{key} at r0 = {P.r0:.9g}: {exc.message}") from None
        return G.functions(P, solved[d], m.model)[key]

    try:
        d, slope = _secant(f, hi, g_hi, _energy_slope(m.point.row, key, P.r0), SECANT_STEP * G.tol)
    finally:
        G.take_solves(P)
    kind, _, formula = key.partition(":")
    return Mark(key, kind, formula, m.model, "d", solved[d], slope)


def certify(G: Group, P: Continuation, marks: list[Mark], first_d_bar: float, tail: bool = False) -> None:
    """Raise :class:`NotCertified` unless the located events are the path's (module docstring);
    ``tail``: the last mark, the tip at the support, was reached by :func:`tail_to_tip`."""
    on_path = [m for m in marks if m.point is not None]
    for a, b in zip(on_path, on_path[1:]):
        if b.d_bar - a.d_bar <= ORDER_MARGIN:
            raise NotCertified(f"{b.key} at d/(2 r0) = {b.d_bar:.9g} no longer comes after "
                               f"{a.key} at {a.d_bar:.9g} (the curves cross)")
    if on_path and on_path[0].d_bar < first_d_bar:
        raise NotCertified(f"{on_path[0].key} at d/(2 r0) = {on_path[0].d_bar:.3g}, before the "
                           "path's first contact state")
    last = on_path[-1] if on_path else None
    if last is not None and not tail and at_tip(last):
        # the tip at the support (not the membrane pinched): measured on a fine r0 grid (J0 5,
        # rho 1, r0 1.05), the path met a transient overlap of the free membrane (d/(2 r0) =
        # 0.9855) that is gone again at the tip's root, so no sign at this state shows it; only
        # a path there does (tail_to_tip)
        raise NotCertified("bottoming out with the tip at the support: an overlap of the membrane "
                           "on the way there would not show at this state")
    if last is not None and last.key == R.LIMIT_POINT:
        switch = next((m for m in reversed(on_path) if m.model != last.model), None)
        if switch is not None and not rises(G, P, switch):
            raise NotCertified(f"the path has folded in d before {switch.key} at d/(2 r0) = "
                               f"{switch.d_bar:.9g}: the fold after it is not the path's")
    met = {m.key for m in marks if m.point is None}
    for m in on_path:
        met.add(m.key)
        for key, g in G.functions(P, m.point, m.model).items():
            if key in met or key.startswith("profile:"):
                continue
            if g <= 0.0:
                raise NotCertified(f"{key} is met before {m.key} at d/(2 r0) = {m.d_bar:.9g}")


#: half the spread in lam(0)/r0 (relative) of the two states of :func:`rises`: over ~1e-2
#: around a fold its d is quadratic in lam(0) (FOLD_SPREAD), and the central difference of a
#: parabola is its slope at the centre exactly, however near the fold the centre lies
RISE_STEP = 1e-3


def rises(G: Group, P: Continuation, m: Mark) -> bool:
    """Does d still rise with lam(0) at ``m``'s state in ``m``'s model (the path has not folded
    there before it)?  Two solves, at lam(0)/r0 RISE_STEP above and below: the difference of
    their d must exceed the path's fold noise (PathRun: FOLD_NOISE x tol).

    A fold after a switch of model is located in the new model, and no sign at the switch's
    state shows whether the old model's path folded before reaching it: measured at J0 15,
    rho 0.2, r0 1.2-1.25 (and 1.165 on a grid of step 0.005), the path folds in the three-region
    model before shank contact while the fold's curve went on in the four-region one (the shank
    contact located past the three-region fold, where d falls as lam(0) rises).
    """
    try:
        lo, hi = states_around(G, P, m, RISE_STEP)
    except SolveFailure:
        return False
    return hi.d_bar - lo.d_bar > FOLD_NOISE * P.tol


def states_around(G: Group, P: Continuation, m: Mark, step: float) -> tuple[Point, Point]:
    """The states at lam(0)/r0 ``step`` (relative) below and above ``m``'s, in ``m``'s model at
    ``P.r0``, each warm-started from m's state.  Raises SolveFailure."""
    P.shank, P.wrinkled = m.model
    pt = m.point
    try:
        return tuple(P.solve("lambda_0", pt.l_bar * (1.0 + k * step), pt.state.x, pt.state.y,
                             full_params(pt)) for k in (-1.0, 1.0))
    finally:
        G.take_solves(P)


def case_result(G: Group, case: Case) -> IndentResult:
    """The :class:`IndentResult` a map row is made of (events, stop, solve count)."""
    if case.result is not None:
        # a fallback's count includes the curve attempt and coarse path that did not decide it
        # (the path's own count alone hid 31 solves per attempt after a tip-at-support case)
        case.result.timings["n_solves"] = max(case.n_solves, int(case.result.timings.get("n_solves", 0)))
        return case.result
    events = []
    for m in case.marks:
        terminal = m is case.marks[-1]
        events.append(Event(m.kind, m.d_bar, m.formula, terminal, m.point is None,
                            {} if m.point is None else dict(m.point.row)))
    return IndentResult(params=dict(J0=G.J0, rho=G.rho, r0=case.r0), rows=[], events=events,
                        stop=case.stop, profiles={}, E_p=None, E_p_thesis=None, p0=math.nan,
                        timings=dict(n_solves=case.n_solves))
