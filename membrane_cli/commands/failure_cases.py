"""One case of ``membrane failure-map`` and the rows of its table (the part worker processes run).

For every case (J0, rho/R, r0/R) the membrane is indented from first contact to its first
terminal stop, once, and the located displacement of each failure is recorded: local failure
(max J = J0, ``d_local_bar``) and energy failure under the corrected E_p (``d_energy_bar``) and
under the printed one (``d_energy_thesis_bar``), each empty where the path ends first.  Energy
failure is not terminal on this path, so one path serves both formulas.  The governing failure
under the chosen ``energy_formula`` is the first of local and energy (``d_fail_bar``, ``mode``;
local wins ties, as in :mod:`membrane_cli.core.critical`); a path that ends without failure
(indenter at the support, wrinkling with ``wrinkling="stop"``, shank contact) has
``mode = "none"`` and ends where the thesis's curves end (``stop_reason``, ``stop_d_bar``), and one
that ends in ``solver_failure`` before any failure has ``mode = "unknown"``.  By default
(``wrinkling="relax"``) a membrane that wrinkles goes on with a tension-field zone to its failure;
the onset is kept in ``d_wrinkle_bar``.

With ``method="curve"`` a worker takes one (J0, rho) and its r0 list at once
(:func:`solve_group_unit`): the events are followed as curves in r0 and the path method solves
only the cases the curves do not certify (:mod:`membrane_cli.core.curve_map`); the rows are the
same.

Only the located events are asked of the core (``dense=False``): the path between events runs
at the loose ``path_tol`` and every event is located at ``tol`` (the measurement behind the
defaults is in the README, "membrane failure-map").

This module is what a worker process imports (:data:`WORKER_MODULES`): the core and nothing of
the CLI, the runner or plotting.
"""

from __future__ import annotations

import csv
import math
import time
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from membrane_cli.errors import SpecError

#: columns of ``tables/failure_map.csv``, in order (stable output contract)
COLUMNS: tuple[str, ...] = (
    "J0", "rho", "r0",
    "d_local_bar",  # local failure, max J = J0 (section 2.7); empty if the path ends first
    "d_energy_bar",  # energy failure, E = E_p corrected (2.212)
    "d_energy_thesis_bar",  # energy failure, E = E_p printed (2.227)
    "d_wrinkle_bar",  # wrinkling onset (hoop tension zero), empty if the membrane never wrinkled
    "d_fail_bar",  # first of local and energy under the chosen formula
    "mode",  # local | energy | none (ended without failure) | unknown (solver failure first)
    "stop_reason",  # the terminal stop of the path (core/results.py STOP_REASONS)
    "stop_d_bar",
    "n_solves",  # BVP solves the case took (0: decided by the inflated sphere)
    "time_s",  # wall time of the case in its worker
    "stop_message",  # what the core said about the stop (solver failures: what went wrong)
)
#: the displacement columns, d/(2 r0) in [0, 1] (to rounding, D_SLACK) where they have a value
D_SLACK = 1e-9
D_COLUMNS = ("d_local_bar", "d_energy_bar", "d_energy_thesis_bar", "d_wrinkle_bar", "d_fail_bar", "stop_d_bar")
NUMERIC = ("J0", "rho", "r0", "d_local_bar", "d_energy_bar", "d_energy_thesis_bar", "d_wrinkle_bar", "d_fail_bar",
           "stop_d_bar", "time_s")
TABLE = "failure_map.csv"
MODES = ("local", "energy", "none", "unknown")

#: imported by the pool's fork server before it forks a worker (a worker then starts at a fork,
#: not at an import of scipy)
WORKER_MODULES = ("membrane_cli.commands.failure_cases", "membrane_cli.core.continuation",
                  "membrane_cli.core.curve_map")
#: table of the located changes of the governing failure and critical inflations (curve method)
CHANGES_TABLE = "failure_map_changes.csv"
CHANGE_COLUMNS: tuple[str, ...] = (
    "J0", "rho",
    "formula",  # the E_p formula whose governing failure changes ("" for local failure)
    "change",  # "<mode before>-><mode after>" or "critical_inflation:<event>" (the curve at d = 0)
    "r0",  # the located r0 (to 1e-8), empty where not located
    "d_bar",  # d/(2 r0) there
    "r0_before", "r0_after",  # the neighbouring cases of the map between which it lies
    "status",  # located | not located
    "message",  # why not located
)
METHODS = ("curve", "path")


def governing(d_local: float | None, d_energy: float | None, stop_reason: str) -> tuple[float | None, str]:
    """(d_fail_bar, mode) from the located failures of a row: the first of local and energy
    failure, local winning a tie (the core's rule, :func:`membrane_cli.core.results.governing_failure`)."""
    from membrane_cli.core.results import ENERGY_FAILURE, LOCAL_FAILURE, Event, Stop, governing_failure

    events = [Event(kind, d, "corrected" if kind == ENERGY_FAILURE else None)
              for kind, d in ((LOCAL_FAILURE, d_local), (ENERGY_FAILURE, d_energy)) if d is not None]
    found = governing_failure(events, Stop(stop_reason, 0.0), "corrected")
    return found["d_bar"], found["mode"]


def case_row(J0: float, rho: float, r0: float, result, energy_formula: str, time_s: float) -> dict[str, Any]:
    """The map's row of one case from its :class:`~membrane_cli.core.results.IndentResult`."""

    def first(kind: str, formula: str | None = None) -> float | None:
        for e in result.events:
            if e.kind == kind and e.formula == formula:
                return float(e.d_bar)
        return None

    d_local = first("local_failure")
    d_energy = first("energy_failure", "corrected")
    d_thesis = first("energy_failure", "thesis")
    d_wrinkle = first("wrinkling")
    stop = result.stop
    fail = result.failure[energy_formula]
    d_fail, mode = fail["d_bar"], fail["mode"]
    from membrane_cli.summary import clean_d_bar

    return {
        "J0": J0, "rho": rho, "r0": r0,
        "d_local_bar": d_local, "d_energy_bar": d_energy, "d_energy_thesis_bar": d_thesis,
        "d_wrinkle_bar": d_wrinkle, "d_fail_bar": d_fail, "mode": mode,
        # clipped to [0, 1] when outside by rounding only (1.0000000000002 at the support)
        "stop_d_bar": clean_d_bar(stop.d_bar),
        "stop_reason": stop.reason,
        "n_solves": int(result.timings.get("n_solves", 0)), "time_s": float(time_s),
        "stop_message": stop.message,
    }


def solve_case(J0: float, rho: float, r0: float, *, tol: float, path_tol: float, energy_formula: str,
               keep_rows: bool = False, wrinkling: str = "relax") -> dict[str, Any]:
    """Indent one case and return ``{"row": map row, "rows": path rows or None}``.

    Runs in a worker process (or on a Dask worker): arguments and result are plain data.  An
    exception of the core is recorded as a ``solver_failure`` of this case (its message says it
    was an internal error) so one bad case does not end a map of hundreds.
    """
    import numpy as np

    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import make_material
    from membrane_cli.core.results import IndentResult, Stop

    t0 = time.perf_counter()
    try:
        # overflow in a trial solve that the continuation then rejects and retries: routine, and
        # from many workers at once it would bury the progress bar; what fails is in the row
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = run_indentation(make_material("varga", J0), r0=r0, rho=rho, pressure="volume", tol=tol,
                                  path_tol=path_tol, dense=keep_rows, wrinkling=wrinkling)
    except Exception as exc:  # noqa: BLE001 - a core bug becomes this case's data, not the map's end
        res = IndentResult(params={}, rows=[], events=[], E_p=None, E_p_thesis=None, p0=float("nan"),
                           stop=Stop("solver_failure", 0.0, f"internal error in the core: {type(exc).__name__}: {exc}"),
                           profiles={})
    row = case_row(J0, rho, r0, res, energy_formula, time.perf_counter() - t0)
    return {"row": row, "rows": [dict(r) for r in res.rows] if keep_rows else None}


def solve_group_unit(J0: float, rho: float, r0s: tuple[float, ...], *, tol: float, path_tol: float,
                     energy_formula: str, keep_rows: bool = False, wrinkling: str = "relax") -> dict[str, Any]:
    """The cases ``r0s`` of one (J0, rho) by event curves (:mod:`membrane_cli.core.curve_map`):
    ``{"group_rows": map rows, "changes": located mode changes, "stats": counts}``.

    The unit of work of ``method="curve"``: a curve is continued from case to case, so its cases
    go to one worker together.  An exception of the core ends every case of the unit as a
    ``solver_failure`` with the message, as :func:`solve_case` does for one case.
    """
    import numpy as np

    from membrane_cli.core.curve_map import solve_group
    from membrane_cli.core.materials import make_material
    from membrane_cli.core.results import IndentResult, Stop

    t0 = time.perf_counter()
    try:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            out = solve_group(make_material("varga", J0), rho, r0s, tol=tol, path_tol=path_tol,
                              wrinkling=wrinkling, energy_formula=energy_formula)
    except Exception as exc:  # noqa: BLE001 - a core bug becomes these cases' data, not the map's end
        dt = (time.perf_counter() - t0) / max(len(r0s), 1)
        res = IndentResult(params={}, rows=[], events=[], E_p=None, E_p_thesis=None, p0=float("nan"),
                           stop=Stop("solver_failure", 0.0, f"internal error in the core: {type(exc).__name__}: {exc}"),
                           profiles={})
        return {"group_rows": [case_row(J0, rho, r0, res, energy_formula, dt) for r0 in r0s], "changes": [],
                "stats": {"n_cases": len(r0s), "n_curve": 0, "n_fallback": 0, "n_coarse": 0}}
    rows = [case_row(J0, rho, c["r0"], c["result"], energy_formula, c["time_s"]) for c in out.cases]
    return {"group_rows": rows, "changes": out.changes, "stats": out.stats,
            "methods": [c["method"] for c in out.cases], "why": [c["why"] for c in out.cases]}


def solve_unit(J0: float, rho: float, r0: float | tuple[float, ...], **kw) -> dict[str, Any]:
    """A worker's unit of a map: one case (:func:`solve_case`) or, with a tuple of r0, one
    (J0, rho) by event curves (:func:`solve_group_unit`)."""
    return (solve_group_unit if isinstance(r0, tuple) else solve_case)(J0, rho, r0, **kw)


def group_tasks(cases: Iterable[tuple[float, float, float]], kw: dict) -> list[tuple[tuple, dict]]:
    """The curve method's units of work: one (J0, rho) with its r0 in increasing order, the
    costliest first (:func:`unit_cost`), then the largest rho and J0 (as :func:`submission_order`)."""
    groups: dict[tuple[float, float], list[float]] = {}
    for J0, rho, r0 in cases:
        groups.setdefault((J0, rho), []).append(r0)
    units = [((J0, rho, tuple(sorted(r0s))), kw) for (J0, rho), r0s in groups.items()]
    return sorted(units, key=lambda t: (-unit_cost(t[0][2]), -t[0][1], -t[0][0]))


def unit_cost(r0s: tuple[float, ...]) -> float:
    """A unit's relative cost, to send the costliest first: the sum over its cases of
    1/sqrt(r0 - 1).  A barely inflated membrane's path wrinkles early and its states need the
    finest meshes: measured on the default map (J0 5, corrected E_p), the units of rho 0.01
    (r0 1.0006-1.003), 0.1, 0.2, 0.5 and 1 (r0 1.05-1.3) took 6, 5, 6, 2.5 and 1.2 s, and by
    decreasing rho the costliest went out last.
    On a grid of one r0 list for every (J0, rho), such as the thesis's, it is the number of cases."""
    return sum(1.0 / math.sqrt(max(r0 - 1.0, 1e-12)) for r0 in r0s)


def submission_order(J0: float, rho: float, r0: float) -> tuple:
    """Costliest first, so that no long case starts last and leaves the other workers idle.

    Measured on the thesis's grid (README): the paths of the largest indenters and J0 run
    furthest (to the support, onto the shank) and take longest, up to 100 times the median, so
    cases go out by decreasing rho, then J0.  The table's order does not depend on this.
    """
    return (-rho, -J0, r0)


def decided_by_inflation(J0: float, r0: float) -> bool:
    """r0/R >= sqrt(J0): local failure at d = 0, which the core returns without a solve."""
    return r0 * r0 / J0 >= 1.0


# --------------------------------------------------------------------------------------------
# the table's rows: read back (resume), sorted
# --------------------------------------------------------------------------------------------


def _parse_row(raw: Mapping[str, str]) -> dict[str, Any] | None:
    """A row read back from the CSV, or None if it is torn or malformed."""
    if None in raw or any(raw.get(c) is None for c in COLUMNS):
        return None  # too many or too few fields: a line cut by a crash
    row: dict[str, Any] = {}
    try:
        for c in COLUMNS:
            text = raw[c]
            if c in NUMERIC:
                row[c] = float(text) if text != "" else None
            elif c == "n_solves":
                row[c] = int(text)
            else:
                row[c] = text
    except ValueError:
        return None
    if row["J0"] is None or row["rho"] is None or row["r0"] is None or row["mode"] not in MODES:
        return None
    if row["stop_d_bar"] is None or row["time_s"] is None:
        return None
    # values this table never holds (an edit, a garbled cell): the case is solved again rather
    # than a d of -5 or a typed "nan" (read as "no failure") kept
    if any(v is not None and not math.isfinite(v) for v in (row[c] for c in NUMERIC)):
        return None
    if any(row[c] is not None and not -D_SLACK <= row[c] <= 1.0 + D_SLACK for c in D_COLUMNS) or row["time_s"] < 0 \
            or row["n_solves"] < 0:
        return None
    return row


def read_rows(path: Path) -> tuple[list[dict[str, Any]], int]:
    """Rows of a (possibly interrupted) map table and the number of torn lines dropped."""
    path = Path(path)
    if not path.is_file():
        return [], 0
    with open(path, newline="", encoding="utf-8") as fh:
        text = fh.read()
    lines = text.splitlines(keepends=True)
    dropped = 0
    if lines and not lines[-1].endswith("\n"):
        lines, dropped = lines[:-1], 1  # the last write was cut short
    reader = csv.DictReader(lines)
    if reader.fieldnames is None:
        return [], dropped
    if tuple(reader.fieldnames) != COLUMNS:
        raise SpecError(f"'resume' table {str(path)!r} must have the columns {', '.join(COLUMNS)}")
    rows = []
    for raw in reader:
        row = _parse_row(raw)
        if row is None:
            dropped += 1
        else:
            rows.append(row)
    # a case twice: kept once if the rows agree; if they differ neither is trusted (solved again)
    by_key: dict[tuple, list[dict]] = {}
    for row in rows:
        by_key.setdefault(row_key(row), []).append(row)
    kept = []
    for group in by_key.values():
        if all(r == group[0] for r in group[1:]):
            kept.append(group[0])
        else:
            dropped += len(group)
    return kept, dropped


def row_key(row: Mapping[str, Any]) -> tuple[float, float, float]:
    """The case (J0, rho, r0) of a row."""
    return (row["J0"], row["rho"], row["r0"])


def sort_rows(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Rows sorted by (J0, rho, r0): the table's order whatever the order of completion."""
    return sorted((dict(r) for r in rows), key=row_key)
