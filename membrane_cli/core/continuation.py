"""Continuation from the inflated sphere to a located stop: :func:`run_indentation`.

The work is split by job:

* :mod:`.path_state`  one case's solves (:class:`Continuation`, :class:`Point`): a state at a
  prescribed d or lam(0), first contact, the switches to the shank and wrinkled-zone models,
  the event functions of a state;
* :mod:`.guesses`     guesses between states (secant blends in the solver's coordinates);
* :mod:`.locate`      an event's zero between two states, the fold of a path in d;
* :mod:`.path_run`    the continuation loop (steps, events, model switches, folds, densify).

When the contact edge reaches the cap's equator the run switches to the four-region model
(membrane on the cylinder, :mod:`membrane_cli.core.model`) and goes on.  When the hoop tension
reaches zero (wrinkling onset) the run, with ``wrinkling="relax"``, switches the same way to the
model with a hoop-wrinkled zone (tension-field theory, docs/tension_field.md) and goes on to the
real failure; a meridional tension reaching zero stays terminal (``slack_meridian``).  A path
that folds back in d before any event stops at the located fold (``limit_point``); a constant-
pressure sphere past the inflation-pressure maximum stops at d = 0 (``unstable_sphere``).
"""

from __future__ import annotations

from typing import Callable, Sequence

from . import events as ev
from . import results as R
from .bvp import SolveFailure
from .guesses import blend, full_params, predictor_error, shifted
from .locate import Locator, locate, locate_fold
from .materials import Material
from .path_run import PathRun, Unresolved
from .path_state import Continuation
from .point import Point
from .results import Event, IndentResult, PathRecord, Stop
from .sphere import sphere_events, unstable_sphere_note

#: the names other modules and tests use from here (the path's parts live in their own modules)
__all__ = ["Continuation", "Locator", "Point", "blend", "full_params", "locate", "locate_fold",
           "predictor_error", "run_indentation", "shifted"]

#: repeats of a run that ended in a solver failure at a path tolerance looser than ``tol``, each
#: at a tenth of the last path tolerance (not below ``tol``)
FAILURE_RETRIES = 2
#: the path tolerance is at most this times the inflation strain r0 - 1 (and never below
#: ``tol``).  A barely inflated sphere's tensions are of the order of r0 - 1, and the
#: collocation's residuals are absolute beside them: at r0 1.001 and path tol 1e-2, J0 2,
#: rho 0.2 ended at a wrinkled_contact at d/(2 r0) 0.00726 and J0 5, rho 0.05 at a fold at
#: 0.00479, where every path tol from 5e-3 to 1e-6 gives the slack meridian (0.0118129 and
#: 0.0077250).  From r0 1.01 on, the failure map's path tol 1e-2 is below the cap.
PATH_TOL_PER_STRAIN = 1.0
#: the node cap of a path's solves (``run_indentation``'s ``max_nodes``)
MAX_NODES = 20000
#: a run that ends at a wrinkled_contact because no step converged any more (PathRun.stuck: the
#: zone's edge within 1 % of a contact edge), where the zone has been that near the contact
#: since it opened, is run once more at this path tolerance (if looser, within the cap above),
#: and kept if that run reaches a located stop beyond it.  A zone born within
#: that 1 % (J0 5, rho 0.05, r0 1.001, volume: 0.76 % at onset, 0.37 % at the slack meridian)
#: ended at tol = path tol 1e-8 at d/(2 r0) 0.0073911, while path tol 1e-3 (events polished at
#: 1e-8) reaches the slack meridian at 0.0077249680, as tol 1e-6 does
#: ... and a run at a path tolerance looser than this (a failure map's 1e-2) that ends so after
#: its zone approached the contact from afar is run once more at it, kept on the same terms:
#: J0 10, rho 0.5, r0 1.035 (volume) stopped at d/(2 r0) 0.3121 at the map's path tol 1e-2, its
#: zone's edge 0.2 % of the free width from the contact edge, where ``membrane indent`` (path
#: tol 1e-3) reaches the located wrinkled_contact at 0.356888
LOOSER_PATH_TOL = 1e-3


def path_tol_cap(tol: float, r0: float) -> float:
    """The loosest path tolerance of a run at r0: PATH_TOL_PER_STRAIN x the strain r0 - 1, not
    below ``tol``."""
    return max(tol, PATH_TOL_PER_STRAIN * (r0 - 1.0))


def run_indentation(material: Material, *, r0: float, rho: float, pressure: str = "volume",
                    until: float | None = None, stop_on_energy: bool | str = False,
                    profiles_at: Sequence[float] = (), tol: float = 1e-6,
                    on_state: Callable[[dict], None] | None = None,
                    path_tol: float | None = None, dense: bool = True, max_nodes: int = MAX_NODES,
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
        Collocation tolerance of every reported state and of event location.  Where a
        tolerance does not resolve a bottoming out (a tighter solve of the same state clears
        the body: next to a neutral sphere) or a fall of d (at the reporting tolerance, the
        same states rise when solved tighter: a wrinkled zone's first states), the run is
        repeated at a tenth of the path tolerance, and ``tol`` with it if looser
        (``Unresolved.tightened``); ``result.params`` and a warning say so.
    path_tol : float, optional
        Tolerance for the continuation steps between events (default ``tol``), at most
        ``PATH_TOL_PER_STRAIN * (r0 - 1)`` (and not below ``tol``; ``result.params`` has the
        one used); with ``dense=False`` only event rows are reported, so a loose path costs
        no accuracy.  A run that ends in a solver failure at a path tolerance looser than
        ``tol`` is repeated at a tenth of it (at most FAILURE_RETRIES times, not below
        ``tol``), said in a warning.
    on_state : callable, optional
        Called with each row as it is computed (arrival order).
    stop_at_shank : bool
        End the run when the contact reaches the cap's equator (the three-region model's limit).
        By default the run goes on with the four-region model (membrane on the cylinder) and
        records ``shank_contact`` as a non-terminal event.
    keep_states : bool
        Keep each row's converged :class:`~membrane_cli.core.bvp.State` in ``result.states``
        (memory only, no solve), so profiles can be evaluated afterwards at any computed state
        (:func:`~membrane_cli.core.measures.profile`) or solved between two of them.
    wrinkling : {"relax", "stop"}
        At wrinkling onset (hoop tension zero, located and recorded as ``wrinkling``): go on
        with a hoop-wrinkled zone (tension-field theory) to the first terminal stop, or end
        the run there.  A meridional tension reaching zero ends a ``relax`` run as
        ``slack_meridian``.
    """
    path_tol = tol if path_tol is None else path_tol
    path_tol = min(path_tol, path_tol_cap(tol, r0))
    said = []  # why the run was repeated at a tighter tolerance (Unresolved, a solver failure)
    retries = 0  # repeats after a solver failure at a path tolerance looser than tol
    stuck = None  # (stop, rec, P, params) of a run whose zone model converged no closer
    while True:
        P = Continuation(material, r0, rho, pressure, path_tol, max_nodes, until, profiles_at,
                         wrinkling=wrinkling)
        rec = PathRecord(on_state, profiles_at, keep_states)
        params = dict(J0=material.J_limit, rho=rho, r0=r0, pressure=pressure, material=material.name,
                      tol=tol, path_tol=path_tol, wrinkling=wrinkling)
        if material.stretch_limit is not None:
            params["stretch_limit"] = material.stretch_limit
        stop = at_sphere(P, rec, stop_on_energy)
        try:
            if stop is None:
                stop = _follow(P, rec, first_d_bar=min(first_d_bar, until) if until else first_d_bar,
                               tol=tol, dense=dense, stop_on_energy=stop_on_energy,
                               stop_at_shank=stop_at_shank, max_steps=max_steps)
        except Unresolved as exc:
            # the path's tolerance does not resolve the states near this stop: the whole run
            # again, tighter (the result holds the tight run's rows only; on_state has seen
            # the loose run's as they came)
            tol, path_tol = exc.tightened(tol, path_tol)
            said.append(f"{exc}: that tolerance does not resolve these states, so the run was "
                        f"repeated at tol {tol:g}, path tol {path_tol:g}")
            continue
        # (path_tol a hair above tol is tol: r0 - 1 = 1e-5 rounds so, and a tenth of it gave a
        # repeat "at path tol 1e-06" of a run at 1e-6)
        if stop.reason == R.SOLVER_FAILURE and path_tol > tol * (1 + 1e-9) and retries < FAILURE_RETRIES:
            # a loose path's states can be too far off for the next step's Newton (a failure
            # map's path tol 1e-2: J0 15 and 200, rho 0.001, r0 1.01; J0 200, rho 0.5, r0 1.1),
            # where a tenth of it reaches the stop that tighter runs find
            retries += 1
            loose, path_tol = path_tol, path_tol / 10 if path_tol / 10 > tol * (1 + 1e-9) else tol
            said.append(f"the path at tol {loose:g} ended in a solver failure at d/(2 r0) = "
                        f"{stop.d_bar:.6g} ({stop.message}), so the run was repeated at path tol "
                        f"{path_tol:g}")
            continue
        looser = min(LOOSER_PATH_TOL, path_tol_cap(tol, r0))
        if stuck is None and stop.reason == R.WRINKLED_CONTACT and stop.message.endswith(ev.NO_CLOSER_FROM_ONSET) \
                and looser > path_tol * (1 + 1e-9):
            stuck, path_tol = (stop, rec, P, params), looser
            continue
        if stuck is None and stop.reason == R.WRINKLED_CONTACT \
                and stop.message.endswith(ev.NO_CLOSER) and path_tol > max(LOOSER_PATH_TOL, tol) * (1 + 1e-9):
            stuck, path_tol = (stop, rec, P, params), max(LOOSER_PATH_TOL, tol)
            continue
        if stuck is not None:
            # the repeated run is kept only where it ends at a located stop past the first
            # run's end; where its zone model converges no closer either, the first run stands.
            # (A zone that approached the contact from afar is not tried again at a looser path
            # tolerance: J0 1.5-1000, rho 0.5, constant pressure end so at every tolerance, a few
            # 1e-4 apart, and the repeat took J0 5 at the pressure maximum past the stress
            # matrix's 60 s; only a run looser than LOOSER_PATH_TOL is tried at it)
            if stop.d_bar > stuck[0].d_bar and not stop.message.endswith((ev.NO_CLOSER, ev.NO_CLOSER_FROM_ONSET)):
                said.append(f"at path tol {stuck[3]['path_tol']:g} the wrinkled zone's model converged no "
                            f"farther than d/(2 r0) = {stuck[0].d_bar:.6g} (its edge within 1 % of the free "
                            f"width of a contact edge); at path tol {path_tol:g} (events at tol {tol:g}) the "
                            f"path goes on, and this is that run")
            else:
                stop, rec, P, params = stuck
        break
    rec.warnings[:0] = said
    return rec.result(stop, params=params, E_p=P.E_p, E_p_thesis=P.E_p_thesis, p0=P.p0,
                      timings=dict(solve_s=P.solve_time, measure_s=P.measure_time,
                                   n_solves=P.n_solves))


def at_sphere(P, rec: PathRecord, stop_on_energy: bool | str) -> Stop | None:
    """d = 0: emit the inflated sphere's row and stop if it already meets a terminal event
    (local failure r0^2 >= J0, an energy failure asked to end the run) or, under constant
    pressure past the inflation-pressure maximum, is unstable (``unstable_sphere``).

    ``P``: what solves the case, a :class:`Continuation` or the shooting baseline's (its
    ``material``, ``r0``, ``pressure``, ``sphere_row()`` and ``event_functions(row)``): the
    physics at the sphere is the same whichever method indents it."""
    row0 = P.sphere_row()
    stop = sphere_events(row0, P.event_functions(row0), stop_on_energy, rec.events,
                         rec.recorded_energy)
    beyond = unstable_sphere_note(P.material, P.r0, P.pressure)
    if stop is None and beyond:
        # the physics ends before indentation: no stable state to indent (an indented state
        # near it, where one converges, lies on an unstable branch), so a stop at d = 0
        rec.warnings.append("constant pressure" + beyond
                            + ", where a sphere held at fixed pressure is unstable")
        row0["event"] = ";".join(filter(None, (row0["event"], R.UNSTABLE_SPHERE)))
        rec.events.append(Event(R.UNSTABLE_SPHERE, 0.0, None, True, True, dict(row0)))
        stop = Stop(R.UNSTABLE_SPHERE, 0.0, ev.STOP_TEXT[R.UNSTABLE_SPHERE] + beyond, dict(row0))
    rec.emit(row0)
    return stop


def _follow(P: Continuation, rec: PathRecord, *, first_d_bar: float, tol: float, dense: bool,
            stop_on_energy: bool | str, stop_at_shank: bool, max_steps: int) -> Stop:
    """From first contact along the path to its first terminal stop (then, for a dense table,
    the rows the figures need)."""
    try:
        first = P.first_contact(first_d_bar)
    except SolveFailure as exc:
        return Stop(R.SOLVER_FAILURE, 0.0, f"first contact: {exc.message}", dict(rec.rows[0]))
    if first.d_bar > first_d_bar * (1.0 + 1e-9):  # reached from a deeper state (from_above)
        rec.warnings.append(
            f"the first indented state at d/(2 r0) = {first_d_bar:.3g} does not converge at tol "
            f"{P.tol:g} (the sphere is nearly neutral there); the path starts at d/(2 r0) = "
            f"{first.d_bar:.3g}, and an event crossed before it is recorded there")
    run = PathRun(P, rec, tol=tol, dense=dense, stop_on_energy=stop_on_energy,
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
    return stop
