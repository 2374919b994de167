"""Result records of the core: plain dataclasses and dicts, no pandas, no files.

Column names are part of the stable output contract (README, "Stable outputs"): scripts depend
on them.  Scaled variables follow the thesis (4.1-4.7, 4.11-4.13).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

#: Thesis outputs per converged state, in table order.
STATE_COLUMNS: tuple[str, ...] = (
    "d_bar",  # d / (2 r0), indenter displacement (Fig. 4.1)
    "phi_c1_bar",  # phi_c1 / pi (4.2)
    "phi_c2_bar",  # phi_c2 / pi (4.3)
    "area_c1_pct",  # reference area on the indenter, % (4.11)
    "area_c2_pct",  # reference area on the support, % (4.12)
    "lambda_0_bar",  # lam(0) / r0 (4.4)
    "lambda_pi_bar",  # lam(pi) / r0 (4.5)
    "p_bar",  # p / p0 (4.6)
    "F_bar",  # F / (G r0) (4.7, 4.13)
    "u_c2_over_rho",  # u(phi_c2) / rho (Fig. 4.10)
    "E_over_AG",  # stored energy / (4 pi R^2 G)
    "E_over_Ep",  # E / E_p, corrected penetration energy (default)
    "E_over_Ep_thesis",  # E / E_p, printed closed form 2.227
    "J_max_over_J0",  # max over phi of lam*mu, / J0 (Fig. 4.12)
    "phi_J_max_bar",  # where that maximum is, / pi
    "V_over_V0",  # enclosed volume / initial volume (Fig. 4.13)
    "wrinkle_phi1_bar",  # edges of the hoop-wrinkled zone, phi / pi (NaN where there is none)
    "wrinkle_phi2_bar",
    "wrinkled_area_pct",  # reference area of the zone, % (NaN where there is none)
)

#: Diagnostics per converged state, after the outputs.
DIAGNOSTIC_COLUMNS: tuple[str, ...] = (
    "lambda_0",  # unscaled pole stretches and pressure (handy for scripts)
    "lambda_pi",
    "p",
    "h_d",  # indenter tip height / R
    "tau_c1",  # tangent angle at the cap's contact edge (shank contact at -pi/2)
    "phi_s_bar",  # cap/shank edge phi_s / pi once the membrane is on the cylinder, else NaN
    "min_tension",  # min over phi of min(w_lam, w_mu) (wrinkling at 0); with a wrinkled zone
    #                 the tensions carried: w_lam, and w_mu of the taut parts (0 at the edges)
    "min_meridional_tension",  # min over phi of the meridional Piola tension (slack at 0)
    "min_hoop_tension",  # min of the hoop Piola tension over the taut membrane
    "wrinkle_margin",  # max over the zone of mu / mu*(lam) - 1 (<= 0; NaN without a zone)
    "min_contact_pressure",  # min of the contact pressure over both contact regions
    "min_gap",  # min clearance of the free membrane to indenter and support
    "first_integral_spread",  # (max - min) of pi p u^2 - 2 pi w_lam sin(phi) sin(tau) (= F)
    #                           over the free region, / max pi p u^2 there (the terms' size)
    "volume_error",  # |V - V0| / V0 (volume-controlled), else 0
    "bc_residual",  # max |boundary-condition residual|
    "rms_residual",  # max relative collocation residual reported by solve_bvp
    "tol",  # collocation tolerance the row was solved at: the path tolerance between events,
    #         the reporting tolerance at events and requested displacements; 0 for the exact
    #         inflated sphere (d = 0)
    "mesh_nodes",
    "solve_time_s",
    "continuation",  # which parameter was prescribed: "d" or "lambda_0"
    "event",  # name of the event located at this row, "" otherwise
)

ALL_COLUMNS: tuple[str, ...] = STATE_COLUMNS + DIAGNOSTIC_COLUMNS

#: Stop reasons (the ``stop.reason`` of a case) and event kinds; scripts match on these strings.
LOCAL_FAILURE = "local_failure"
ENERGY_FAILURE = "energy_failure"
WRINKLING = "wrinkling"
SLACK_MERIDIAN = "slack_meridian"
WRINKLED_CONTACT = "wrinkled_contact"
#: the hoop-wrinkled zone closed again (non-terminal: the run goes on with the taut model)
UNWRINKLING = "unwrinkling"
CONTACT_LOSS = "contact_loss"
SHANK_CONTACT = "shank_contact"
BOTTOMED_OUT = "bottomed_out"
END_REACHED = "end_reached"
SOLVER_FAILURE = "solver_failure"
#: the path folds back in d before any event: past the maximum displacement no equilibrium is
#: near under displacement control (located: the row of the fold holds d_max and its force)
LIMIT_POINT = "limit_point"
#: a material without an extensibility limit (neo-Hookean) stretched at the pole to its
#: ``stretch_limit`` (materials.STRETCH_LIMIT by default): past it the pole stretches
#: exponentially in d at a constant force
STRETCH_LIMIT = "stretch_limit"
#: constant pressure with r0 past the inflation-pressure maximum (3.12): the sphere is unstable
#: before any indentation (stop at d = 0)
UNSTABLE_SPHERE = "unstable_sphere"

STOP_REASONS: tuple[str, ...] = (
    LOCAL_FAILURE,
    ENERGY_FAILURE,
    WRINKLING,
    SLACK_MERIDIAN,
    WRINKLED_CONTACT,
    CONTACT_LOSS,
    SHANK_CONTACT,
    BOTTOMED_OUT,
    END_REACHED,
    LIMIT_POINT,
    UNSTABLE_SPHERE,
    STRETCH_LIMIT,
    SOLVER_FAILURE,
)


@dataclass(frozen=True)
class Event:
    """An event located on the path by root finding.

    ``formula`` is ``"corrected"`` or ``"thesis"`` for energy failures, ``None`` otherwise.
    ``before_indentation`` marks an event already met by the inflated sphere (d = 0).
    """

    kind: str
    d_bar: float
    formula: str | None = None
    terminal: bool = False
    before_indentation: bool = False
    row: dict[str, Any] = field(default_factory=dict, repr=False)  # the located state's row

    def as_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "formula": self.formula,
            "d_bar": self.d_bar,
            "terminal": self.terminal,
            "before_indentation": self.before_indentation,
        }


@dataclass(frozen=True)
class Stop:
    """Why a case ended, where, and (for solver failures) what the solver said."""

    reason: str
    d_bar: float
    message: str = ""
    row: dict[str, Any] = field(default_factory=dict, repr=False)  # the last state's row


@dataclass
class IndentResult:
    """Everything one indentation case produced.

    rows      one dict per converged state, keys :data:`ALL_COLUMNS`, in path order
    events    located events, in path order
    stop      the terminal stop
    profiles  ``{d_bar: {"phi": array, "u": ..., "h": ..., "lam": ..., "mu": ..., "J": ...,
              "T1": ..., "T2": ..., "p_c": ..., "region": ...}}`` at requested displacements
    E_p, E_p_thesis   penetration energies / (A G), corrected and printed (None: not defined)
    """

    params: dict[str, Any]
    rows: list[dict[str, Any]]
    events: list[Event]
    stop: Stop
    profiles: dict[float, dict[str, Any]]
    E_p: float | None
    E_p_thesis: float | None
    p0: float
    warnings: list[str] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    #: with ``keep_states``: the converged state of each row, parallel to ``rows`` (None where a
    #: row has none: the analytic sphere at d = 0); else None.  Not output: profiles on demand.
    states: list[Any] | None = field(default=None, repr=False)

    @property
    def failure(self) -> dict[str, dict[str, Any]]:
        """The governing failure under each E_p formula: ``{"corrected": {"mode", "d_bar"},
        "thesis": {...}}``; see :func:`governing_failure`."""
        return {f: governing_failure(self.events, self.stop, f) for f in ENERGY_FORMULAS}

    def __repr__(self) -> str:  # short: a notebook shows the case and its stop, not every row
        p = self.params
        case = ", ".join(f"{k}={p[k]!r}" for k in ("material", "J0", "rho", "r0", "pressure", "tol")
                         if k in p)
        events = ", ".join(f"{e.kind}@{e.d_bar:.6g}" for e in self.events) or "none"
        return (f"IndentResult({case}; stop {self.stop.reason} at d_bar={self.stop.d_bar:.10g}; "
                f"{len(self.rows)} rows; events: {events})")


#: the two penetration energies the failure criteria are judged under
ENERGY_FORMULAS: tuple[str, ...] = ("corrected", "thesis")

#: stops after which the path says nothing about failure further on
_UNKNOWN_AFTER = (SOLVER_FAILURE,)


def governing_failure(events: Sequence[Event], stop: Stop, formula: str) -> dict[str, Any]:
    """The first failure along the path under the ``formula`` E_p: local failure (max J = J0)
    or energy failure (E = E_p), whichever comes first (local wins a tie).

    ``{"mode": "local" | "energy" | "none" | "unknown", "d_bar": float | None}``: ``none`` when
    neither was met before the run's stop (bottoming out, an end displacement, another event);
    ``unknown`` when the run ended in a solver failure before either.  ``d_bar`` is 0 for a
    failure the inflated sphere already meets.
    """
    found = []
    for e in events:
        if e.kind == LOCAL_FAILURE:
            found.append((e.d_bar, 0, "local"))
        elif e.kind == ENERGY_FAILURE and e.formula == formula:
            found.append((e.d_bar, 1, "energy"))
    if found:
        d_bar, _, mode = min(found)
        return {"mode": mode, "d_bar": float(d_bar)}
    return {"mode": "unknown" if stop.reason in _UNKNOWN_AFTER else "none", "d_bar": None}


class PathRecord:
    """What a path method collects on its way, and the :class:`IndentResult` it ends in.

    Rows arrive through :meth:`emit` in path order, or :meth:`insert` (rows added between two
    others afterwards), and go on to ``on_state`` at once, so a caller can stream them (in
    arrival order); ``events``, ``profiles`` and ``warnings`` fill up beside them.
    ``recorded_energy`` holds the energy-event keys already recorded (each formula once).
    """

    def __init__(self, on_state: Callable[[dict], None] | None = None,
                 profiles_at: Sequence[float] = (), keep_states: bool = False):
        self.rows: list[dict[str, Any]] = []
        self.states: list[Any] | None = [] if keep_states else None
        self.events: list[Event] = []
        self.profiles: dict[float, dict[str, Any]] = {}
        self.warnings: list[str] = []
        self.recorded_energy: set[str] = set()
        self.on_state = on_state
        self.profiles_at = [float(v) for v in profiles_at]
        self.t_start = time.perf_counter()

    def emit(self, row: dict[str, Any], state: Any = None) -> None:
        self.rows.append(row)
        if self.states is not None:
            self.states.append(state)
        if self.on_state is not None:
            self.on_state(row)

    def insert(self, index: int, row: dict[str, Any], state: Any = None) -> None:
        """A row that belongs before ``rows[index]`` in path order, computed after it (a row
        added between two others for the figures); ``on_state`` sees it on arrival."""
        self.rows.insert(index, row)
        if self.states is not None:
            self.states.insert(index, state)
        if self.on_state is not None:
            self.on_state(row)

    def retract(self, past) -> None:
        """Take back the rows (and their states) for which ``past(index, row)`` holds: rows the
        path emitted beyond a fold located afterwards.  ``on_state`` has seen them already."""
        keep = [i for i, row in enumerate(self.rows) if not past(i, row)]
        if self.states is not None:
            self.states = [self.states[i] for i in keep]
        self.rows = [self.rows[i] for i in keep]

    def result(self, stop: Stop, *, params: dict[str, Any], E_p: float | None,
               E_p_thesis: float | None, p0: float, timings: dict[str, float]) -> IndentResult:
        for dp in self.profiles_at:
            if dp not in self.profiles:
                self.warnings.append(f"--profiles-at {dp:g} lies beyond the end of the run "
                                     f"(stop '{stop.reason}' at d/(2 r0) = {stop.d_bar:.6g}); "
                                     "no profile")
        timings = dict(total_s=time.perf_counter() - self.t_start, **timings,
                       n_rows=len(self.rows))
        return IndentResult(params=params, rows=self.rows, events=self.events, stop=stop,
                            profiles=self.profiles, E_p=E_p, E_p_thesis=E_p_thesis, p0=p0,
                            warnings=self.warnings, timings=timings, states=self.states)
