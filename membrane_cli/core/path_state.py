"""One case's solves along a path: the states it converges, the switches between models and
the event functions of each state.

:class:`Continuation` holds what every solve of a case shares (material, inflation, indenter,
pressure mode, tolerance, which model holds: three regions, the shank, a wrinkled zone) and
solves a state at a prescribed indenter displacement d or pole stretch lam(0).  The path
itself (steps, events, folds) is :mod:`membrane_cli.core.path_run`.

Symbols (thesis): d_bar = d / (2 r0) (Fig. 4.1), l_bar = lam(0) / r0 (4.4), phi_c1, phi_c2 the
contact edges (4.2, 4.3), p the pressure, h_d the indenter tip height.
"""

from __future__ import annotations

import math
import time
from typing import Sequence

import numpy as np

from . import events as ev
from . import results as R
from .bvp import COARSE_TOL, STALL_FACTOR, SolveFailure, pruned_mesh, solve_state
from .guesses import convert_params, full_params
from .materials import Material
from .measures import measure
from .model import LAYOUT3, LAYOUT3W, LAYOUT4, LAYOUT4W, Problem
from .point import Point
from .sphere import first_contact_edges, penetration_energies, sphere_guess, sphere_row
from .wrinkling import edge_slopes, merge_free, zone_guess

#: node cap of one solve: NODE_FLOOR (at tol 1e-3, scaled like tol^(-1/4), the node count of
#: fourth-order collocation) or NODE_GROWTH times its guess's mesh, if more.  A solve from a poor
#: guess that wanders refines without end (first contact of J0 200, rho 0.01, r0 1.01 spent 16 s
#: reaching 20000 nodes before failing; J0 1.5, rho 0.001, r0 1.001 two zone-model solves at tol
#: 1e-3 36 s reaching 5000); a converging one needs a few times its guess's nodes at most, so a
#: capped failure is cut and retried at once
NODE_FLOOR, NODE_GROWTH = 500, 10
#: NODE_GROWTH under volume control (every failure map's pressure).  Of 1,380 warm solves of the
#: default failure map's paths (J0 5, corrected E_p, r0 1.0006-1.3) the largest grew its mesh
#: 7.4-fold, three more than 4-fold, 99 % less than 2-fold, while the 13 that reached a cap of 10
#: times and failed took 16.8 of its 52.6 s of solves; at 4 the map's paths take a quarter less
#: time, their events within 4.7e-9 of before, every stop the same (and the stress matrix's
#: 826 cases at tol 1e-3 end where they did, to the digit).  Not under constant pressure: at
#: the pressure maximum, where the sphere is neutral, steps near first contact need the larger
#: meshes, and with 4 two stress cases at tol 1e-3 ended elsewhere (J0 50, rho 0.2:
#: bottomed_out at d/(2 r0) 3e-4 instead of limit_point at 0.547; J0 1000, rho 0.001: a fold
#: at 4.8e-4 instead of 0.0137)
NODE_GROWTH_VOLUME = 4
#: node cap of the coarse first-contact solves (tol 1e-3 needs a few dozen to a few hundred)
FIRST_CONTACT_NODES = 2000
#: first contact is tried at the requested d/(2 r0), then at these fractions of it: a barely
#: inflated sphere (r0 1.001-1.01) under a small indenter converges nearer the point-contact limit
#: where the guess of first_contact_edges is best (J0 200, rho 0.01, r0 1.01: 1e-4 fails, 1e-5
#: converges on 41 nodes), and the path steps up from there
FIRST_CONTACT_FRACTIONS = (1.0, 0.1, 0.01)
#: where no first contact converges at ``r0`` itself, it is reached from the spheres inflated
#: to 1 + 2^k (r0 - 1), k = 1 .. INFLATED_DOUBLINGS, up to r0 = INFLATED_MAX
#: (Continuation.from_inflated).  Barely inflated spheres under a small indenter fail the cold
#: guess in bands of r0: J0 5, rho 0.01 at r0 - 1 = 1.6e-4-2.7e-4, rho 0.005 at 7e-5-2.7e-4, and
#: the failure map's default grid reached them (J0 30, rho 0.005, r0 1.00035: solver_failure
#: "first contact"), while from r0 - 1 = 1e-3 the first contact converges at every rho measured
INFLATED_DOUBLINGS, INFLATED_MAX = 5, 1.01
#: where the first state converges coarse but not at the path tolerance, it is approached
#: from these multiples of its d (Continuation.from_above)
FROM_ABOVE = (10.0, 100.0)
#: how many times the deep state's nodes a state on the way back from it may take
BACK_NODES = 4
#: largest difference in lam(0)/r0 between that state and the coarse one at the same d (tol
#: 1e-3 puts lam(0)/r0 near the tight value: J0 5, rho 0.2 at d/(2 r0) 1e-4 differ by 1.2e-6)
BRANCH_GAP = 1e-2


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
        elif control == "lambda_0":
            kw["lam0"] = value * r0
        # "cap_equator" prescribes a condition, not a value (model.Problem)
        return Problem(**kw)

    def solve(self, control: str, value: float, x, y, params, tol: float | None = None,
              cold: bool = False, max_nodes: int | None = None,
              guess_tol: float | None = None) -> Point:
        """Solve at ``control = value`` from guess mesh x, states y, full params
        (phi_c1, phi_c2, p, h_d, phi_s, phi_w1, phi_w2).

        ``cold``: the guess is rough (first contact, model switch): solve in two passes.  A
        warm start from the predictor goes straight to the tolerance; if that fails it is
        retried in two passes before the step is given up.  A warm guess comes from states
        converged at ``guess_tol`` (default: the path tolerance); its Newton is given up where
        it stalls far above that (bvp.STALL_FACTOR).
        """
        pr = self.problem(control, value)
        params = convert_params(params, pr)
        tol = self.tol if tol is None else tol
        if max_nodes is None:
            growth = NODE_GROWTH_VOLUME if self.pressure == "volume" else NODE_GROWTH
            max_nodes = max(NODE_FLOOR * (COARSE_TOL / tol) ** 0.25, growth * np.size(x))
        nodes = int(min(self.max_nodes, max_nodes))
        # (tol 1e-3 and looser: solve_bvp as it is, every run at the default tolerances unchanged)
        stall = (None if cold or tol >= COARSE_TOL
                 else STALL_FACTOR * max(tol, self.tol if guess_tol is None else guess_tol))
        # Newton's trial iterates may leave the physical states (a negative stretch, an angle
        # logit overflowing): solve_bvp rejects them or fails, which is handled here, so
        # numpy's RuntimeWarnings about them are noise and kept off stderr
        with np.errstate(all="ignore"):
            return self._solve(pr, control, value, x, y, params, tol, cold, nodes, stall)

    def _solve(self, pr: Problem, control: str, value: float, x, y, params, tol: float,
               cold: bool, nodes: int, stall: float | None) -> Point:
        t0 = time.perf_counter()
        try:
            try:
                st = solve_state(pr, x, y, params, tol=tol, max_nodes=nodes, two_pass=cold,
                                 stall=stall)
            except SolveFailure as exc:
                # a Newton stalled on the guess's mesh (status 4) stalls again from the same guess
                # in the retry's coarse pass (the same iterates; barely inflated spheres at tol
                # 1e-6: 0 of 25 such retries converged, 0.4 s each)
                if cold or tol >= COARSE_TOL or exc.status == 4:
                    raise
                st = solve_state(pr, x, y, params, tol=tol, max_nodes=nodes, two_pass=True,
                                 stall=stall)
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
        :func:`~membrane_cli.core.sphere.first_contact_edges`.

        Solved coarse (tol 1e-3, at most FIRST_CONTACT_NODES nodes) and then refined to the
        path tolerance (:meth:`tightened`, else :meth:`from_above`); tried at ``d_bar`` and, if
        the coarse solve fails, nearer the point-contact limit (FIRST_CONTACT_FRACTIONS), where
        the guess is better; where none of those converges, from a more inflated sphere's first
        state (:meth:`from_inflated`).
        """
        failure, coarse = None, False
        for frac in FIRST_CONTACT_FRACTIONS:
            d = d_bar * frac
            try:
                pt = self.coarse_contact(d)
            except SolveFailure as exc:
                failure = failure or exc
                continue
            coarse = True
            if self.tol >= COARSE_TOL:
                return pt
            try:
                return self.tightened(pt, d)
            except SolveFailure as exc:
                try:
                    return self.from_above(d, pt)
                except SolveFailure:
                    # the tolerance is what fails, not the state: say which one works
                    failure = failure or SolveFailure(exc.status, (
                        f"{exc.message}; the first state converges at tol {COARSE_TOL:g} but "
                        f"not at {self.tol:g} (the tolerance is unreachable here)"))
        if not coarse:  # the cold guess failed at every d, not the tolerance
            try:
                pt = self.from_inflated(d_bar)
                return pt if self.tol >= COARSE_TOL else self.tightened(pt, pt.d_bar)
            except SolveFailure:
                raise failure from None
        raise failure

    def from_inflated(self, d_bar: float) -> Point:
        """The coarse first state at ``self.r0`` reached from a more inflated sphere's: the first
        contact at 1 + 2^k (r0 - 1) (the smallest k that converges, see INFLATED_DOUBLINGS),
        each inflation halved back to r0 at the same d/(2 r0), every state the guess of the next.

        Measured (J0 30, rho 0.005, r0 1.00035, where every cold first contact failed): from
        r0 1.0007 at d/(2 r0) 1e-4 it converges on 84 nodes in 0.04 s.
        """
        found = None
        for k in range(1, INFLATED_DOUBLINGS + 1):
            r_k = 1.0 + (self.r0 - 1.0) * 2.0**k
            if r_k > INFLATED_MAX:
                break
            helper = self.at_inflation(r_k)
            for frac in FIRST_CONTACT_FRACTIONS:
                try:
                    found = helper.coarse_contact(d_bar * frac)
                    break
                except SolveFailure:
                    continue
                finally:
                    self.n_solves += helper.n_solves
                    self.solve_time += helper.solve_time
                    helper.n_solves, helper.solve_time = 0, 0.0
            if found is not None:
                break
        if found is None:
            raise SolveFailure(3, f"no first contact from the spheres inflated up to r0 {INFLATED_MAX:g}")
        pt, d = found, found.d_bar
        for j in range(k - 1, -1, -1):
            P = self if j == 0 else self.at_inflation(1.0 + (self.r0 - 1.0) * 2.0**j)
            try:
                pt = P.solve("d", d, pt.state.x, pt.state.y, full_params(pt),
                             tol=max(self.tol, COARSE_TOL), cold=True, max_nodes=FIRST_CONTACT_NODES)
            finally:
                if P is not self:
                    self.n_solves += P.n_solves
                    self.solve_time += P.solve_time
        return pt

    def at_inflation(self, r0: float) -> "Continuation":
        """A continuation of this case at another inflation (for :meth:`from_inflated`)."""
        return Continuation(self.material, r0, self.rho, self.pressure, self.tol, self.max_nodes,
                            wrinkling=self.wrinkling)

    def coarse_contact(self, d: float) -> Point:
        """The state at ``d`` from the cut sphere, at tol COARSE_TOL (or the path's, if looser)."""
        a, b = first_contact_edges(self.r0, self.rho, d)
        h_d = 2.0 * self.r0 - 2.0 * self.r0 * d
        x, y = sphere_guess(self.r0, self.rho, a, b, h_d)
        return self.solve("d", d, x, y, (a, b, self.p0, h_d), tol=max(self.tol, COARSE_TOL),
                          cold=True, max_nodes=FIRST_CONTACT_NODES)

    def tightened(self, pt: Point, d: float) -> Point:
        """The coarse state ``pt`` at the path tolerance: straight, else :meth:`refined`."""
        try:
            return self.solve("d", d, pt.state.x, pt.state.y, full_params(pt), guess_tol=pt.state.tol)
        except SolveFailure:
            return self.refined(pt, d)

    def from_above(self, d_bar: float, coarse: Point | None = None) -> Point:
        """A first state at or just above ``d_bar``, reached from a deeper one: solved at
        FROM_ABOVE times ``d_bar`` (coarse, then at the path tolerance) and continued back in d
        in geometric steps (shorter where one fails) for as long as a state needs at most
        BACK_NODES times the deep state's nodes.

        Next to a neutral sphere (constant pressure at the inflation-pressure maximum) the
        indented state at a tight tolerance needs ever more nodes as d falls, and its
        refinement from the coarse state does not converge (J0 5, rho 0.2, tol 1e-6: at
        d/(2 r0) 1e-4 the node cap after 6.5 s), while 10 times deeper it converges at once on
        294 nodes.  Continued back without a limit, 1e-4 took 13,314 nodes (9.7 s) and the
        path's first steps from it 8,000-15,000 each (40 s in all): Newton inflating the meshes.
        With the allowance such a solve fails early and the step back is shortened instead:
        1e-4 is reached on 778 nodes.  Where the allowance stops it short of ``d_bar``, the path
        starts there and the run says so (:func:`_follow`).  A state that lands at ``d_bar`` is
        checked against ``coarse`` (the coarse state there): its pole stretch within
        BRANCH_GAP, or it is another branch and the way fails.
        """
        failure = None
        for up in FROM_ABOVE:
            try:
                pt = self.tightened(self.coarse_contact(d_bar * up), d_bar * up)
            except SolveFailure as exc:
                failure = failure or exc
                continue
            budget = BACK_NODES * pt.state.x.size
            ratio = 0.5
            while pt.d_bar > d_bar and ratio < 0.9:
                d = max(d_bar, pt.d_bar * ratio)
                try:
                    pt = self.solve("d", d, pt.state.x, pt.state.y, full_params(pt), max_nodes=budget)
                    ratio = max(ratio * ratio, 0.25)  # longer again after a success
                except SolveFailure:
                    ratio = math.sqrt(ratio)
            if coarse is not None and pt.d_bar == d_bar and abs(pt.l_bar - coarse.l_bar) > BRANCH_GAP:
                failure = failure or SolveFailure(3, (
                    f"the state reached from d/(2 r0) = {d_bar * up:.3g} has lam(0)/r0 = {pt.l_bar:.6g}, "
                    f"the coarse state {coarse.l_bar:.6g}: another branch"))
                continue
            return pt
        raise failure

    def refined(self, pt: Point, d: float) -> Point:
        """``pt`` (at the prescribed ``d``) solved again at the path tolerance one decade of
        tolerance at a time, each solve from the last one's mesh.  Where the sphere is nearly
        neutral (constant pressure at the inflation-pressure maximum, J0 200, rho 0.05: 101
        nodes at 1e-3) the refinement straight to 1e-6 overshoots to 17,841 nodes and the node
        cap, while 1e-4, 1e-5, 1e-6 in turn converge on 2,250 in a fifth of the time."""
        tol = COARSE_TOL / 10.0
        while tol > self.tol:
            pt = self.solve("d", d, pt.state.x, pt.state.y, full_params(pt), tol=tol,
                            guess_tol=pt.state.tol)
            tol /= 10.0
        return self.solve("d", d, pt.state.x, pt.state.y, full_params(pt), guess_tol=pt.state.tol)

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
        g = ev.failure_functions(row, self.material)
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
