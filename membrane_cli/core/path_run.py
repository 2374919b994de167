"""The path of one case: continuation steps from first contact to a located stop.

The path is followed with a *local parametrisation*: each step prescribes whichever of the
indenter displacement d and the pole stretch lam(0) changes faster along the path (scaled as
d / (2 r0) and lam(0) / r0).  Near local failure lam(0) rises almost vertically against d and the
path may turn in d (thesis Figs. 4.6, 4.12); there lam(0) is prescribed and the tip height
becomes an unknown parameter, so the run reaches the failure itself.  Where d itself reaches a
maximum before any event (a limit point), the fold is located and the run stops there
(``limit_point``): under displacement control no equilibrium lies nearby past it.

Each step has a secant predictor (the last two states extrapolated in arclength on the newer
mesh) and a step size set from the predictor error; a step that converges far off its
prediction (another branch) is cut.  After each converged state every event function is
evaluated and a crossed event located (:mod:`membrane_cli.core.locate`).  At shank contact and
at wrinkling onset (``wrinkling="relax"``) the run switches model and goes on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import densify
from . import events as ev
from . import results as R
from .bvp import SolveFailure, pruned_mesh
from .guesses import blend, full_params, predictor_error
from .locate import Locator, NoFold, least, locate_fold, solved_again
from .measures import profile
from .path_state import Continuation
from .point import Point
from .results import Event, PathRecord, Stop

#: predictor-error target of the step control (the predictor's distance from the converged
#: state, relative to the tolerance's scale of the path coordinates)
TARGET_ERR = 0.2
#: longest continuation step, in the arclength of (d/(2 r0), lam(0)/r0): a long step can cross
#: several events, or one and back, unseen.  Dense runs step so too, their rows for the figures
#: added afterwards (:mod:`.densify`): their steps of up to 0.2 (target 1.0) crossed the slack
#: meridian of J0 2, rho 0.2, r0 1.01 (d/(2 r0) 0.2045 to ~0.25) and back unseen, and reported
#: local failure at 0.7133 (densify's rows showed it, in a warning), and passed the folds of
#: PathRun.folds_within; the main case takes 64 solves instead of 56, in no more time
#: (0.61 s against 0.81 s, median of 7 in one process: shorter steps converge sooner)
MAX_STEP = 0.05
#: longest continuation step relative to lam(0)/r0 (the step is at most max_step * max(1, l_bar)):
#: past the shank a neo-Hookean pole stretches without bound (lam(0)/r0 to 17 at bottoming out),
#: and steps of fixed arclength then took 340 steps where the path is smooth in log lam(0)
REL_STEP = 1.0
#: a fall of d/(2 r0) below the largest of the recent states by more than this times the path
#: tolerance is a fold: d of a path state at tol 1e-3 is ~1e-6 R off (events.GAP_SLACK), and a
#: smaller fall is taken as that noise (the steps near a fold are far longer)
FOLD_NOISE = 1e-3
#: a converged step more than JUMP step lengths off its prediction jumped branches, and is cut
#: (the main case's dense steps turn by up to 3.3 step lengths and are cut too, 2-3 more solves);
#: below JUMP_MIN_STEP times d/(2 r0) the step is taken as it is: there the (d, lam(0))
#: parametrisation itself is near singular (J0 200, rho 0.9, r0 2 at d 0.617: steps of 1e-6
#: still 0.2 off), and cutting on ends in a solver failure.  Relative to d, since a path near
#: first contact takes steps of 1e-4 and jumps there too (J0 200, rho 0.001, r0 at the pressure
#: maximum, constant pressure: d 0.0009 -> -0.0008 in one step of lam(0); see MIRROR)
JUMP, JUMP_MIN_STEP = 1.0, 1e-3
#: a long step whose middle state lies off the chord by more than its end's prediction error,
#: and more than this fraction of the step, passed a fold onto another branch (PathRun.overshot)
OVERSHOOT_FLOOR = 0.05
#: a step is *long* (PathRun.overshot solves its middle) when it converged more than this times
#: the cap MAX_STEP x max(1, lam(0)/r0).  A step the control sized at the cap lands up to its
#: prediction's miss beyond it (measured on 7 map cases: up to 1.20 x the cap, misses of 0.09-0.26
#: of the cap), and every such step had its middle solved: 43 of those cases' 394 solves, none of
#: which found anything.  The steps the check exists for are far longer: the fold passed at J0 50,
#: rho 0.9, r0 2 in a step of 4 x today's cap, the fold of J0 15, rho 0.2, r0 1.3 in one of ~4.
LONG_STEP = 1.25
#: a step whose d/(2 r0) falls below this fraction of the recent largest is cut, not taken for a
#: fold.  Under constant pressure next to the neutral sphere (the inflation-pressure maximum)
#: the path leaves first contact with lam(0) - r0 ~ d^2, and at the same lam(0) lies the mirror
#: state, d < 0, the sphere grown past the maximum and held down by the indenter.  A step in
#: lam(0) converged there within JUMP step lengths of its prediction (J0 1000, rho 0.001, r0 1.5:
#: d/(2 r0) 0.00080 -> -0.00139), and the fold then located between the branches moved with the
#: step: 0.00061, 0.00167, 0.00109 at tol 1e-3, 1e-6, 1e-8.  A genuine fold stays one on
#: shorter steps, which meet it before d has fallen this far.
MIRROR = 0.5
#: a bottoming out by the free membrane's gap (not the indenter at the support) is confirmed at
#: this fraction of the tolerance its state was solved at; one the tighter state does not
#: confirm is the tolerance's noise (:class:`Unresolved`), and the run is repeated at the path
#: tolerance divided by ESCALATE.  Under constant pressure at the inflation-pressure maximum the
#: sphere's radius is nearly free, and at tol 1e-3 the states next to first contact scattered by
#: 1e-5 R: the free membrane dipped 1.0e-5 below the support at d/(2 r0) 2e-4, and 10 such cases
#: of the stress matrix "bottomed out" there (J0 5, rho 0.001: local failure at 0.01337 at tol
#: 1e-6 and 1e-8); with the default path tolerance 1e-3 the location at 1e-6 found no root and
#: ended in a solver failure.  No such check below CONFIRM_FLOOR.
CONFIRM, ESCALATE, CONFIRM_FLOOR = 1e-2, 10.0, 1e-9
#: ... and it is confirmed if the tighter state still overlaps by this share of GAP_SLACK
CONFIRM_SHARE = 0.5
#: accepted states kept for locating a fold
RECENT = 3
#: terminal events whose function can dip below zero between two steps and rise again (PathRun.
#: dipped): the slack meridian at J0 5, rho 0.2, r0 1.02435 (corrected E_p's default map) was
#: below zero over d/(2 r0) 0.325-0.344 only, least -6.4e-4, and the steps at path tol 1e-2 and
#: 1e-4 went across it to energy failure at 0.439.  (Bottoming out's clearance is flat at its
#: slack, and its transient overlaps are weighed as before: README, "Event curves")
DIP_KINDS = (R.SLACK_MERIDIAN, R.LOCAL_FAILURE, R.CONTACT_LOSS)
#: a local minimum of such a function at the middle of three states is searched when the parabola
#: through them dips below this share of the middle value (noise on a flat function does not)
DIP_SHARE = 0.5
#: a zone edge within this many WRINKLE_GAPs (1 % of the free width) of a contact edge, where
#: no step or trial converges any more, ends the run as wrinkled_contact at the last state, its
#: gap in the message (J0 5, rho 0.5, r0 1.5, constant pressure: steps failed from a gap of
#: 3.7e-5 at d/(2 r0) = 0.9869; J0 15, rho 0.5, r0 at the pressure maximum: trials failed from
#: 3.4e-3; before, solver_failure)
NEAR_CONTACT = 1000.0
#: a bottoming out located where the gap is still this share of GAP_SLACK from overlapping (its
#: bracket shrank onto a jump, not onto a closing gap) has its overlap confirmed at a tighter
#: tolerance (PathRun.confirm_overlap).  Neo-Hookean, rho 1, r0 at the pressure maximum, constant
#: pressure, tol 1e-3 (the neutral sphere): a state 1e-4 past first contact "overlapped" the
#: support, and the root located at d/(2 r0) 2.06e-4 had a gap of 4e-22, so the run stopped as
#: bottomed_out there; at tol 1e-6 it ends slack at 0.945
GAP_JUMP = 0.5
#: a bottoming out whose location fails with the free membrane within this many GAP_SLACKs of
#: a rigid body ends there as bottomed_out (PathRun.touching): J0 1.5, rho 0.2, r0 1.01, wrinkled,
#: lay 1e-7 from the support at d/(2 r0) 0.607 and no state nearer converged
NEAR_BODY = 2.0
#: a step that fails with a watched zone narrower than this many UNWRINKLE_WIDTHs at a recent
#: state closes the zone there (PathRun.close_zone)
CLOSE_NEAR = 2.0
#: the first state of a new model (shank, wrinkled zone) sits 1e-4 of a step past the switch,
#: or, where the new model does not converge that close (a zone too narrow for its guess: J0 200,
#: rho 0.01, r0 1.01), 10, 100 or 1000 times as far; an event crossed in between is recorded
#: there.  J0 200 and 1000, rho 0.001, r0 1.01 (volume) open their zone only at 1000: nearer
#: onset the taut state past it has no negative hoop tension to sample (a zone 1e-6 wide is put
#: at the minimum) or one 1.5e-3 wide, and the zone model's Jacobian is singular from both
#: (a solver failure before; now the zone opens and the path folds at d/(2 r0) 0.03642 and
#: 0.03622)
SWITCH_OFFSETS = (1.0, 10.0, 100.0, 1000.0)
#: how the message of a stop at the last state that converged (not at an event's root) names
#: it (:meth:`PathRun.stuck`, :meth:`PathRun.touching`): where such a stop lies depends on the
#: steps that led there, so only the whole path gives it (:func:`.curves.tail_case`)
LAST_STATE = "at this, the last converged state"


def model_of(pt: Point) -> tuple[bool, bool]:
    """(shank, wrinkled): which model a state solves."""
    return pt.state.problem.shank, pt.state.problem.wrinkled


@dataclass
class Switch:
    """Returned by :meth:`PathRun.record` when the run goes on with another model: ``kind`` is
    ``shank_contact`` (four-region model) or ``wrinkling`` (zone model)."""

    point: Point
    kind: str = R.SHANK_CONTACT


class Unresolved(Exception):
    """A stop the tolerance does not resolve: a bottoming out, or a fall of d at the reporting
    tolerance, that a tighter solve of the same states (solved at ``tol``) does not confirm
    (see CONFIRM).  :func:`~.continuation.run_indentation` repeats the run at the tolerances
    :meth:`tightened` gives."""

    def __init__(self, d_bar: float, tol: float, what: str):
        self.d_bar, self.tol = d_bar, tol  # tol: that of the states it does not resolve
        super().__init__(f"at d/(2 r0) = {d_bar:.3g} {what}")

    @classmethod
    def overlap(cls, d_bar: float, gap: float, tight_gap: float, tol: float, tight: float):
        return cls(d_bar, tol,
                   f"the free membrane overlapped a rigid body by {-gap:.2g} at tol {tol:g}, while "
                   f"at tol {tight:g} the same state clears it ({tight_gap:.2g})")

    def tightened(self, tol: float, path_tol: float) -> tuple[float, float]:
        """(tol, path_tol) of the repeated run: the path tolerance a decade tighter, and the
        reporting one too where the noisy state was a reported (polished) one, else no looser
        than the new path tolerance."""
        path_tol /= ESCALATE
        if self.tol < path_tol * ESCALATE:  # solved at the reporting tolerance, below the path's
            tol /= ESCALATE
        return min(tol, path_tol), path_tol


# --- one run --------------------------------------------------------------------------------
class PathRun:
    """The loop of :func:`run_indentation`: the path between its steps and what it recorded."""

    def __init__(self, P: Continuation, rec: PathRecord, *, tol: float, dense: bool,
                 stop_on_energy: bool | str, stop_at_shank: bool, max_steps: int):
        self.P, self.rec, self.tol, self.dense = P, rec, tol, dense
        self.stop_on_energy, self.stop_at_shank, self.max_steps = (stop_on_energy, stop_at_shank,
                                                                   max_steps)
        # step control: the predictor-error target and the longest step, the same for a dense
        # table, which gets the rows its figures need afterwards (:meth:`densify`)
        self.target_err, self.max_step = TARGET_ERR, MAX_STEP
        self.states: dict[int, Point] = {}  # id(row) -> the state of each emitted row
        self.prev: Point | None = None
        # the last accepted states of this model, each with the row count after it: where the
        # path turns back in d, the fold lies around the largest d among them (a fall within
        # FOLD_NOISE is accepted, so the largest need not be the latest)
        self.recent: list[tuple[Point, int]] = []
        self.mid: Point | None = None
        # (id(row a), id(row b)) -> (control, the state halfway between them): the middle
        # states overshot solved, for densify to take instead of solving them again.  (Not rows
        # of their own: densify's rows depend on the rows around them, and a run past
        # wrinkling onset would then differ before it from a run that stops there.)
        self.mids: dict[tuple[int, int], tuple[str, Point]] = {}
        # whether the wrinkled zone's edges have been farther than NEAR_CONTACT gaps from the
        # contact edges at an accepted state since it opened (see stuck)
        self.zone_clear = False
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
            if isinstance(stop, Switch):
                what = ("contact reached the shank" if stop.kind == R.SHANK_CONTACT
                        else "the hoop tension was already compressive")
                return Stop(stop.kind, cur.d_bar, f"{what} at first contact", cur.row)
            if stop is not None:
                return stop
        if self.dense:
            self.emit(cur.row, cur)
        self.recent = [(cur, len(self.rec.rows))]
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
        self.mid = None  # the middle state of a long step (overshot)
        try:
            new = self.P.solve(control, target, *guess)
        except SolveFailure as exc:
            closing = self.closing_zone()
            if closing is not None:
                return self.close_zone(closing, control, direction, exc)
            self.h *= 0.3
            c, dr, dsig = self.restart
            self.restart = (c, dr, dsig * 0.3)
            if self.h < 1e-9 or self.restart[2] < 1e-10:
                return self.stuck(exc)
            return None
        if self.prev is not None and self.h <= JUMP_MIN_STEP * cur.d_bar \
                and self.jumped(guess, new):
            # not cut any more (see JUMP_MIN_STEP), but said: what follows may be another branch
            self.rec.warnings.append(
                f"the path jumped at d/(2 r0) = {cur.d_bar:.6g} (lam(0)/r0 {cur.l_bar:.6g} -> "
                f"{new.l_bar:.6g} in a step of {self.h:.2g}): the states beyond may lie on another "
                "branch, past a fold of this one")
        elif self.prev is not None and (self.jumped(guess, new) or self.overshot(guess, new, control)):
            # converged, but to a state far off the predicted one: another branch (J0 200,
            # rho 1, r0 2: d 0.602 -> 0.645 took lam(0)/r0 from 1.02 to 2.07, past a fold
            # at d 0.7 on the far branch), or a long step that passed a fold of this branch
            # and landed on another one near the prediction; a shorter step stays on this one
            self.h *= 0.3
            return None
        if self.h > JUMP_MIN_STEP * cur.d_bar and self.folds_within(new, control):
            # d rose over the step but peaked inside it: a fold passed in one step, its event
            # crossings on the far side.  A shorter step meets the fold as a fall of d
            self.h *= 0.3
            return None
        top = max((p.d_bar for p, _ in self.recent), default=None)
        if top is not None and new.d_bar < MIRROR * top and self.h > JUMP_MIN_STEP * cur.d_bar:
            # a fall of d to below MIRROR of its largest in one step: the mirror branch (see
            # MIRROR), or a step far past a fold; a shorter step tells them apart
            self.h *= 0.3
            return None
        if top is not None and top - new.d_bar > FOLD_NOISE * self.P.tol and self.falls_back(new):
            return self.fold(new, direction)
        err = predictor_error(guess, new)
        new_ds = math.hypot(new.d_bar - cur.d_bar, new.l_bar - cur.l_bar)
        g_new = self.P.event_functions(new.row)
        if self.mid is not None and self.crossed_and_back(self.P.event_functions(self.mid.row), g_new):
            self.h *= 0.3  # an event crossed and crossed back within the step: a shorter one sees it
            return None
        crossed = self.new_crossings(self.g_cur, g_new)
        if not crossed and self.prev is not None:
            stop = self.dipped(control, direction, new, g_new)
            if stop is not None:
                return stop
        if crossed and control == "lambda_0" and self.turned_unseen(new, crossed):
            stop = self.fold(new, direction)
            if stop is None or stop.reason != R.SOLVER_FAILURE:
                return stop
            # the fold could not be located: the crossing is taken as the path saw it
        if crossed:
            stop = self.record(cur, new, crossed, self.g_cur, control)
            if isinstance(stop, Switch):
                return self.enter(stop, new, control, direction)
            if stop is not None:
                return stop
        if self.dense:
            self.emit(new.row, new)
            if self.mid is not None:  # densify's middle row of this chord, if it wants one
                self.mids[(id(cur.row), id(new.row))] = (control, self.mid)
        if self.P.wrinkled and not self.P.closing_watched \
                and ev.zone_width(new.row) > ev.UNWRINKLE_ARMED:
            self.P.closing_watched = True
            g_new = self.P.event_functions(new.row)
        self.prev, self.cur, self.g_cur = cur, new, g_new
        self.zone_clear = self.P.wrinkled and (self.zone_clear or g_new.get(R.WRINKLED_CONTACT, 0.0) > NEAR_CONTACT)
        self.recent = (self.recent + [(new, len(self.rec.rows))])[-RECENT:]
        self.ds = new_ds if new_ds > 0 else (self.ds or 1e-6)
        fac = 0.9 * math.sqrt(self.target_err / max(err, 1e-12))
        self.h = min(new_ds * min(3.0, max(0.25, fac)),
                     self.max_step * max(1.0, REL_STEP * new.l_bar))
        return None

    def dipped(self, control: str, direction: float, new: Point, g_new: dict) -> Stop | None:
        """A terminal event (DIP_KINDS) whose function has a local minimum at the current state,
        above zero at it and at both neighbours (the previous and the new state), but below zero
        in between: the least value is searched (successive parabolas, :func:`locate.least`),
        and where it is below zero the event is located between the last state before it and
        it, and ends the run there.  None where nothing dipped."""
        P, prev, cur = self.P, self.prev, self.cur
        g_prev = P.event_functions(prev.row)
        s0, s1, s2 = (p.coordinate(control) for p in (prev, cur, new))
        if not (s0 - s1) * (s2 - s1) < 0.0:
            return None  # not three states in order along the control
        for key, g1 in self.g_cur.items():
            g0, g2 = g_prev.get(key), g_new.get(key)
            if key.partition(":")[0] not in DIP_KINDS or g0 is None or g2 is None \
                    or not 0.0 < g1 < min(g0, g2):
                continue
            d01, d12 = (g1 - g0) / (s1 - s0), (g2 - g1) / (s2 - s1)
            curv = (d12 - d01) / (s2 - s0)
            vertex = 0.5 * (s0 + s1) - 0.5 * d01 / curv
            if not g0 + d01 * (vertex - s0) + curv * (vertex - s0) * (vertex - s1) < DIP_SHARE * g1:
                continue

            def solve(sig: float, near: Point) -> Point:
                return P.solve(control, sig, near.state.x, near.state.y, full_params(near))

            try:
                sig, g_least, low = least(lambda pt: P.event_functions(pt.row)[key], solve,
                                          {s0: prev, s1: cur, s2: new}, max(abs(s1), 1e-3))
            except SolveFailure:
                continue
            if not g_least < 0.0 or not min(s0, s2) < sig < max(s0, s2):
                continue  # no dip, or one outside the two steps (where no step went)
            a = cur if (sig - s1) * direction > 0.0 else prev
            if a is prev:  # the event lies before the current state: its rows are taken back
                count = next((k for pt, k in self.recent if pt is prev), None)
                if count is not None:
                    self.rec.retract(lambda k, row: k >= count)
            stop = self.record(a, low, [key], P.event_functions(a.row), control)
            if isinstance(stop, Stop):
                return stop
        return None

    def crossed_and_back(self, g_mid: dict, g_new: dict) -> bool:
        """Whether an event function is at or below zero at a step's middle state while above
        zero at both its ends (an event the step crossed and crossed back, unseen at the ends)."""
        return any(g <= 0.0 < min(self.g_cur.get(k, 1.0), g_new.get(k, 1.0))
                   for k, g in g_mid.items() if k not in self.rec.recorded_energy)

    def stuck(self, exc: SolveFailure, pt: Point | None = None, what: str = "",
              beyond: Point | None = None) -> Stop:
        """Every step from ``pt`` (the current state), however short, failed, or (``what``)
        locating an event from it did.  Where a wrinkled zone's edge is already within
        NEAR_CONTACT gaps of a contact edge, the zone model ends there (it cannot be solved
        with a taut part of zero width): the run stops as ``wrinkled_contact`` at ``pt``, its
        gap (and ``beyond``, a state past the contact, where known) in the message.  Otherwise
        a solver failure."""
        pt = self.cur if pt is None else pt
        g = self.P.event_functions(pt.row).get(R.WRINKLED_CONTACT) if self.P.wrinkled else None
        if g is None or g > NEAR_CONTACT:
            why = what or f"continuation step failed at d/(2 r0) = {pt.d_bar:.6g}"
            return Stop(R.SOLVER_FAILURE, pt.d_bar, f"{why}: {exc}", dict(pt.row))
        row = pt.row if self.dense and id(pt.row) in self.states else dict(pt.row)
        row["event"] = R.WRINKLED_CONTACT
        self.rec.events.append(Event(R.WRINKLED_CONTACT, pt.d_bar, None, True, False, row))
        if row is not pt.row:
            self.emit(row, pt)
        gap = (g + 1.0) * ev.WRINKLE_GAP
        where = "" if beyond is None else f", and touches it before d/(2 r0) = {beyond.d_bar:.6g}"
        return Stop(R.WRINKLED_CONTACT, pt.d_bar,
                    f"{ev.STOP_TEXT[R.WRINKLED_CONTACT]}: the zone's edge is {gap:.2g} of the free "
                    f"width from the contact edge {LAST_STATE}" + where
                    + (ev.NO_CLOSER if self.zone_clear else ev.NO_CLOSER_FROM_ONSET), row)

    def closing_zone(self) -> tuple[Point, int] | None:
        """The recent state (and the row count after it) of a watched wrinkled zone already
        narrower than CLOSE_NEAR x UNWRINKLE_WIDTH, the narrowest of them; None otherwise."""
        if not (self.P.wrinkled and self.P.closing_watched):
            return None
        g = lambda p: self.P.event_functions(p.row).get(R.UNWRINKLING, math.inf)  # noqa: E731
        near = min(self.recent, key=lambda t: g(t[0]))
        return near if g(near[0]) < CLOSE_NEAR - 1.0 else None

    def close_zone(self, near: tuple[Point, int], control: str, direction: float,
                   exc: SolveFailure) -> Stop | None:
        """A step failed next to a closing zone: the zone closes at ``near`` (recorded as
        ``unwrinkling`` there, its width in a warning) and the taut model goes on from it.

        A zone closes like the square root of the distance to its closure, so the zone model
        is singular there and its steps converge to spurious zones (J0 200, rho 0.5, r0 1.1,
        volume: steps cut to 1e-7 from d/(2 r0) 0.93722, where the zone was 1.0e-3 of the free
        width, for 37-230 s, then a solver failure).  Rows emitted after ``near`` are taken back.
        """
        pt, count = near
        self.rec.retract(lambda k, row: k >= count)
        self.cur, self.g_cur = pt, self.P.event_functions(pt.row)
        self.rec.warnings.append(
            f"the wrinkled zone closed at d/(2 r0) = {pt.d_bar:.6g}, {ev.zone_width(pt.row):.2g} of the "
            f"free width (not located: the next step failed, {exc.message})")
        switch = self.emit_event(R.UNWRINKLING, pt)
        # the new model starts from the last step's length (no step crossed the closure)
        return self.enter(switch, pt, control, direction, step=self.ds or self.h)

    def touching(self, pt: Point, beyond: Point, exc: SolveFailure) -> Stop:
        """Bottoming out whose location failed next to the contact: the free membrane is
        already within NEAR_BODY x GAP_SLACK of a rigid body at ``pt`` (its gap counts as
        contact within GAP_SLACK), and every trial closer met a degenerate state.  The run
        stops as ``bottomed_out`` at ``pt``, its gap and the solver's message in the message."""
        row = pt.row if self.dense and id(pt.row) in self.states else dict(pt.row)
        row["event"] = R.BOTTOMED_OUT
        self.rec.events.append(Event(R.BOTTOMED_OUT, pt.d_bar, None, True, False, row))
        if row is not pt.row:
            self.emit(row, pt)
        return Stop(R.BOTTOMED_OUT, pt.d_bar,
                    f"{ev.STOP_TEXT[R.BOTTOMED_OUT]}: the free membrane's gap to a rigid body is "
                    f"{pt.row['min_gap']:.2g} (contact within {ev.GAP_SLACK:g}) {LAST_STATE}, "
                    "and it overlaps the body before "
                    f"d/(2 r0) = {beyond.d_bar:.6g} (no state between converges: {exc})", row)

    def confirm_overlap(self, pt: Point, tol: float) -> None:
        """Raise :class:`Unresolved` if the free membrane's overlap with a rigid body at ``pt``
        (solved at ``tol``) is gone when the same state is solved at CONFIRM x ``tol``.  The
        indenter reaching the support is no such noise and is not checked."""
        row = pt.row
        tight = tol * CONFIRM
        if tight < CONFIRM_FLOOR or row["h_d"] <= row["min_gap"] + ev.GAP_SLACK:
            return
        idx = pruned_mesh(pt.state)
        try:
            # at the same d: a noisy state's lam(0) may have no tight state near it (J0 5,
            # rho 0.001, r0 at the pressure maximum: 20,000 nodes exceeded in lam(0), 1,271
            # nodes in d)
            q = self.P.solve("d", pt.d_bar, pt.state.x[idx], pt.state.y[:, idx], full_params(pt), tol=tight)
        except SolveFailure:
            return  # nothing to weigh it by: the overlap as solved
        # located, the overlap is GAP_SLACK: a real one stays so at the tighter tolerance, a
        # crossing of noise falls to ~0
        if q.row["min_gap"] + CONFIRM_SHARE * ev.GAP_SLACK > 0.0:
            raise Unresolved.overlap(pt.d_bar, row["min_gap"], q.row["min_gap"], tol, tight)

    def jumped(self, guess, new: Point) -> bool:
        """Whether ``new`` lies more than JUMP step lengths off the predicted state, in the
        path coordinates (d/(2 r0), lam(0)/r0).  A smooth path deviates from the secant by
        its curvature times the step squared (sharp turns of the main case: ~2 steps)."""
        off, h = self.offset(guess, new)
        # a state's lam(0)/r0 scatters by ~0.1 tol (tol 1e-3 near first contact: 7e-5 between
        # states 1e-6 apart in d), so no deviation below tol is taken for a jump
        return off > JUMP * max(h, self.P.tol)

    def offset(self, guess, new: Point) -> tuple[float, float]:
        """(distance of ``new`` from the predicted state, length of the predicted step), in
        the path coordinates (d/(2 r0), lam(0)/r0); (0, 0) for a guess of another model."""
        cur = self.cur
        lay = new.state.problem.layout
        if guess[1].shape[0] != lay.n:
            return 0.0, 0.0
        l_pred = guess[1][lay.cap[0], 0] / self.P.r0
        d_pred = 1.0 - guess[2][3] / (2.0 * self.P.r0)
        return (math.hypot(new.d_bar - d_pred, new.l_bar - l_pred),
                math.hypot(d_pred - cur.d_bar, l_pred - cur.l_bar))

    def overshot(self, guess, new: Point, control: str) -> bool:
        """Whether a long step (longer than the cap MAX_STEP times max(1, lam(0)/r0), which bounds
        the predicted step: the converged one is longer where the path turns) passed a fold in d
        and converged on another branch.

        Such a step lands near its prediction, so :meth:`jumped` does not see it (J0 50,
        rho 0.9, r0 2, dense: a step from d/(2 r0) 0.479 to 0.670, 0.04 off its prediction in a
        step of 0.20, while this branch folds at d_max 0.6676, as DOP853 shooting confirms; the
        far branch then ran to a fold of its own at 0.8125).  One solve at the middle of the
        step, from the secant of the two states before it (this branch), tells: on one smooth
        branch the middle state lies off the chord by curvature x step^2 / 8, a quarter of the
        end's prediction error (curvature x step^2 / 2 at least); off the far branch's chord by
        far more.  A failed middle solve is taken as a jump too (the step is only cut).
        """
        cur, prev = self.cur, self.prev
        h = math.hypot(new.d_bar - cur.d_bar, new.l_bar - cur.l_bar)
        if h <= LONG_STEP * MAX_STEP * max(1.0, REL_STEP * cur.l_bar):
            return False
        s_cur, s_new = cur.coordinate(control), new.coordinate(control)
        mid_s = 0.5 * (s_cur + s_new)
        s_prev = prev.coordinate(control)
        if s_cur == s_prev:
            return False
        try:
            mid = self.P.solve(control, mid_s, *blend(prev, cur, (mid_s - s_cur) / (s_cur - s_prev)))
        except SolveFailure:
            return True
        dev = math.hypot(mid.d_bar - 0.5 * (cur.d_bar + new.d_bar), mid.l_bar - 0.5 * (cur.l_bar + new.l_bar))
        if dev > max(self.offset(guess, new)[0], self.P.tol, OVERSHOOT_FLOOR * h):
            return True
        self.mid = mid  # a state of this branch, kept for densify
        return False

    def folds_within(self, new: Point, control: str) -> bool:
        """Whether d/(2 r0) peaks inside a step in lam(0) that ends above where it began.

        The path rises in d up to its first fold, which ends it; a fold is seen as a fall of d
        below the recent states (:meth:`falls_back`).  A long step can pass the fold and come
        down the far side to a d still above the step's start: J0 15, rho 0.2, r0 1.3, a dense
        step from lam(0)/r0 2.49 (d/(2 r0) 0.42862) to 2.98 (0.42995) passed the fold at 2.82
        (d_max/(2 r0) 0.43024) and crossed local failure on the far branch, which was reported
        as the failure.  The quadratic in lam(0) through the step's middle state (a long step's,
        :meth:`overshot`) or the state before it, the step's start and its end (in path order,
        monotone in lam(0)) peaks inside the step, above both ends by more than the fold noise,
        only if d turned there.  A peak of the quadratic where the path is smooth and monotone
        only cuts the step, at no solve (J0 200, rho 0.9, r0 2: one cut, 2 solves more).
        """
        if control != "lambda_0" or new.d_bar <= self.cur.d_bar:
            return False  # a step in d cannot turn in d; a fall of d is falls_back's
        peak = self.step_peak(new)
        return peak is not None and peak[1] - max(self.cur.d_bar, new.d_bar) > FOLD_NOISE * self.P.tol

    def step_peak(self, new: Point) -> tuple[float, float] | None:
        """(lam(0)/r0, d/(2 r0)) of the maximum inside the step from ``cur`` to ``new`` of the
        quadratic in lam(0) through the step's middle state (or the state before it), its start
        and its end; None where that quadratic has no maximum inside the step."""
        # three states in path order, monotone in lam(0): where lam(0) turns (J0 200, rho 0.9,
        # r0 2 at d/(2 r0) 0.618) d is no function of it
        seq = (self.cur, self.mid, new) if self.mid is not None else (self.prev, self.cur, new)
        if seq[0] is None:
            return None
        (s0, d0), (s1, d1), (s2, d2) = ((p.l_bar, p.d_bar) for p in seq)
        if not (s0 < s1 < s2 or s0 > s1 > s2):
            return None
        c1 = (d1 - d0) / (s1 - s0)
        c2 = ((d2 - d1) / (s2 - s1) - c1) / (s2 - s0)  # half the quadratic's second derivative
        if c2 >= 0.0:
            return None  # convex: no interior maximum
        s_v = 0.5 * (s0 + s1) - 0.5 * c1 / c2  # the vertex, where d' = c1 + c2 (2 s - s0 - s1) = 0
        lo, hi = sorted((self.cur.l_bar, new.l_bar))
        if not lo < s_v < hi:
            return None
        return s_v, d0 + (s_v - s0) * (c1 + c2 * (s_v - s1))

    def turned_unseen(self, new: Point, crossed) -> bool:
        """Whether a step that crossed a terminal event passed a fold whose fall of d lies within
        the path tolerance's noise (below FOLD_NOISE x it, so :meth:`falls_back` never saw it).

        J0 15, rho 0.01, r0 1.315 at a failure map's path tol 1e-2: the loose states' d fell by
        7.4e-6 over the step that crossed local failure, and local failure was reported at
        0.0389967, on the far side of the fold at d_max/(2 r0) 0.0390073 (lam(0)/r0 2.858
        against 2.945), which the path at 1e-3 and the curves stop at.  Where the path runs
        looser than the reporting tolerance and its d fell at all in such a step, the recent
        largest state and the new one are solved again at the reporting tolerance (two solves,
        only there) and the fold is taken if d falls by more than that tolerance's noise.
        """
        if self.tol >= self.P.tol or not self.recent or not any(
                ev.is_terminal(k, self.stop_on_energy, self.stop_at_shank) for k in crossed):
            return False
        top = max((p for p, _ in self.recent), key=lambda p: p.d_bar)
        peak = self.step_peak(new)
        if new.d_bar < top.d_bar:
            weigh = top
        elif peak is not None and peak[1] > max(self.cur.d_bar, new.d_bar):
            # d rose over the step, but its quadratic peaks inside it by less than the path
            # tolerance's noise (folds_within): J0 12, rho 0.15, r0 1.1 at path tol 1e-2, the
            # step from lam(0)/r0 3.008 to 3.158 peaked at 3.134, 8e-6 above its ends, and
            # local failure was reported at 3.149, past the fold at 3.143 (d 3.8e-7 below
            # d_max).  Weighed at the reporting tolerance at the peak and the step's end
            idx = pruned_mesh(new.state)
            try:
                weigh = self.P.solve("lambda_0", peak[0], new.state.x[idx], new.state.y[:, idx],
                                     full_params(new), tol=self.tol)
            except SolveFailure:
                return False
        else:
            return False
        try:
            a, b = (solved_again(self.P, p, self.tol) if p.state.tol > self.tol else p
                    for p in (weigh, new))
        except SolveFailure:
            return False  # no tight states to weigh it by: the crossing as the path saw it
        return a.d_bar - b.d_bar > FOLD_NOISE * self.tol

    def falls_back(self, new: Point) -> bool:
        """Whether a fall of d seen at the path tolerance holds at the reporting tolerance.

        A path state's d is only as good as the path tolerance: J0 10, rho 0.01, r0 1.1 at
        path tol 1e-2 (a failure map's) gave d/(2 r0) 3.0e-4 and then 2.4e-4 at a larger lam(0)
        just after first contact, and stopped at a "limit point" there, while the path at 1e-3
        rises monotonically to local failure at 0.0762.  So the largest recent state and the
        new one are solved again at the reporting tolerance (two solves, only where d fell) and
        the fold is taken only if d still falls there.  Where the path already runs at the
        reporting tolerance, a fall within a model's first steps is weighed at CONFIRM times
        it, and :class:`Unresolved` is raised if d rises there.
        """
        top = max((p for p, _ in self.recent), key=lambda p: p.d_bar)
        # the path's states already at the reporting tolerance: a fall within the first steps
        # of a model (fewer than RECENT states since the switch) is weighed at CONFIRM times it,
        # and one that is gone there is that tolerance's noise (Unresolved).  At tol 1e-3 the
        # zone model's first states next to wrinkling onset fell by 6.4e-6 and 1.7e-5 within a
        # step (J0 15, rho 0.2, r0 1.1, volume; J0 50, rho 0.01, r0 1.001, constant), and a fold
        # was taken there (0.43473, 0.00351), where tol 1e-6 reaches a fold at 0.61594 and a
        # slack meridian at 0.00641.  Weighing every fall so doubled the tol 1e-3 stress cases'
        # time (two solves at 1e-5 per fold, next to a neutral sphere 20 s and more)
        if self.tol >= self.P.tol and len(self.recent) >= RECENT:
            return True
        tight = self.tol if self.tol < self.P.tol else self.P.tol * CONFIRM
        if tight < CONFIRM_FLOOR:
            return True
        try:
            a, b = (solved_again(self.P, p, tight) for p in (top, new))
        except SolveFailure:
            return True  # no tight state to weigh it by: the fold as the path saw it
        falls = a.d_bar - b.d_bar > FOLD_NOISE * tight
        if not falls and self.tol >= self.P.tol:
            raise Unresolved(new.d_bar, self.P.tol,
                             f"the path fell back in d by {top.d_bar - new.d_bar:.2g} within a step "
                             f"at tol {self.P.tol:g}, and at tol {tight:g} the same states rise")
        return falls

    def fold(self, new: Point, direction: float) -> Stop | None:
        """The path turned back in d: locate the fold (the maximum of d, :func:`locate_fold`,
        between the neighbours of the recent state of largest d), record the events met
        before it, and stop there (``limit_point``).

        Under displacement control there is no equilibrium nearby past the largest d, so the
        path beyond (d falling as lam(0) goes on) is not followed.  Rows emitted past the fold
        (a fold found behind the current state) are taken back.
        """
        P, cur = self.P, self.cur
        seq = [p for p, _ in self.recent] + [new]
        i = max(range(len(seq) - 1), key=lambda k: seq[k].d_bar)
        bracket = seq[max(i - 1, 0):i + 2]
        try:
            f = locate_fold(P, bracket, self.tol)
        except SolveFailure as exc:
            if isinstance(exc, NoFold) and self.tol >= P.tol and P.tol * CONFIRM >= CONFIRM_FLOOR:
                # at the reporting tolerance d fell, but rises beyond: no fold that tolerance
                # resolves (J0 15, rho 0.2, r0 1.1 at tol 1e-3, the wrinkled zone's first
                # states; at tol 1e-4 the path goes on to its fold at 0.6159354)
                raise Unresolved(cur.d_bar, P.tol,
                                 f"the path fell back in d, and {exc.message}") from None
            return Stop(R.SOLVER_FAILURE, cur.d_bar, f"locating the limit point in d: "
                                                     f"{exc.message}", dict(cur.row))
        sgn = 1.0 if new.l_bar > bracket[0].l_bar else -1.0  # lam(0)'s direction at the fold
        if sgn * (f.l_bar - cur.l_bar) > 0.0:  # ahead of cur: events met on the way to it
            crossed = self.new_crossings(self.g_cur, P.event_functions(f.row))
            if crossed:
                stop = self.record(cur, f, crossed, self.g_cur, "lambda_0")
                if isinstance(stop, Switch):
                    return self.enter(stop, f, "lambda_0", direction)
                if stop is not None:
                    return stop
        else:
            first = self.recent[max(i - 1, 0)][1]  # rows after the bracket's first state
            self.rec.retract(lambda k, row: k >= first and sgn * (row["lambda_0_bar"] - f.l_bar) > 0.0)
        row = dict(f.row, event=R.LIMIT_POINT)
        self.rec.events.append(Event(R.LIMIT_POINT, f.d_bar, None, True, False, row))
        self.emit(row, f)
        return Stop(R.LIMIT_POINT, f.d_bar,
                    f"{ev.STOP_TEXT[R.LIMIT_POINT]}: d_max/(2 r0) = {f.d_bar:.9g}, "
                    f"F/(G r0) = {f.row['F_bar']:.9g} at lam(0)/r0 = {f.l_bar:.9g}"
                    # how near local failure the snap starts (past the fold d falls, on the
                    # grid's small indenters down to J = J0: tests/test_folds.py)
                    + (f", max J/J0 = {f.row['J_max_over_J0']:.4g}"
                       if math.isfinite(f.row.get("J_max_over_J0", math.nan)) else ""), row)

    def enter(self, switch: Switch, new: Point, control: str, direction: float,
              step: float | None = None) -> Stop | None:
        """A located event changes the model at ``switch.point``: go on with the four-region
        model (shank contact) or the zone model (wrinkling onset) from there.

        The first state of the new model sits just past the event (1e-4 of the step that crossed
        it; a shank 1e-3 phi_c1 long, or a zone ~sqrt of that step wide, in the guess), so no
        event can hide between the two models.
        """
        sw = switch.point
        g_sw = self.P.event_functions(sw.row)
        if step is None:  # the step that crossed the event
            step = abs(new.coordinate(control) - self.cur.coordinate(control))
        dsig = 1e-4 * step
        # the contact state is polished at the reporting tolerance, its mesh fit for that; the
        # path goes on at its own tolerance, so the switch to the shank starts on the path's
        # mesh (the refined one made the switch and the next steps 2-3 times dearer)
        x = self.cur.state.x if self.cur.state.x.size < sw.state.x.size else None
        to, what = {R.SHANK_CONTACT: (lambda *a: self.P.to_shank(*a, x), "entering contact with the shank"),
                    R.WRINKLING: (self.P.to_wrinkled, "opening the wrinkled zone"),
                    R.UNWRINKLING: (self.P.to_taut, "closing the wrinkled zone")}[switch.kind]
        new = failure = None
        P, used = self.P, 1.0
        nearer = []  # the new model's states at the offsets passed over, nearest the switch first
        # every try starts from the switch's own model: a try after one that converged (its
        # state below the switch in d) found the new model's flags set, and solved the taut
        # state with the zone model (J0 8, rho 0.3, r0 1.1 at tol 1e-2: an IndexError, which
        # ended the failure map's whole (J0, rho) group)
        before = kept = (P.shank, P.wrinkled, P.closing_watched)
        for offset in SWITCH_OFFSETS:
            P.shank, P.wrinkled, P.closing_watched = before
            try:
                cand = to(sw, control, sw.coordinate(control) + direction * offset * dsig)
            except SolveFailure as exc:
                failure = failure or exc
                P.shank, P.wrinkled, P.closing_watched = kept  # the model of the state kept
                if new is not None:  # a farther try failed
                    break
                continue
            if new is not None:
                nearer.append(new)
            new, used = cand, offset
            kept = (P.shank, P.wrinkled, P.closing_watched)
            if new.d_bar >= sw.d_bar - FOLD_NOISE * P.tol:
                break
            # the new model's first state lies below the switch in d, where the two models
            # differ by more than the step's rise: farther on, so the table does not go back in
            # d (J0 200, rho 0.5, r0 1.1, volume, tol 1e-8: a zone closed 1e-3 of the free width
            # wide, the taut state 4e-8 further in lam(0) 1.65e-10 lower in d; lam(0) rises
            # 0.037 d per unit there, so 10 times farther lies 1.3e-9 above)
        dsig *= used
        if new is None:
            return Stop(R.SOLVER_FAILURE, sw.d_bar, f"{what}: {failure.message}", dict(sw.row))
        g_new = self.P.event_functions(new.row)
        if switch.kind == R.UNWRINKLING:
            # the taut state next to a just-closed zone has a hoop tension ~0 (a zone 1e-5
            # wide has just gone): a new onset is a later sign change, not this one
            g_sw = dict(g_sw, **{R.WRINKLING: g_new[R.WRINKLING]})
        crossed = self.new_crossings(g_sw, g_new)
        # an event the new model's first state has crossed is located between it and a state of
        # the new model nearer the switch that has not (one passed over above), and polished at
        # the reporting tolerance.  Recorded at the first state itself, its row was that state
        # at the path tolerance, up to 1e-3 of a step past the event (the main case at a failure
        # map's path tolerance 1e-2: the shank's first state 10 offsets on, past local failure
        # 3.3e-5 after shank contact, reported at 0.6640346441 instead of 0.6640311770)
        lo = next((c for c in reversed(nearer)
                   if all(P.event_functions(c.row)[k] > 0.0 for k in crossed)), None)
        if crossed and lo is not None:
            stop = self.record(lo, new, crossed, P.event_functions(lo.row), control)
            if isinstance(stop, Stop):
                return stop
            if isinstance(stop, Switch):
                self.cur = new
                return self.enter(stop, new, control, direction)
        elif crossed:  # within 1e-4 of a step of the switch: recorded at that state
            stop = self.record(None, new, crossed, g_sw)
            if isinstance(stop, Stop):
                return stop
            if isinstance(stop, Switch):  # the other switch, right after this one
                self.cur = new
                return self.enter(stop, new, control, direction)
        if self.dense:
            self.emit(new.row, new)
        self.prev, self.cur, self.g_cur = None, new, g_new
        self.recent = [(new, len(self.rec.rows))]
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
        recorded there.  Returns the terminal :class:`Stop`, a :class:`Switch` to the shank
        model, or None.
        """
        P = self.P
        end, located = b, []
        order = ev.crossing_order(crossed, g_a, P.event_functions(b.row))
        switches = (R.SHANK_CONTACT, R.WRINKLING, R.UNWRINKLING)
        if a is not None:
            # past a change of model (the shank, a wrinkled zone opening or closing) this
            # model's states do not hold: located first, such an event ends the bracket and no
            # event beyond it is searched for in this model
            order = [k for k in order if k in switches] + [k for k in order if k not in switches]
        for key in order:
            if a is None:
                located.append((key, None, b))
                continue
            if end is not b and P.event_functions(end.row)[key] > 0.0:
                continue  # crosses after the terminal event already located
            loc = Locator(P, a, end, key, control, self.tol)
            try:
                sig = loc.root()
                pt = loc.loose(sig)
            except (SolveFailure, ValueError, ZeroDivisionError) as exc:
                if end is b and key in switches and self.terminal_first(a, b, key, crossed, control):
                    # a terminal event ends the run before the model would change: the switch,
                    # whose location failed, is never needed
                    return self.record(a, b, [k for k in crossed if k not in switches], g_a, control)
                near = loc.nearest(a)
                g_near = P.event_functions(near.row)
                earlier = [k for k in order if k != key and k not in {done for done, _, _ in located}
                           and g_near.get(k, 1.0) <= 0.0]
                if earlier:
                    # another event is crossed already at the state nearest this one's root, so
                    # it comes first and is located in [a, near] (J0 1.5, rho 0.2, r0 1.01, tol
                    # 1e-8: the free membrane lay on the support, its gap ~0 from d/(2 r0) 0.52,
                    # so the interpolated order put bottoming out first; its location failed
                    # at 0.7168, and the stop was bottomed_out there, past the local failure
                    # at 0.6345 the same step had crossed)
                    stop = self.record(a, near, earlier, g_a, control)
                    if stop is not None:
                        return stop
                if key == R.BOTTOMED_OUT:
                    self.confirm_overlap(b, P.tol)  # a root not found may be a crossing of noise
                if key == R.BOTTOMED_OUT and g_near[key] <= NEAR_BODY * ev.GAP_SLACK / P.r0:
                    return self.touching(near, b, exc)
                return self.stuck(exc, near, f"locating {key}", b)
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
                    if key == R.BOTTOMED_OUT:  # no overlap at the reporting tolerance to polish?
                        self.confirm_overlap(pt, P.tol)
                    return Stop(R.SOLVER_FAILURE, a.d_bar, f"locating {key}: {exc}", dict(a.row))
                if (key == R.BOTTOMED_OUT
                        and P.event_functions(pt.row)[key] > GAP_JUMP * ev.GAP_SLACK / P.r0):
                    # the "root" is a bracket shrunk onto a jump of the gap, not a gap closing:
                    # the overlap at b may be the tolerance's noise (confirm_overlap raises
                    # Unresolved then, and the run is repeated at a tighter tolerance)
                    self.confirm_overlap(b, P.tol)
            out = self.emit_event(key, pt)
            if out is not None:
                return out
        return None

    def terminal_first(self, a: Point, b: Point, switch: str, crossed, control: str) -> bool:
        """Whether a terminal event crossed between a and b lies before ``switch`` (whose
        location failed): located at the path tolerance, the switch's function is still > 0
        there.  J0 1.5, rho 0.2, r0 1.01 (volume, wrinkled): the step from d/(2 r0) 0.607 to
        0.798 crossed shank contact, local failure and bottoming out; the free membrane already
        lay 1e-7 from the support at 0.607, and every shank trial met a singular Jacobian (a
        solver failure before)."""
        P = self.P
        terminal = [k for k in crossed if k != switch
                    and ev.is_terminal(k, self.stop_on_energy, self.stop_at_shank)
                    and k not in (R.SHANK_CONTACT, R.WRINKLING, R.UNWRINKLING)]
        for key in terminal:
            loc = Locator(P, a, b, key, control, self.tol)
            try:
                pt = loc.loose(loc.root())
            except (SolveFailure, ValueError, ZeroDivisionError):
                continue
            if P.event_functions(pt.row).get(switch, 1.0) > 0.0:
                return True
        return False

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

        The rows up to a wrinkling onset are placed as a run that stops there places them (on
        the axes its rows span), so a run past onset is the same as ``wrinkling="stop"`` up to
        it (issue 14); the chords after it on the whole table's axes.
        """
        P, rec = self.P, self.rec
        model = (P.shank, P.wrinkled, P.closing_watched)
        try:
            for _ in range(passes):
                added = []
                onset = next((i for i, r in enumerate(rec.rows)
                              if R.WRINKLING in str(r.get("event") or "").split(";")), None)
                wanted = (densify.inserts(rec.rows) if onset is None else
                          densify.inserts(rec.rows[:onset + 1])
                          + [(i, k) for i, k in densify.inserts(rec.rows) if i >= onset])
                for i, k in wanted:
                    a = self.states.get(id(rec.rows[i]))
                    b = self.states.get(id(rec.rows[i + 1]))
                    if a is None or b is None or model_of(a) != model_of(b):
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
        P.shank, P.wrinkled = model_of(a)
        g_a, g_b = P.event_functions(a.row), P.event_functions(b.row)
        out = []
        noise = FOLD_NOISE * P.tol
        low, b_top = min(a.d_bar, b.d_bar), max(a.d_bar, b.d_bar)  # rows rise from a to b in d
        kept = self.mids.get((id(a.row), id(b.row)))
        for j in range(1, k + 1):
            sig = sa + j * (sb - sa) / (k + 1)
            # on the coarser of the two meshes (an event row next to a path row is refined)
            lo, hi = (a, b) if a.state.x.size >= b.state.x.size else (b, a)
            s_lo, s_hi = lo.coordinate(control), hi.coordinate(control)
            if kept is not None and kept[0] == control and 2 * j == k + 1:
                pt = kept[1]  # solved at this very sig when the step was checked (overshot)
            else:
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
            span = 0.25 * (abs(dd) + abs(dl))
            if max(min(a.l_bar, b.l_bar) - pt.l_bar, pt.l_bar - max(a.l_bar, b.l_bar)) > span:
                # converged on another branch: lam(0) outside both neighbours' range by more
                # than a quarter of their distance (J0 50, rho 0.9, r0 2: a row at d 0.642 with
                # lam(0)/r0 0.91 between 1.19 and 1.05)
                continue
            if not low - noise <= pt.d_bar <= b_top + noise:
                # the path between a and b is monotone in d (every fold ends it), so a row
                # outside [the last row kept, b] is another branch or d's own error at the path
                # tolerance (neo-Hookean, rho 0.001, r0 at the pressure maximum, constant
                # pressure, tol 1e-3: lam(0) rows at d/(2 r0) 0.000465 and 0.000493 between
                # 0.0003 and 0.00048, lam(0) within 6e-5 of monotone), and would put the table
                # back in d
                continue
            low = max(low, pt.d_bar)
            out.append(pt)
        return out

    def emit_event(self, key: str, pt: Point):
        """Emit the row of a located event; a :class:`Stop` or :class:`Switch` if it ends the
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
            for dp in self.P.profiles_at:
                # a profile asked at the end itself: the end's state is it (its own event was
                # crossed in the same step and lost to the stop, with a warning "beyond the end")
                if dp not in rec.profiles and math.isclose(dp, pt.d_bar, rel_tol=1e-12):
                    rec.profiles[dp] = profile(pt.state)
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
        if kind == R.BOTTOMED_OUT and terminal:
            self.confirm_overlap(pt, self.tol)
        row["event"] = kind if formula is None else f"{kind}:{formula}"
        rec.events.append(Event(kind, pt.d_bar, formula, terminal, False, row))
        self.emit(row, pt)
        if kind in (R.SHANK_CONTACT, R.WRINKLING, R.UNWRINKLING) and not terminal:
            return Switch(pt, kind)
        if terminal:
            return Stop(kind, pt.d_bar, ev.stop_text(kind, self.P.material), row)
        return None
