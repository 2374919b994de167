"""Locating along a path: the zero of an event function between two states, and the fold of a
path that turns back in d.

An event function g (:mod:`membrane_cli.core.events`) that changes sign within a step is located
by the Illinois variant of regula falsi on the step's control parameter (d or lam(0)), each trial
a BVP solve, so events are exact states and not "the last step before".  A fold in d is the
maximum of d over lam(0), found by successive parabolas (:func:`locate_fold`).
"""

from __future__ import annotations

from typing import Sequence

from . import events as ev
from . import results as R
from .bvp import SolveFailure, pruned_mesh, refined_mesh
from .guesses import blend, full_params, shifted
from .path_state import Continuation
from .point import Point

#: relative secant step below which a polished event is taken as converged
POLISH_STEP = 1e-11
#: parabola steps of :func:`locate_fold` at most, and its relative lam(0) tolerance (d_max is
#: then exact to ~(1e-7)^2 times the curvature)
FOLD_ITER, FOLD_LTOL = 12, 1e-7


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
        # local failure with max J at the indenter's pole on both sides, under lam(0) control:
        # J = lam(0)^2 there, so the root is lam(0) = sqrt(J0), landed on at once (the search
        # took five path solves to find it); checked at the landed state (:meth:`root`)
        self.pole_failure = (control == "lambda_0" and key == R.LOCAL_FAILURE
                             and a.row.get("phi_J_max_bar") == 0.0 and b.row.get("phi_J_max_bar") == 0.0)
        # bottoming out by the indenter's tip at the support: its function min(h_d, gap + slack)
        # is flat at the slack until the tip is within it of the support (one stop's polish
        # took 37 Illinois solves creeping along it: J0 5, rho 1, r0 1.05); the tip's height
        # has the same sign wherever the free membrane clears the bodies, and no flat part
        self.tip = (key == R.BOTTOMED_OUT
                    and b.row["h_d"] <= b.row["min_gap"] + ev.GAP_SLACK)
        if self.tip:
            # and linear in d, h_d = 2 r0 (1 - d/(2 r0)): its root is d/(2 r0) = 1 exactly, landed
            # on in d with one solve at the reporting tolerance, as a requested displacement is.
            # In the step's lam(0) the search took four path-tolerance solves and the polish
            # three (J0 15, rho 1, r0 1.2: 55 -> 49 solves).  Where that solve fails, the search
            # in the step's own control decides (:meth:`root`)
            self.control, self.target = "d", 1.0
            self.sa, self.sb = a.coordinate("d"), b.coordinate("d")
        self.step_control = control

    def g(self, row: dict) -> float:
        """The event function the search uses: ``key``'s, or for the tip at the support h_d/r0
        where that is positive (of the same sign, so the same root)."""
        g = self.P.event_functions(row)[self.key]
        return row["h_d"] / self.P.r0 if self.tip and g > 0.0 else g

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
            elif at_tol < P.tol:
                # the first state at the reporting tolerance: on the path state's mesh refined
                # where its residuals say the tighter tolerance needs it (bvp.refined_mesh), not
                # on the coarse one solve_bvp would refine round by round
                t = (sig - sb) / (sb - sa)
                x = refined_mesh(b.state, at_tol)
                yb = b.state.sol(x)
                guess = (x, yb + t * (yb - a.state.sol(x)), blend(a, b, t)[2])
            else:
                guess = blend(a, b, (sig - sb) / (sb - sa))  # relative to b, in steps
            cache[sig] = P.solve(self.control, sig, *guess, tol=at_tol)
        return cache[sig]

    def nearest(self, start: Point) -> Point:
        """The converged trial state (or ``start``) whose event function is the smallest
        above zero: how near the search got where it could go no further."""
        tried = [pt for cache in self.caches.values() for pt in cache.values() if self.g(pt.row) > 0.0]
        return min(tried + [start], key=lambda pt: self.g(pt.row))

    def f_at(self, at_tol: float):
        return lambda sig: self.g(self.solve_at(sig, at_tol).row)

    def root(self) -> float:
        """The control value of the root at the path tolerance."""
        if self.tip and self.target is not None:
            try:
                self.solve_at(self.target, self.tol)
            except (SolveFailure, ValueError, ZeroDivisionError):
                self.control, self.target = self.step_control, None
                self.sa, self.sb = self.a.coordinate(self.control), self.b.coordinate(self.control)
        if self.target is not None:
            return self.target
        P, key = self.P, self.key
        ga, gb = self.g(self.a.row), self.g(self.b.row)
        if gb == 0.0:
            self.caches.setdefault(P.tol, {})[self.sb] = self.b
            return self.sb
        if self.pole_failure:
            sig = P.material.J_limit ** 0.5 / P.r0
            if min(self.sa, self.sb) < sig < max(self.sa, self.sb):
                pt = self.solve_at(sig, P.tol)
                if pt.row["phi_J_max_bar"] == 0.0 and abs(P.event_functions(pt.row)[key]) <= 1e-12:
                    return sig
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
        ga, gb = self.g(self.a.row), self.g(self.b.row)
        return self.solve_at(_polish(self.f_at(tol), sig, self.sa, ga, self.sb, gb, self.xtol,
                                     self.key, tol, self.local_slope(sig)), tol)

    def local_slope(self, sig: float) -> float | None:
        """dg/d(control) at the root from the two path-tolerance trials nearest it (None if
        there are not two apart): the root search ends with trials close around the root, whose
        secant is the slope there; the bracket's chord is a whole step long, and where g bends
        over the step (shank contact in the main case: 20% off) each polish step is 20% short."""
        pts = sorted(((s, self.g(p.row))
                      for s, p in self.caches.get(self.P.tol, {}).items()),
                     key=lambda t: abs(t[0] - sig))
        for (s1, g1), (s2, g2) in zip(pts, pts[1:]):
            if s1 != s2 and g1 != g2:
                return (g2 - g1) / (s2 - s1)
        return None


def _polish(f, sig, sa, ga, sb, gb, xtol, key, tol, slope=None) -> float:
    """Root of f (the event function at the reporting tolerance) from the path tolerance's root
    ``sig``: secant steps, the first with ``slope`` (the path tolerance's slope at the root) or
    the bracket's, then a bracketed search if they do not converge."""
    bracket = (gb - ga) / (sb - sa)
    # a slope of the other sign or far off the bracket's is noise (trials a few ulps apart)
    if slope is None or not 0.1 <= slope / bracket <= 10.0:
        slope = bracket
    lo, hi = min(sa, sb), max(sa, sb)
    x0, g0 = sig, f(sig)
    converged = abs(g0) <= 1e-12
    # a secant step this short moves the event by less than the reporting tolerance's own
    # scatter (~1e-9): the state at x0 is kept instead of being solved again to confirm it
    step_tol = POLISH_STEP * max(abs(sa), abs(sb), 1e-3)
    for _ in range(8):
        if converged or abs(g0 / slope) <= step_tol:
            break
        free = x0 - g0 / slope
        x1 = min(max(free, lo), hi)
        if x1 == x0:
            # the secant points out of the bracket from its end: at the reporting tolerance
            # the event is not crossed inside it (J0 5, rho 0.05, r0 1.001 at path tol 5e-3: the
            # root at tol 1e-6 lay 1e-5 past the step's end, and this end, where g = 9.4e-4, was
            # once reported as the slack meridian); the bracketed search below says so
            break
        g1 = f(x1)
        # a step cut short by the bracket is no measure of convergence
        converged = abs(g1) <= 1e-12 or (abs(x1 - x0) <= xtol and x1 == free)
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


#: solves of :func:`least` at most (successive parabolas), and its relative step to stop at: the
#: least value is flat there, off by ~curvature x step^2 (J0 5, rho 0.2, r0 1.0244, the slack
#: meridian: curvature ~50 in d/(2 r0), so 5e-8 at a step of 1e-4 of d, where the function's six
#: digits no longer change)
LEAST_ITER, LEAST_STEP = 12, 1e-4


def least(g, solve, pts: dict, scale: float) -> tuple[float, float, Point]:
    """The least value of an event function along the states of one model, near three or more
    solved ones: successive parabolas through the three states nearest the lowest, each vertex
    one solve.  ``g(point)`` is the function, ``solve(control, nearest point)`` a state at that
    control value, ``pts`` {control: point}, ``scale`` the control's size (LEAST_STEP is relative
    to it).  Returns (control, least value, state); raises SolveFailure if no vertex settles."""
    vals = {x: g(pt) for x, pt in pts.items()}
    for _ in range(LEAST_ITER):
        xs = sorted(vals)
        k = min(max(xs.index(min(vals, key=vals.get)), 1), len(xs) - 2)
        x1, x2, x3 = xs[k - 1:k + 2]
        g1, g2, g3 = vals[x1], vals[x2], vals[x3]
        curv = ((g3 - g2) / (x3 - x2) - (g2 - g1) / (x2 - x1)) / (x3 - x1)
        if curv <= 0.0:
            v = x1 - (x3 - x1) if g1 < g3 else x3 + (x3 - x1)  # no minimum between: beyond the lower end
        else:
            # the vertex of the parabola g1 + d12 (x - x1) + curv (x - x1)(x - x2)
            v = 0.5 * (x1 + x2) - 0.5 * ((g2 - g1) / (x2 - x1)) / curv
            v = min(max(v, x1 - 2.0 * (x3 - x1)), x3 + 2.0 * (x3 - x1))
            if abs(v - x2) <= LEAST_STEP * scale:
                return x2, g2, pts[x2]
        if v in vals:
            return x2, g2, pts[x2]
        pts[v] = solve(v, pts[min(pts, key=lambda u: abs(u - v))])
        vals[v] = g(pts[v])
    raise SolveFailure(3, f"no least value of the event function within {LEAST_ITER} parabolas")


class NoFold(SolveFailure):
    """A fold search whose largest d stays at an end of its states: d still rises there."""


def locate_fold(P: Continuation, pts: Sequence[Point], tol: float) -> Point:
    """The state of largest d near the largest d of ``pts`` (states of one branch around the
    fold), at the reporting tolerance ``tol``.

    Successive parabolas through the three states around the largest d, each vertex a solve at
    prescribed lam(0): d is quadratic in lam(0) near the fold, so the vertex converges fast and
    d_max is insensitive (to second order) to where in lam(0) the search stops.  The search
    runs first on the path's states, at the path tolerance, then again on states solved at
    ``tol``: a path state's d is only as good as the path tolerance, and near a fold d is so flat
    in lam(0) that the noise moves the vertex (J0 15, rho 0.1, r0 1.15 at a failure map's path
    tolerance 1e-2 stopped at lam(0)/r0 2.9789, 1.3e-6 below the fold at 2.9677).
    """
    pts = sorted(pts, key=lambda p: p.l_bar)
    # the tight search's spacing: half the path's around the fold (the path-tolerance vertex
    # is off by less than that; much closer states would leave d's differences to the noise)
    h = 0.5 * min(b.l_bar - a.l_bar for a, b in zip(pts, pts[1:]))
    best = _vertex(P, pts, P.tol)
    if tol == P.tol and best.state.tol == tol:
        return best
    tight = [solved_again(P, best, tol)]
    for lv in (best.l_bar - h, best.l_bar + h):
        trial = _fold_trial(P, tight[0], None, lv, tol)
        if trial is not None:
            tight.append(trial)
    return _vertex(P, sorted(tight, key=lambda p: p.l_bar), tol)


def solved_again(P: Continuation, p: Point, tol: float) -> Point:
    """``p`` solved again at ``tol`` at its lam(0), from its own (pruned) mesh."""
    idx = pruned_mesh(p.state)
    return P.solve("lambda_0", p.l_bar, p.state.x[idx], p.state.y[:, idx], full_params(p), tol=tol)


def _vertex(P: Continuation, pts: list[Point], tol: float) -> Point:
    """Parabola steps at ``tol`` on ``pts`` (lam(0) order) to the largest d; a largest d at an
    end steps outward by the spacing there, so the fold is bracketed before it is refined."""
    best = max(pts, key=lambda p: p.d_bar)
    for _ in range(FOLD_ITER):
        i = pts.index(best)
        if len(pts) < 2:
            break
        if i == 0 or i == len(pts) - 1:
            inner = pts[1] if i == 0 else pts[-2]
            lv = best.l_bar + (best.l_bar - inner.l_bar)  # outward: the fold lies beyond best
            trial = _fold_trial(P, best, inner, lv, tol)
        else:
            (l1, d1), (l2, d2), (l3, d3) = ((p.l_bar, p.d_bar) for p in pts[i - 1:i + 2])
            den = (l2 - l1) * (d2 - d3) - (l2 - l3) * (d2 - d1)
            if den == 0.0:
                break
            lv = l2 - 0.5 * ((l2 - l1) ** 2 * (d2 - d3) - (l2 - l3) ** 2 * (d2 - d1)) / den
            lv = min(max(lv, l1), l3)
            if abs(lv - l2) <= FOLD_LTOL * max(1.0, abs(l2)):
                break
            trial = _fold_trial(P, best, pts[i - 1] if lv < l2 else pts[i + 1], lv, tol)
        if trial is None:
            break
        pts = sorted(pts + [trial], key=lambda p: p.l_bar)
        best = max(pts, key=lambda p: p.d_bar)
    if best is pts[0] or best is pts[-1]:
        # no state on one side lies below it: d still rises there, and this is no fold.  The
        # neo-Hookean membrane, rho 0.01, r0 1.1 at path tol 1e-2 stepped back in lam(0) from
        # first contact (its states' lam(0) that noisy), so d "fell"; the search walked outward
        # FOLD_ITER steps and reported its last state as a limit point at d/(2 r0) 0.00038
        # (the path at 1e-3 rises to its stretch limit at 0.0812)
        raise NoFold(3, f"no fold found at tol {tol:g}: d/(2 r0) still rises beyond "
                        f"{best.d_bar:.6g} (lam(0)/r0 = {best.l_bar:.9g})")
    return best


def _fold_trial(P: Continuation, near: Point, far: Point | None, lv: float, tol: float) -> Point | None:
    """The state at lam(0)/r0 = lv next to ``near`` (the largest d so far), at ``tol``, from a
    guess on near's mesh: interpolated (or extrapolated) along the chord from ``far``, or near's
    own state if ``far`` is None.  Where a solve fails, halfway nearer ``near``, whose
    neighbourhood the guess fits better.  None if four tries fail."""
    for _ in range(4):
        try:
            if far is None:
                idx = pruned_mesh(near.state)
                guess = (near.state.x[idx], near.state.y[:, idx], full_params(near))
            else:
                guess = blend(far, near, (lv - near.l_bar) / (near.l_bar - far.l_bar))
            return P.solve("lambda_0", lv, *guess, tol=tol)
        except SolveFailure:
            lv = near.l_bar + 0.5 * (lv - near.l_bar)
    return None
