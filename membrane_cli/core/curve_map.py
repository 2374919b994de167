"""One (J0, rho) of a failure map by event curves (:mod:`.curves`): every r0, the r0 where the
governing failure changes, and where a failure curve reaches d = 0.

The cases are taken in increasing r0.  Each is solved from the curves of the previous cases'
events, certified (:func:`~membrane_cli.core.curves.certify`); where the sequence changed after
a certified event, by the path method from that event on
(:func:`~membrane_cli.core.curves.tail_case`).  The first case, and every case the curves from
before do not decide, is a new *anchor* for the cases after it: decided from its own *coarse
path* (the path method at the path tolerance throughout), whose events are located again at
the reporting tolerance by the curves' root solves, certified, and must be the coarse path's
(:func:`_anchored_case`); where they are not, by the path method (a *fallback*).  A stretch
of certified cases ends at its last case; there a coarse path must meet the same events in the
same order, at displacements within :data:`COARSE_D` of the curves'; where it does not, that
case is solved by the path method too and the check moves to the case before it.  So every
stretch of curves is bounded by paths on both sides, including next to every change of the
event sequence (two curves crossing, an event appearing or leaving).

Mode changes: between two neighbouring cases whose governing failure (local, energy or none,
:func:`~membrane_cli.core.results.governing_failure`) differs, the r0 where the two governing
events' curves cross is located by the Illinois method in r0 (to :data:`R0_TOL`), each trial
the two events' states at that r0.  A failure curve reaches d = 0 where the inflated sphere
meets the event (4.0.4, the critical inflation): the root in r0 of its event function at the
sphere, by ``brentq``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from . import events as ev
from . import results as R
from .bvp import SolveFailure
from .curves import (PASSIVE, Case, Group, Mark, NotCertified, at_tip, case_result, curve_case, in_range,
                     locate_mark, path_case, states_around)
from .guesses import full_params
from .locate import least
from .materials import Material
from .results import governing_failure

#: largest difference in d/(2 r0) between a coarse path's event and the curves' at the end of a
#: stretch.  Measured: the coarse path (tol = path_tol = 1e-2) places events within ~1e-3 of
#: the tol-1e-6 ones; a curve that followed another root of its function is off by far more
COARSE_D = 5e-3
#: tolerance in r0 of a located change of mode (the issue asks for 1e-6; 1e-7 keeps a tenth of
#: it, where 1e-8 took the Illinois method one trial more, two events' states each, per change)
R0_TOL = 1e-7


@dataclass
class GroupResult:
    """What :func:`solve_group` returns: per r0 the case's result and how it was decided."""

    cases: list[dict] = field(default_factory=list)  # r0, result, method, why, time_s
    changes: list[dict] = field(default_factory=list)
    stats: dict = field(default_factory=dict)


def _coarse_path(G: Group, r0: float) -> Case:
    """The coarse path at ``r0``: the path method at its path tolerance throughout, capped as a
    path's is in proportion to the inflation strain (:meth:`~membrane_cli.core.curves.Group.coarse_tol`):
    a barely inflated sphere's tensions are of the order of r0 - 1.  Measured on the default map
    (J0 5, rho 0.01, r0 1.00305): at tol 1e-2 the coarse path met wrinkling (d/(2 r0) 0.01315)
    before energy failure (0.01384), where the tight path and the curves have energy failure
    first (0.00969, wrinkling 0.01324); at the capped 3.05e-3 it meets them in that order
    (0.00963, 0.01323)."""
    tol = G.coarse_tol(r0)
    return path_case(G.material, r0, G.rho, tol=tol, path_tol=tol, wrinkling=G.wrinkling)


def _disagreement(coarse: Case, case: Case) -> str:
    """Why the coarse path ``coarse`` does not confirm ``case`` at the same r0 ("" where it does):
    it must meet the same events, in order, each within COARSE_D, and stop the same way."""
    keys = [m.key for m in coarse.marks]
    if (keys, coarse.stop.reason) != ([m.key for m in case.marks], case.stop.reason):
        return (f"coarse path: {', '.join(keys)} then {coarse.stop.reason}, "
                f"the curves: {', '.join(m.key for m in case.marks)}")
    for a, b in zip(coarse.marks, case.marks):
        if abs(a.d_bar - b.d_bar) > COARSE_D:
            return f"coarse path: {a.key} at {a.d_bar:.6g}, the curves at {b.d_bar:.6g}"
    return ""


def _coarse_agrees(G: Group, case: Case) -> tuple[bool, int, str]:
    """Does a coarse path at ``case.r0`` meet the case's events, in order, near its values?"""
    coarse = _coarse_path(G, case.r0)
    why = _disagreement(coarse, case)
    return not why, coarse.n_solves, why


#: what the curve method catches from a curve step the solver rejects outright (a predicted mesh
#: or state it cannot take): the path method decides the case, as for any uncertified one
_STEP_FAILURES = (ValueError, ArithmeticError, IndexError, np.linalg.LinAlgError)


def _anchored_case(G: Group, r0: float) -> tuple[Case | None, str]:
    """The case at ``r0`` from the events of its own coarse path: each located again at the
    reporting tolerance by the curves' root solves (:func:`~membrane_cli.core.curves.curve_case`
    with the coarse path as the anchor, at the same r0, each first solve from the coarse state
    judged against the coarse tolerance), certified as every curve case is, and confirmed by
    the coarse path (:func:`_disagreement`) as the end of a stretch is.  The coarse path is also
    the walk to a tip at the support (:func:`~membrane_cli.core.curves.tip_at_tol`), and no
    other walk is tried (``curve_case(walk=False)``).  Returns
    (None, why) where the case is not so decided: the path method decides it.  The coarse
    path's solves are the group's (``G.n_solves``).

    A case the curves from the cases before do not decide was the path method's (a fallback).
    Measured on the thesis grid: a unit's first case costs the same either way (J0 15, rho 0.2,
    r0 1.05: 108 solves, the path's 106), but the 21 fallbacks become anchors (4,186 -> 3,808
    solves); on the step-0.005 grid 95 fallbacks fall to 6 (19,629 -> 18,734 solves), among
    them 58 tips at the support with no event before them on the path: after the curve attempt
    each was a path of ~45 solves, and is now its coarse path (as many) and one solve."""
    coarse = _coarse_path(G, r0)
    G.n_solves += coarse.n_solves
    if not coarse.curvable:
        return None, f"coarse path: {coarse.stop.reason}, its events can not start curves"
    try:
        case = curve_case(G, r0, [coarse], walk=False)
    except NotCertified as exc:
        return None, f"from the coarse path: {exc}"
    except _STEP_FAILURES as exc:
        return None, f"curve step from the coarse path failed: {type(exc).__name__}: {exc}"
    why = _disagreement(coarse, case)
    if why:
        return None, why
    case.anchored = True
    return case, ""


def solve_group(material: Material, rho: float, r0s, *, tol: float, path_tol: float,
                wrinkling: str = "relax", energy_formula: str = "corrected") -> GroupResult:
    """Every case of ``r0s`` (increasing, each r0^2 < J0) for one (J0, rho) by event curves."""
    G = Group(material, rho, tol, wrinkling, path_tol=path_tol)
    out = GroupResult()
    cases: list[Case] = []
    times: list[float] = []
    history: list[Case] = []
    n_fallback = n_anchored = 0
    for r0 in sorted(r0s):
        t0, n0, why = time.perf_counter(), G.n_solves, ""
        case = None
        if history and history[-1].curvable:
            try:
                case = curve_case(G, r0, history)
            except NotCertified as exc:
                why = str(exc)
            except _STEP_FAILURES as exc:
                why = f"curve step failed: {type(exc).__name__}: {exc}"
        if case is None:
            # a new anchor: from its own coarse path, or else by the path method
            case, why_not = _anchored_case(G, r0)
            n_anchored += case is not None
            if case is not None:
                case.why = why
            else:
                why = "; ".join(w for w in (why, why_not) if w)
        if case is not None:
            case.n_solves = G.n_solves - n0
        else:
            n_fallback += bool(history)
            case = path_case(material, r0, rho, tol=tol, path_tol=path_tol, wrinkling=wrinkling)
            case.n_solves += G.n_solves - n0  # the curves' solves that did not decide it
            case.why = why
        # a fallback's path anchors the cases after it; where it met the events of the case
        # before in the same order, the cases before it stay in the history, and its
        # neighbour's roots are predicted from two or three marks of each curve, not from one
        # (at J0 10, rho 0.5, r0 1.01 the slack meridian's d moves by as much as itself per
        # step of 0.005: from one mark its first state lay before the wrinkling onset)
        same = history and history[-1].signature() == case.signature()
        history = (history + [case])[-3:] if (case.method == "curve" and not case.anchored) or same \
            else [case]
        cases.append(case)
        times.append(time.perf_counter() - t0)
    n_coarse, n_coarse_fail = _check_stretch_ends(G, cases, times)
    for case, t in zip(cases, times):
        out.cases.append(dict(r0=case.r0, result=case_result(G, case), why=case.why,
                              method="anchor" if case.anchored else case.method,
                              time_s=t))
    t0, n0 = time.perf_counter(), G.n_solves
    try:
        out.changes = mode_changes(G, cases, energy_formula) + critical_inflations(G, cases)
    except (ValueError, ArithmeticError, LookupError, np.linalg.LinAlgError) as exc:
        # the rows stand without the changes: say so in the changes table, not by losing them
        out.changes = [dict(J0=G.J0, rho=G.rho, formula=energy_formula, change="", r0=None, d_bar=None,
                            r0_before=None, r0_after=None, status="not located",
                            message=f"locating the changes failed: {type(exc).__name__}: {exc}")]
    out.stats = dict(n_cases=len(cases), n_curve=sum(c.method == "curve" for c in cases),
                     n_fallback=n_fallback + n_coarse_fail, n_anchored=n_anchored,
                     n_coarse=n_coarse,
                     n_solves_changes=G.n_solves - n0, time_changes_s=time.perf_counter() - t0)
    return out


def _check_stretch_ends(G: Group, cases: list[Case], times: list[float]):
    """Coarse paths at the last case of every stretch of curve cases (module docstring); a case
    they disagree with is solved by the path method.  Returns (coarse paths, fallbacks)."""
    n_coarse = n_fail = 0
    i = len(cases) - 1
    while i >= 0:
        if cases[i].method != "curve" or (i + 1 < len(cases) and cases[i + 1].method == "curve"):
            i -= 1
            continue
        while i >= 0 and cases[i].method == "curve":  # the end of a stretch, moving back
            if cases[i].anchored:
                break  # confirmed by its own coarse path (_anchored_case)
            t0 = time.perf_counter()
            ok, n, why = _coarse_agrees(G, cases[i])
            n_coarse += 1
            cases[i].n_solves += n
            if ok:
                times[i] += time.perf_counter() - t0
                break
            n_fail += 1
            spent = cases[i].n_solves
            cases[i] = path_case(G.material, cases[i].r0, G.rho, tol=G.tol, path_tol=G.path_tol,
                                 wrinkling=G.wrinkling)
            cases[i].n_solves += spent
            cases[i].why = why
            times[i] += time.perf_counter() - t0
            i -= 1
        i -= 1
    return n_coarse, n_fail


# --- changes of the governing failure ----------------------------------------------------------
def _governing_key(case: Case, formula: str) -> tuple[str, str | None]:
    """(mode, the event key that decides it: the failure, or the stop for mode none)."""
    found = governing_failure(case_result_events(case), case.stop, formula)
    mode = found["mode"]
    if mode == "local":
        return mode, R.LOCAL_FAILURE
    if mode == "energy":
        return mode, f"{R.ENERGY_FAILURE}:{formula}"
    if mode == "none" and case.marks and case.marks[-1].kind == case.stop.reason:
        return mode, case.marks[-1].key
    return mode, None


def case_result_events(case: Case):
    return [R.Event(m.kind, m.d_bar, m.formula) for m in case.marks]


class _Curve:
    """One event's curve between two cases: its marks so far by r0, the seeds of later ones."""

    def __init__(self, key: str, seeds: list[tuple[float, Mark]]):
        self.key, self.samples = key, list(seeds)
        #: bottoming out with the tip at the support is d/(2 r0) = 1 (h_d = 0) at every r0: its
        #: curve is that line, not a state to solve (the pinched states next to it are where
        #: tight solves exceed their nodes: J0 10, rho 0.5, r0 1.05-1.1 spent 15 s failing)
        self.fixed = None
        if key == R.BOTTOMED_OUT and self.samples and all(at_tip(m) for _, m in self.samples):
            self.fixed = 1.0

    def has(self, r0: float) -> bool:
        return self.fixed is not None or any(r == r0 for r, _ in self.samples)

    def beyond_tip(self, r0: float) -> bool:
        """Is ``r0`` past a tip-at-the-support state of this bottoming-out curve, seen from its
        nearest pinched state?  Measured (J0 5, rho 0.5): the pinched bottoming out at r0 1.05
        (d/(2 r0) 0.99456) is the tip's at 1.05625; past that the curve is the line d = 1 too."""
        if self.key != R.BOTTOMED_OUT:
            return False
        tips = [r for r, m in self.samples if at_tip(m)]
        pinched = [r for r, m in self.samples if not at_tip(m)]
        if not tips or not pinched:
            return bool(tips)
        rp = min(pinched, key=lambda r: abs(r - r0))
        rt = min(tips, key=lambda r: abs(r - rp))
        return (rt - rp) * (r0 - rt) >= 0.0

    def d_at(self, G: Group, r0: float) -> float:
        if self.fixed is not None or self.beyond_tip(r0):
            return 1.0
        P = G.continuation(r0)
        if P.event_functions(P.sphere_row()).get(self.key, 1.0) <= 0.0:
            return 0.0  # the inflated sphere meets it: the curve has reached d = 0
        return self._mark_at(G, P).d_bar

    def l_at(self, G: Group, r0: float) -> float:
        """lam(0)/r0 of the curve's state at ``r0`` (the coordinate a fold is crossed in)."""
        if self.fixed is not None:
            raise NotCertified(f"{self.key}: the tip's line has no lam(0)")
        return self._mark_at(G, G.continuation(r0)).point.l_bar

    def at(self, G: Group, r0: float, coordinate: str) -> float:
        return self.d_at(G, r0) if coordinate == "d" else self.l_at(G, r0)

    def _mark_at(self, G: Group, P) -> Mark:
        r0 = P.r0
        exact = [m for r, m in self.samples if r == r0]
        if exact:
            return exact[0]
        nearest = min(self.samples, key=lambda t: abs(t[0] - r0))
        # a secant through two states of one model (the curve may change model between cases)
        near = sorted((t for t in self.samples if t[1].model == nearest[1].model),
                      key=lambda t: abs(t[0] - r0))[:2][::-1]
        prev = [m for _, m in near]
        mark = locate_mark(G, P, prev[-1], prev, [r for r, _ in near])
        self.samples.append((r0, mark))
        return mark


def _seeds(cases: list[Case], key: str) -> list[tuple[float, Mark]]:
    return [(c.r0, c.mark(key)) for c in cases if c.mark(key) is not None and c.mark(key).point is not None]


def mode_changes(G: Group, cases: list[Case], formula: str) -> list[dict]:
    """Each change of the governing failure between neighbouring cases, located in r0."""
    out = []
    for i, (a, b) in enumerate(zip(cases, cases[1:])):
        (mode_a, key_a), (mode_b, key_b) = _governing_key(a, formula), _governing_key(b, formula)
        if mode_a == mode_b:
            continue
        row = dict(J0=G.J0, rho=G.rho, formula=formula, change=f"{mode_a}->{mode_b}", r0=None,
                   d_bar=None, r0_before=a.r0, r0_after=b.r0, status="located", message="")
        if key_a is None or key_b is None or key_a == key_b or R.UNSTABLE_SPHERE in (key_a, key_b):
            # an unstable sphere has no state whose curve could cross another's
            row.update(status="not located", message="the change is not between two event curves")
            out.append(row)
            continue
        curves = [_Curve(k, _seeds(cases[max(i - 1, 0):i + 3], k)) for k in (key_a, key_b)]
        if not all(c.samples for c in curves):
            row.update(status="not located", message="an event without a located state on either side")
            out.append(row)
            continue
        try:
            r_star, d_star, message = _locate_change(G, curves, a, b)
            row.update(r0=float(r_star), d_bar=float(d_star), message=message)
        except NotCertified as exc:
            row.update(status="not located", message=str(exc))
        out.append(row)
    return out


def _locate_change(G: Group, curves: list["_Curve"], a: Case, b: Case) -> tuple[float, float, str]:
    """(r0, d/(2 r0), message) of the change between cases a and b whose governing events'
    curves are ``curves``, by the first of these that succeeds: next to a fold, where the
    other event reaches it (:func:`_fold_reached`); where a curve does not reach one of the
    cases (:func:`_falls_short`), the end of that curve (:func:`_curve_end`); the crossing of
    the two curves (:func:`_crossing`); the energy function at the other event's state
    (:func:`_energy_at_the_other`); the end of one curve, if not tried yet.  Raises the
    crossing's NotCertified where none does."""
    # a fold of the path in d (limit_point) is its largest d: every state of the path, the other
    # event's too, lies at or below it, so the two curves touch in d at the change and do not
    # cross.  In lam(0) they cross: before the change the other event lies past the fold, after
    # it before (J0 15, rho 0.01-0.2: limit_point -> local failure)
    coordinate = "lambda_0" if R.LIMIT_POINT in (curves[0].key, curves[1].key) else "d"
    if coordinate == "lambda_0":
        try:
            return (*_fold_reached(G, curves, a, b), "")
        except (NotCertified, ZeroDivisionError, SolveFailure):
            pass  # the crossing of the two curves in lam(0) decides
    end_first = coordinate == "d" and _falls_short(G, curves, a, b)
    if end_first:
        # a curve that does not reach the other case most likely ends between them: its end is
        # tried before the crossing, whose walk would follow that curve up to its end first
        # (step-0.005 grid: the six slack meridians' ends, 361 solves of walks that failed there;
        # the roots tried at the cases cost the thesis grid, which has no such end, 14 solves)
        try:
            return _ended(*_curve_end(G, curves, a, b))
        except (NotCertified, ZeroDivisionError, SolveFailure):
            pass
    try:
        r_star = _crossing(G, curves, a, b, coordinate)
        return r_star, curves[0].d_at(G, r_star), ""
    except (NotCertified, ZeroDivisionError) as exc:
        first = exc if isinstance(exc, NotCertified) else NotCertified(str(exc))
    try:
        return (*_energy_at_the_other(G, curves, a, b), "")
    except (NotCertified, ZeroDivisionError):
        pass
    if end_first:
        raise first  # the curve's end was tried already
    try:
        return _ended(*_curve_end(G, curves, a, b))
    except (NotCertified, ZeroDivisionError, SolveFailure):
        raise first from None


def _ended(r_star: float, d_star: float, key: str) -> tuple[float, float, str]:
    """:func:`_curve_end`'s (r0, d/(2 r0), key) as a change's (r0, d/(2 r0), message)."""
    return r_star, d_star, (f"{key}'s curve ends here: its event function's least value along the "
                            "path reaches 0, and past it the event is not met")


def _falls_short(G: Group, curves: list["_Curve"], a: Case, b: Case) -> bool:
    """Does one of the two curves not reach one of the cases: its event's root not found at that
    r0 from its states (those located are kept for the crossing's trials)?"""
    for c in curves:
        if c.fixed is not None:
            continue
        for case in (a, b):
            if c.has(case.r0):
                continue
            try:
                c._mark_at(G, G.continuation(case.r0))
            except (NotCertified, ZeroDivisionError):
                return True
    return False


#: half the spread in lam(0)/r0 (relative) of the two states whose chord is the path's slope
#: dd/dlam(0) at an event's state (:func:`_fold_reached`): the chord's slope is the slope at the
#: centre but for (step lam(0))^2 d'''/6, 1.3e-8 d''' at lam(0)/r0 2.8 (J0 15, rho 0.01, r0
#: 1.358), where the slopes at the two cases are -4e-5 and 2e-4
SLOPE_STEP = 1e-4


def _fold_reached(G: Group, curves: list["_Curve"], a: Case, b: Case) -> tuple[float, float]:
    """A change between a fold of the path (limit_point) and another event X: the r0 where X's
    state is the fold, i.e. where the path's slope dd/dlam(0) at X's state vanishes (> 0 where
    the path still rises at X and X comes first, < 0 where it has folded before X).  The slope
    is the chord of two states next to X's (:func:`~membrane_cli.core.curves.states_around`),
    its root the Illinois method's in r0.  Returns (r0, d/(2 r0) of X's state there).

    Where the crossing of the two curves in lam(0) (:func:`_crossing`) locates the fold at
    every trial r0 (three states and successive parabolas, 8-12 solves), this solves X's state
    and two more.  Measured on the thesis grid (J0 15, rho 0.01, 0.1, 0.2; r0 1.35-1.4): 17, 17
    and 14 solves against 54, 30 and 70, the change within 1.9e-8, 3.5e-8 and 2.0e-9 in r0 of
    the crossing's, and the path method 1e-7 below and above each gives the two modes.  Raises NotCertified where the slope has one sign at both cases, or a
    solve fails (SolveFailure): the crossing decides then.
    """
    X = curves[1] if curves[0].key == R.LIMIT_POINT else curves[0]
    if X.key == R.LIMIT_POINT or X.fixed is not None:
        raise NotCertified("not a change between a fold and an event with states")

    def slope(r0: float) -> float:
        P = G.continuation(r0)
        lo, hi = states_around(G, P, X._mark_at(G, P), SLOPE_STEP)
        return (hi.d_bar - lo.d_bar) / (hi.l_bar - lo.l_bar)

    ga, gb = slope(a.r0), slope(b.r0)
    if not ga * gb < 0.0:
        raise NotCertified(f"the path's slope at {X.key}'s state has one sign at both cases")
    r_star = ev.illinois(slope, a.r0, ga, b.r0, gb, xtol=R0_TOL, ftol=1e-13)
    return r_star, X.d_at(G, r_star)


def _least(G: Group, P, m: Mark, sig0: float, h: float, start) -> tuple[float, float, object]:
    """The least value of event ``m``'s function over the control near ``sig0`` at ``P.r0`` (in
    m's model), from states at ``sig0`` and ``sig0`` +- ``h`` warm-started from ``start`` (a
    Point): :func:`~membrane_cli.core.locate.least`.  Returns (control, least value, state);
    raises NotCertified or SolveFailure."""
    def solve(sig: float, near):
        if not in_range(m.control, sig):
            raise NotCertified(f"{m.key} at r0 = {P.r0:.9g}: its least value left the physical states")
        P.shank, P.wrinkled = m.model
        return P.solve(m.control, sig, near.state.x, near.state.y, full_params(near))

    pts = {}
    try:
        for sig in (sig0, sig0 - h, sig0 + h):
            pts[sig] = solve(sig, pts[sig0] if pts else start)
        return least(lambda pt: G.functions(P, pt, m.model)[m.key], solve, pts, max(abs(sig0), 1e-3))
    finally:
        G.take_solves(P)  # the change's solves are the group's (n_solves_changes)


def _curve_end(G: Group, curves: list["_Curve"], a: Case, b: Case) -> tuple[float, float, str]:
    """A change where a governing event is met on one side only because its curve ends between
    the cases: its function's least value along the path (past its root) rises through 0 there,
    and the event is no longer met at all.  The least value must lie before the other side's
    path ends (its terminal stop): past that it is no state of the path, and the change is a
    crossing.  Returns (r0, d/(2 r0) of the least value there, key).

    Measured on the default map (J0 5, rho 0.2, corrected E_p): at r0 1.024 the meridian goes
    slack at d/(2 r0) 0.2953 and the path ends; at 1.0255 the slack meridian's function has its
    least value 0.029 > 0 near 0.33, the path goes on, and at 1.036 energy failure governs at
    0.37.  The governing d jumps there: the row's d_bar is the ending curve's.  Raises
    NotCertified.
    """
    for c, here, there in ((curves[0], a, b), (curves[1], b, a)):
        m = here.mark(c.key)
        if c.key in PASSIVE or c.fixed is not None or m is None or m.point is None \
                or there.mark(c.key) is not None or c.key == R.LIMIT_POINT:
            continue
        # the least value past the root: the path runs towards larger control past it
        h = 0.02 * max(abs(m.sig), 1e-3)
        P = G.continuation(here.r0)
        sig, g_here, pt = _least(G, P, m, m.sig + h, h, m.point)
        if not g_here < 0.0 or not pt.d_bar < there.stop.d_bar:
            # no dip here, or one past where the other side's path ends (J0 10, rho 0.01, r0
            # 1.015-1.02: the slack meridian's least value lies at d/(2 r0) 0.1795, past the
            # local failure at 0.161 that ends the path at 1.02: a crossing, not a curve's end)
            continue
        seen = {here.r0: (sig, pt)}

        def g_min(r0: float) -> float:
            near = min(seen, key=lambda r: abs(r - r0))
            s0, p0 = seen[near]
            s1, g1, p1 = _least(G, G.continuation(r0), m, s0, 0.1 * h, p0)
            seen[r0] = (s1, p1)
            return g1

        r_star = _walked_crossing(g_min, here.r0, g_here, there.r0)
        lowest = seen[min(seen, key=lambda r: abs(r - r_star))][1]
        if not lowest.d_bar < there.stop.d_bar:
            continue
        return r_star, float(lowest.d_bar), c.key
    raise NotCertified("no governing event whose curve ends between the cases")


def _energy_at_the_other(G: Group, curves: list["_Curve"], a: Case, b: Case) -> tuple[float, float]:
    """A change between an energy failure and another event, where the energy failure's own
    curve does not converge across the interval: the r0 where the energy function vanishes at
    the other event's state, and that state's d.

    Along a path E_p - E falls as d rises (dE/dd = F > 0), so the energy failure comes before
    the other event exactly where its function is < 0 at that event's state: one curve to follow
    instead of two, and no root of a function that is nearly flat in the control.  Measured at
    J0 15, rho 0.1, r0 1.75-1.8 (printed E_p): at r0 1.8 the energy failure lies at d/(2 r0)
    0.078, before local failure at 0.146, and at 1.79375 its function changes by 0.005 over
    lam(0)/r0 1.2-4.7, so its secant steps left the physical states.  Raises NotCertified.
    """
    energy = [c for c in curves if c.key in PASSIVE]
    other = [c for c in curves if c.key not in PASSIVE]
    if len(energy) != 1 or len(other) != 1 or other[0].fixed is not None:
        raise NotCertified("not a change between an energy failure and an event with states")
    E, key = other[0], energy[0].key

    def gap(r0: float) -> float:
        P = G.continuation(r0)
        m = E._mark_at(G, P)
        return G.functions(P, m.point, m.model)[key]

    ga, gb = gap(a.r0), gap(b.r0)
    if not ga * gb < 0.0:
        raise NotCertified(f"{key} does not change sign at {E.key}'s state between the cases")
    r_star = ev.illinois(gap, a.r0, ga, b.r0, gb, xtol=R0_TOL, ftol=1e-13)
    return r_star, E._mark_at(G, G.continuation(r_star)).d_bar


#: steps between two cases when a mode change is bracketed by walking: a curve continued past the
#: end of its stretch in one step of the map's r0 grid often does not converge; in eighths it does
BRACKET_STEPS = 8
#: secant steps in r0 of the gap between the two curves before the walk takes over
CROSS_SECANT = 6


def _slope(curve: "_Curve", r0: float, coordinate: str = "d") -> float | None:
    """d(coordinate)/dr0 of a curve at its sample at ``r0``, from its nearest other sample (None:
    one only)."""
    if curve.fixed is not None:
        return 0.0
    here = [m for r, m in curve.samples if r == r0]
    other = [(r, m) for r, m in curve.samples if r != r0 and here and m.model == here[0].model]
    if not other:
        return None
    r1, m1 = min(other, key=lambda t: abs(t[0] - r0))
    value = (lambda m: m.d_bar) if coordinate == "d" else (lambda m: m.point.l_bar)
    return (value(m1) - value(here[0])) / (r1 - r0)


def _crossing(G: Group, curves: list[_Curve], a: Case, b: Case, coordinate: str = "d") -> float:
    """The r0 in [a.r0, b.r0] where the two curves cross.

    Both curves are smooth in r0 and their gap nearly linear over one step of the map's grid:
    secant steps on the gap from the side where both curves have their own states, the first
    one predicted from the curves' slopes there (each trial the two events' states at that r0,
    warm-started from their nearest states), then the Illinois method once the root is
    bracketed.  Measured on the thesis grid (J0 10, rho 0.5, local -> energy): 12 trials in r0
    before (8 walked, 4 Illinois), 3-4 now.  Where a secant step leaves [a.r0, b.r0] or a trial
    does not converge, :func:`_walked_crossing` walks in :data:`BRACKET_STEPS` steps as before.
    """
    gap = lambda r: curves[1].at(G, r, coordinate) - curves[0].at(G, r, coordinate)  # noqa: E731
    both_b = all(c.has(b.r0) for c in curves)
    r_from, r_to = (b.r0, a.r0) if both_b else (a.r0, b.r0)
    g_from = gap(r_from)
    if g_from == 0.0:
        return r_from
    lo, hi = min(a.r0, b.r0), max(a.r0, b.r0)
    slopes = [_slope(c, r_from, coordinate) for c in curves]
    try:
        x0, g0 = r_from, g_from
        if None in slopes or slopes[1] == slopes[0]:
            # a curve with one state on this side: a first walking step gives the gap's slope
            x1, steps = r_from + (r_to - r_from) / BRACKET_STEPS, CROSS_SECANT + 1
        else:
            x1, steps = r_from - g_from / (slopes[1] - slopes[0]), CROSS_SECANT
        for _ in range(steps):
            # a step past an end is cut to it: a crossing next to a case (J0 15, rho 1: 1.3e-4
            # above r0 1.5) is then bracketed by that case itself
            x1 = min(max(x1, lo), hi)
            if x1 == x0:
                raise NotCertified("the secant in r0 leaves the cases' interval")
            g1 = gap(x1)
            if g1 == 0.0 or abs(x1 - x0) <= R0_TOL:
                return x1
            if g1 * g0 < 0.0:
                return ev.illinois(gap, x0, g0, x1, g1, xtol=R0_TOL, ftol=1e-13)
            if g1 == g0:
                raise NotCertified("the gap between the curves does not change with r0")
            x0, g0, x1 = x1, g1, x1 - g1 * (x1 - x0) / (g1 - g0)
        raise NotCertified("the secant in r0 did not bracket the crossing")
    except NotCertified:
        return _walked_crossing(gap, r_from, g_from, r_to)


def _walked_crossing(gap, r_from: float, g_from: float, r_to: float) -> float:
    """The crossing walked from ``r_from`` towards ``r_to`` in :data:`BRACKET_STEPS` steps until
    the gap changes sign, then the Illinois method in that step."""
    h = (r_to - r_from) / BRACKET_STEPS
    for k in range(1, BRACKET_STEPS + 1):
        r1 = r_to if k == BRACKET_STEPS else r_from + h
        g1 = gap(r1)
        if g1 == 0.0:
            return r1
        if g1 * g_from < 0.0:
            return ev.illinois(gap, r_from, g_from, r1, g1, xtol=R0_TOL, ftol=1e-13)
        r_from, g_from = r1, g1
    raise NotCertified("the two curves do not cross between the cases")


def critical_inflations(G: Group, cases: list[Case]) -> list[dict]:
    """Where each failure curve reaches d = 0: the r0 at which the inflated sphere meets it."""
    J0 = G.J0
    out = [dict(J0=J0, rho=G.rho, formula="", change="critical_inflation:local_failure",
                r0=math.sqrt(J0), d_bar=0.0, r0_before=None, r0_after=None, status="located",
                message="r0^2 = J0")]
    for key in PASSIVE:
        def g(r0: float) -> float:
            P = G.continuation(r0)
            return P.event_functions(P.sphere_row())[key]

        hi = math.sqrt(J0)
        row = dict(J0=J0, rho=G.rho, formula=key.split(":")[1], change=f"critical_inflation:{key}",
                   r0=None, d_bar=0.0, r0_before=None, r0_after=None, status="located", message="")
        lo = 1.0 + 1e-12
        if g(lo) <= 0.0 or g(hi) > 0.0:
            row.update(status="not located", message="no sign change of the sphere's energy "
                                                     "function in (1, sqrt(J0)]")
        else:
            row["r0"] = float(brentq(g, lo, hi, xtol=1e-14, rtol=1e-14))
        out.append(row)
    return out
