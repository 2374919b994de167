"""``membrane failure-map``: failure displacement against inflation (thesis 4.0.5, Figs. 4.17-4.20).

For every case (J0, rho/R, r0/R) the membrane is indented from first contact to its first
terminal stop, once, and the located displacement of each failure is recorded: local failure
(max J = J0, ``d_local_bar``) and energy failure under the corrected E_p (``d_energy_bar``) and
under the printed one (``d_energy_thesis_bar``), each empty where the path ends first.  Energy
failure is not terminal on this path, so one path serves both formulas.  The governing failure
under the chosen ``energy_formula`` is the first of local and energy (``d_fail_bar``, ``mode``;
local wins ties, as in :mod:`membrane_cli.core.critical`); a path that ends without failure
(indenter at the support, wrinkling, shank contact) has ``mode = "none"`` and ends where the
thesis's curves end (``stop_reason``, ``stop_d_bar``), and one that ends in ``solver_failure``
before any failure has ``mode = "unknown"``.

Symbols (thesis numbering): ``J0`` the Varga parameter (2.111), ``rho`` = rho/R the indenter
radius, ``r0`` = r0/R the inflation (3.2), ``d_bar`` = d/(2 r0) the indenter displacement
(Fig. 4.1), E_p the penetration energy (2.212 corrected, 2.227 printed).

What a map skips
----------------
Only the located events are asked of the core (``dense=False``): the path between events runs
at the loose ``path_tol`` and every event is located at ``tol`` (the measurement behind the
defaults is in the README).  No profiles, per-case tables or per-case figures are written unless
``keep_tables`` (then the path's rows, at ``path_tol`` between events, go to
``tables/<case>.csv``).  A case with r0/R >= sqrt(J0) fails locally at d = 0; the core returns it
without a BVP solve and it is recorded in this process, never sent to a worker.

Durability
----------
Each finished case is appended to ``tables/failure_map.csv`` and flushed as it completes (in
completion order); at the end the table is rewritten sorted by (J0, rho, r0), so results do not
depend on the number of workers or the order of completion.  :func:`resume` finishes an
interrupted map in its own run folder, solving only the cases the table lacks (a torn last line
is dropped).  A worker that dies (``BrokenProcessPool``, a lost Dask worker) costs only the cases
in flight: every case that finished is in the table, and the run ends FAILED with a hint to
resume.
"""

from __future__ import annotations

import contextlib
import csv
import itertools
import math
import os
import time
import warnings
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BeforeValidator, StrictBool, model_validator

from membrane_cli.errors import MembraneError, SpecError
from membrane_cli.jobs import EXIT_OK, EXIT_SOLVER, UI, job, run_job
from membrane_cli.rundir import RunFolder
from membrane_cli.specs import (
    RunSpec,
    _check_each,
    _g,
    _in_domain,
    _no_repeats,
    _number_field,
    _values_field,
    case_name,
    parse_number,
    register,
    rho_max,
    spec_from_file,
    validate,
)

#: columns of ``tables/failure_map.csv``, in order (stable output contract)
COLUMNS: tuple[str, ...] = (
    "J0", "rho", "r0",
    "d_local_bar",  # local failure, max J = J0 (section 2.7); empty if the path ends first
    "d_energy_bar",  # energy failure, E = E_p corrected (2.212)
    "d_energy_thesis_bar",  # energy failure, E = E_p printed (2.227)
    "d_fail_bar",  # first of local and energy under the chosen formula
    "mode",  # local | energy | none (ended without failure) | unknown (solver failure first)
    "stop_reason",  # the terminal stop of the path (core/results.py STOP_REASONS)
    "stop_d_bar",
    "n_solves",  # BVP solves the case took (0: decided by the inflated sphere)
    "time_s",  # wall time of the case in its worker
    "stop_message",  # what the core said about the stop (solver failures: what went wrong)
)
NUMERIC = ("J0", "rho", "r0", "d_local_bar", "d_energy_bar", "d_energy_thesis_bar", "d_fail_bar",
           "stop_d_bar", "time_s")
TABLE = "failure_map.csv"
MODES = ("local", "energy", "none", "unknown")

#: thesis figure number of each J0 of 4.18
THESIS_FIGURES = {5.0: "4_17", 10.0: "4_18", 15.0: "4_19", 2.0: "4_20"}

#: measured (README, "membrane failure-map"): with tol 1e-6 the located failure displacements are
#: within 1e-8 of a tol = path_tol = 1e-8 reference for path_tol 1e-2, 1e-3 and 1e-4; on the
#: thesis's whole grid path_tol 1e-2 was the fastest and the only one with no spurious stop
DEFAULT_TOL = 1e-6
DEFAULT_PATH_TOL = 1e-2


def _int_field(name: str):
    def parse(v):
        if v is None:
            return None
        x = parse_number(v, name)
        if x != int(x):
            raise ValueError(f"'{name}' must be a whole number: {v!r}")
        return int(x)

    return Annotated[int | None, BeforeValidator(parse)]


def _text_field(name: str):
    def parse(v):
        if v is None:
            return None
        if not isinstance(v, str) or not v.strip():
            raise ValueError(f"'{name}' must be a non-empty address such as tcp://host:8786: {v!r}")
        return v.strip()

    return Annotated[str | None, BeforeValidator(parse)]


# --------------------------------------------------------------------------------------------
# spec
# --------------------------------------------------------------------------------------------


@register
class FailureMapSpec(RunSpec):
    """``membrane failure-map``: failure displacement and mode against inflation (4.0.5)."""

    title: ClassVar[str] = "Failure displacement against inflation, by mode (thesis 4.0.5, Figs. 4.17-4.20)."

    command: Literal["failure-map"] = "failure-map"
    J0: _values_field("J0") = (5.0,)
    rho: _values_field("rho") = (0.01, 0.1, 0.2, 0.5, 1.0)
    #: None: per (J0, rho), 1 + r0_step, 1 + 2 r0_step, ... below the printed formula's critical
    #: inflation (core/critical.py), where the thesis's curves reach d = 0
    r0: _values_field("r0") | None = None
    r0_step: _number_field("r0_step") = 0.05
    energy_formula: Literal["corrected", "thesis"] = "corrected"
    tol: _number_field("tol") = DEFAULT_TOL
    path_tol: _number_field("path_tol") = DEFAULT_PATH_TOL
    #: execution only (results do not depend on them): None = every core; 1 = in this process
    workers: _int_field("workers") = None
    scheduler: _text_field("scheduler") = None
    keep_tables: StrictBool = False

    #: fields that choose how the map is computed, not what it is (left out of the run's hash)
    EXECUTION: ClassVar[frozenset] = frozenset({"workers", "scheduler", "out", "figures", "format"})

    @model_validator(mode="after")
    def _rules(self):
        _check_each("J0", self.J0, lambda x: x > 1.0, "> 1")
        _check_each("rho", self.rho, lambda x: x > 0.0, "> 0")
        if self.r0 is not None:
            _check_each("r0", self.r0, lambda x: x > 1.0, "> 1 (an uninflated membrane is slack)")
        for name in ("J0", "rho") + (("r0",) if self.r0 is not None else ()):
            _no_repeats(name, getattr(self, name))
        for J0, rho in itertools.product(self.J0, self.rho):
            if not _in_domain(rho, J0):
                raise ValueError(f"'rho' must be <= min(J0 - 1, 1) = {_g(rho_max(J0))} for J0 = {_g(J0)}: {_g(rho)}")
        if not 0.0 < self.r0_step <= 1.0:
            raise ValueError(f"'r0_step' must be in (0, 1]: {_g(self.r0_step)}")
        if not 0.0 < self.tol <= 0.1:
            raise ValueError(f"'tol' must be in (0, 0.1]: {_g(self.tol)}")
        if not self.tol <= self.path_tol <= 0.1:
            raise ValueError(f"'path_tol' must be in [tol, 0.1] = [{_g(self.tol)}, 0.1]: {_g(self.path_tol)}")
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"'workers' must be >= 1: {self.workers}")
        if self.scheduler is not None:
            import importlib.util

            if importlib.util.find_spec("distributed") is None:
                raise ValueError(f"'scheduler' needs Dask distributed (pip install 'membrane[cluster]'): "
                                 f"{self.scheduler!r}")
        if self.r0 is None:
            for J0, rho in itertools.product(self.J0, self.rho):
                if not auto_r0(J0, rho, self.r0_step):
                    raise ValueError(
                        f"'r0' default grid must not be empty: for J0 = {_g(J0)}, rho = {_g(rho)} the critical "
                        f"inflation {_g(_r_crit(J0, rho))} is not above 1 + r0_step = {_g(1 + self.r0_step)} "
                        f"(give --r0 or a smaller --r0-step)")
        return self

    def notes(self) -> list[str]:
        out = []
        if self.scheduler is not None and self.workers is not None:
            out.append(f"'workers' = {self.workers} is not used: the cases go to the scheduler {self.scheduler}")
        if self.r0 is not None and self.r0_step != 0.05:
            out.append("'r0_step' is not used: 'r0' is given")
        return out

    def cases(self) -> list[tuple[float, float, float]]:
        """Every case (J0, rho, r0), sorted; the r0 grid of the default is per (J0, rho)."""
        out = []
        for J0, rho in itertools.product(sorted(self.J0), sorted(self.rho)):
            r0s = self.r0 if self.r0 is not None else auto_r0(J0, rho, self.r0_step)
            out.extend((J0, rho, r0) for r0 in sorted(r0s))
        return out

    def case_id(self) -> str:
        import hashlib
        import json

        data = self.model_dump(mode="json", exclude=set(self.EXECUTION))
        digest = hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:8]
        J0 = f"J{_g(self.J0[0])}-" if len(self.J0) == 1 else ""
        return f"{J0}{len(self.cases())}cases-{digest}"


def _r_crit(J0: float, rho: float) -> float:
    from membrane_cli.core.critical import critical_inflation

    return float(critical_inflation(J0, rho, formula="thesis")["r0_crit"])


def auto_r0(J0: float, rho: float, step: float) -> tuple[float, ...]:
    """1 + step, 1 + 2 step, ... strictly below the printed formula's critical inflation.

    The printed E_p (2.227) is where the thesis's curves reach d = 0 (Figs. 4.16-4.20); with the
    corrected E_p energy failure is immediate from a smaller inflation on, which the map shows as
    d_fail_bar = 0.
    """
    r_crit = _r_crit(J0, rho)
    out = []
    k = 1
    while True:
        r0 = float(f"{1.0 + k * step:.12g}")
        if r0 >= r_crit * (1.0 - 1e-12):
            break
        out.append(r0)
        k += 1
    return tuple(out)


# --------------------------------------------------------------------------------------------
# one case (runs in a worker: takes and returns plain data only)
# --------------------------------------------------------------------------------------------


def governing(d_local: float | None, d_energy: float | None, stop_reason: str) -> tuple[float | None, str]:
    """(d_fail_bar, mode): the first of local and energy failure; local wins a tie."""
    found = [(d, m) for d, m in ((d_local, "local"), (d_energy, "energy")) if d is not None]
    if found:
        return min(found, key=lambda t: (t[0], t[1] != "local"))
    return None, ("unknown" if stop_reason == "solver_failure" else "none")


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
    stop = result.stop
    d_fail, mode = governing(d_local, d_energy if energy_formula == "corrected" else d_thesis, stop.reason)
    return {
        "J0": J0, "rho": rho, "r0": r0,
        "d_local_bar": d_local, "d_energy_bar": d_energy, "d_energy_thesis_bar": d_thesis,
        "d_fail_bar": d_fail, "mode": mode,
        "stop_reason": stop.reason, "stop_d_bar": float(stop.d_bar),
        "n_solves": int(result.timings.get("n_solves", 0)), "time_s": float(time_s),
        "stop_message": stop.message,
    }


def solve_case(J0: float, rho: float, r0: float, *, tol: float, path_tol: float, energy_formula: str,
               keep_rows: bool = False) -> dict[str, Any]:
    """Indent one case and return ``{"row": map row, "rows": path rows or None}``.

    Runs in a worker process (or on a Dask worker): arguments and result are plain data.  An
    exception of the core is recorded as a ``solver_failure`` of this case (its message says it
    was an internal error) so one bad case does not end a map of hundreds.
    """
    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import make_material
    from membrane_cli.core.results import IndentResult, Stop

    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # overflow in a trial solve that the continuation then rejects and retries: routine, and
            # from many workers at once it would bury the progress bar; what fails is in the row
            warnings.simplefilter("ignore", RuntimeWarning)
            res = run_indentation(make_material("varga", J0), r0=r0, rho=rho, pressure="volume", tol=tol,
                                  path_tol=path_tol, dense=keep_rows)
    except Exception as exc:  # noqa: BLE001 - a core bug becomes this case's data, not the map's end
        res = IndentResult(params={}, rows=[], events=[], E_p=None, E_p_thesis=None, p0=float("nan"),
                           stop=Stop("solver_failure", 0.0, f"internal error in the core: {type(exc).__name__}: {exc}"),
                           profiles={})
    row = case_row(J0, rho, r0, res, energy_formula, time.perf_counter() - t0)
    return {"row": row, "rows": [dict(r) for r in res.rows] if keep_rows else None}


#: the function the job sends to workers (a module attribute so tests can substitute one)
CASE_FUNCTION: Callable[..., dict] = solve_case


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
# the table: append as cases finish, read back for resume
# --------------------------------------------------------------------------------------------


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return "" if math.isnan(v) else repr(v)
    return v


class AppendTable:
    """``tables/failure_map.csv`` opened for appending; every row is flushed at once."""

    def __init__(self, path: Path):
        from membrane_cli.errors import OutputError

        self.path = Path(path)
        new = not self.path.exists() or self.path.stat().st_size == 0
        try:
            self._fh = open(self.path, "a", newline="", encoding="utf-8")
            self._w = csv.DictWriter(self._fh, fieldnames=COLUMNS, extrasaction="ignore")
            if new:
                self._w.writeheader()
                self._fh.flush()
        except OSError as exc:
            raise OutputError(f"cannot write {str(self.path)!r}: {exc}") from exc

    def append(self, row: Mapping[str, Any]) -> None:
        self._w.writerow({k: _cell(row.get(k)) for k in COLUMNS})
        self._fh.flush()
        os.fsync(self._fh.fileno())  # a row reported done survives a crash of the machine too

    def close(self) -> None:
        self._fh.close()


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
    return rows, dropped


def _key(row: Mapping[str, Any]) -> tuple[float, float, float]:
    return (row["J0"], row["rho"], row["r0"])


def sort_rows(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Rows sorted by (J0, rho, r0): the table's order whatever the order of completion."""
    return sorted((dict(r) for r in rows), key=_key)


# --------------------------------------------------------------------------------------------
# executing cases: in this process, a process pool, or a Dask cluster
# --------------------------------------------------------------------------------------------


class WorkerLost(MembraneError, RuntimeError):
    """A worker process died (or a Dask worker was lost); the finished cases are in the table."""

    exit_code = 1


def default_workers() -> int:
    """Every core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _pool(n: int):
    """A process pool whose workers fork from a server that has already imported the core.

    ``forkserver`` rather than ``fork``: the parent may run a progress-bar thread, and forking a
    threaded process can deadlock; the preload keeps each worker's start at a fork, not at an
    import of scipy.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    # one BLAS thread per worker: N workers on N cores, not N x N threads (as Dask's nanny does);
    # the forkserver copies this environment when it starts, before it imports numpy
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    try:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["membrane_cli.failure_map", "membrane_cli.core.continuation"])
    except ValueError:  # no forkserver on this platform
        ctx = mp.get_context()
    return ProcessPoolExecutor(max_workers=n, mp_context=ctx)


def execute(tasks: list[tuple[tuple, dict]], *, workers: int = 1, scheduler: str | None = None,
            fn: Callable[..., dict] | None = None) -> Iterator[tuple[tuple, dict | BaseException]]:
    """Run ``fn(*args, **kwargs)`` for every task; yield ``(args, result or exception)`` as each ends.

    ``workers == 1`` without a scheduler runs in this process, in order.  Otherwise every task is
    submitted at once to a :class:`~concurrent.futures.ProcessPoolExecutor` of ``workers``
    processes, or to the Dask scheduler at ``scheduler`` through its ``concurrent.futures``
    interface (``distributed.Client(address).get_executor()``), and results arrive in completion
    order.  A lost worker's cases come back as exceptions; the others still arrive.
    """
    fn = CASE_FUNCTION if fn is None else fn
    if not tasks:
        return
    if scheduler is None and workers <= 1:
        for args, kwargs in tasks:
            yield args, fn(*args, **kwargs)
        return
    from concurrent.futures import as_completed

    client = None
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise SpecError("'scheduler' needs Dask distributed: pip install 'membrane[cluster]'") from None
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise SpecError(f"'scheduler' must be a reachable Dask scheduler: {scheduler!r}: {exc}") from None
        executor = client.get_executor(pure=False)
    else:
        executor = _pool(min(workers, len(tasks)))
    futures = {}
    complete = False
    try:
        for args, kwargs in tasks:
            futures[executor.submit(fn, *args, **kwargs)] = args
        for fut in as_completed(futures):
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - the case itself never raises: its worker was lost
                result = exc
            yield futures[fut], result
        complete = True
    finally:
        # interrupted (Ctrl-C, the consumer stopped): cancel what has not started, do not wait
        for fut in futures:
            fut.cancel()
        if client is not None:
            executor.shutdown(wait=complete)
            client.close()
        else:
            if not complete:
                # a SIGTERM reaches this process only: stop the workers' running cases too, or the
                # interpreter's exit would wait for them (private, but the documented way round)
                for proc in list(getattr(executor, "_processes", {}).values()):
                    proc.terminate()
            executor.shutdown(wait=complete, cancel_futures=True)


# --------------------------------------------------------------------------------------------
# the job
# --------------------------------------------------------------------------------------------


def _eta(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


@job("failure-map")
def failure_map_job(spec: FailureMapSpec, run: RunFolder, ui: UI, payload: dict):
    from membrane_cli import tables
    from membrane_cli.core.results import ALL_COLUMNS

    path = run.tables / TABLE
    cases = spec.cases()
    wanted = set(cases)
    done_rows, torn = read_rows(path)
    done = {}
    for r in done_rows:
        if _key(r) in wanted:
            done[_key(r)] = r
    if torn:
        ui.warn(f"{torn} torn or malformed line(s) of {TABLE} dropped; those cases are solved again")
    if done_rows or torn:
        # clean the table before appending (a torn last line would corrupt the next row)
        tables.write_table(path, sort_rows(done.values()), COLUMNS)
        ui.info(f"resuming: {len(done)} of {len(cases)} cases already in {TABLE}")
    todo = [c for c in cases if c not in done]
    workers = spec.workers or default_workers()
    where = f"on the Dask scheduler {spec.scheduler}" if spec.scheduler else (
        "in this process" if workers == 1 else f"on {workers} worker processes")
    run.manifest["failure_map"] = {"table": run.relative(path), "n_cases": len(cases), "n_done_before": len(done),
                                   "executor": where}
    run.write_manifest()
    payload["rows"] = [done[c] for c in cases if c in done]

    kw = dict(tol=spec.tol, path_tol=spec.path_tol, energy_formula=spec.energy_formula, keep_rows=spec.keep_tables)
    # decided by the inflated sphere (no BVP solve): here, without a round trip to a worker
    immediate = [((J0, rho, r0), kw) for J0, rho, r0 in todo if decided_by_inflation(J0, r0)]
    remote = [((J0, rho, r0), kw) for J0, rho, r0 in todo if not decided_by_inflation(J0, r0)]
    remote.sort(key=lambda t: submission_order(*t[0]))
    ui.info(f"{len(todo)} case(s) to solve ({len(immediate)} decided by the inflated sphere) {where}")

    bar = ui.task("failure map", float(max(len(todo), 1)))
    t0 = time.perf_counter()
    out = AppendTable(path)
    lost: list[tuple[tuple, BaseException]] = []
    n_new = 0

    def finished(args: tuple, result: dict | BaseException) -> None:
        nonlocal n_new
        if isinstance(result, BaseException):
            lost.append((args, result))
            ui.warn(f"{case_name(*args)}: lost with its worker: {type(result).__name__}: {result}")
            return
        row = result["row"]
        out.append(row)
        if result.get("rows") is not None:
            tables.write_table(run.tables / f"{case_name(*args)}.csv", result["rows"], ALL_COLUMNS)
        payload["rows"].append(row)
        n_new += 1
        elapsed = time.perf_counter() - t0
        eta = elapsed / n_new * (len(todo) - n_new - len(lost))
        bar.update(float(n_new), f"{n_new}/{len(todo)} cases, ETA {_eta(eta)}")
        d = row["d_fail_bar"]
        msg = (f"[{len(done) + n_new}/{len(cases)}] {case_name(*args)}: {row['mode']}"
               + (f" at {d:.6g}" if d is not None else "")
               + f"; stop {row['stop_reason']} at {row['stop_d_bar']:.6g} ({row['n_solves']} solves, {row['time_s']:.2f} s)")
        if row["stop_reason"] == "solver_failure":
            msg += f": {row['stop_message']}"
        if ui._progress is None:
            ui.info(msg)
        else:
            ui.debug(msg)

    try:
        for batch, n, scheduler in ((immediate, 1, None), (remote, workers, spec.scheduler)):
            # closing: an interrupt shuts the pool down now, not when the generator is collected
            with contextlib.closing(execute(batch, workers=n, scheduler=scheduler)) as results:
                for args, result in results:
                    finished(args, result)
    finally:
        out.close()
        bar.finish(f"{n_new}/{len(todo)} cases in {_eta(time.perf_counter() - t0)}")
    wall = time.perf_counter() - t0
    rows = sort_rows(payload["rows"])
    payload["rows"] = rows
    counts = {"mode": dict(Counter(r["mode"] for r in rows)),
              "stop_reason": dict(Counter(r["stop_reason"] for r in rows))}
    run.manifest["failure_map"].update(n_done=len(rows), n_solved_now=n_new, wall_s=round(wall, 3), counts=counts,
                                       lost=[case_name(*a) for a, _ in lost])
    if lost:
        run.write_manifest()
        raise WorkerLost(f"{len(lost)} case(s) lost with a worker ({type(lost[0][1]).__name__}); "
                         f"{len(rows)} of {len(cases)} finished cases are in {path}; "
                         f"finish with: membrane failure-map --resume {run.path}")
    tables.write_table(path, rows, COLUMNS)  # sorted: independent of completion order
    run.manifest["tables"] = [run.relative(path)]
    run.write_manifest()
    if spec.figures:
        written = map_figures(run.path, spec)
        ui.debug(f"figures: {', '.join(p.name for p in written)}")
    failures = counts["stop_reason"].get("solver_failure", 0)
    if failures:
        ui.warn(f"{failures} case(s) ended in solver_failure (stop_message in {TABLE})")
    return (EXIT_SOLVER if failures else EXIT_OK), (lambda: _summary(spec, rows))


def _fmt(x, fmt: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, fmt)


def _summary(spec: FailureMapSpec, rows: list[dict]):
    from rich.console import Group
    from rich.table import Table

    t = Table(title=f"membrane failure-map (E_p {spec.energy_formula}): failure displacement d/(2 r0)")
    for col in ("J0", "rho", "r0", "cases", "modes", "d_fail at r0 min .. max", "stops"):
        t.add_column(col)
    for (J0, rho), group in itertools.groupby(rows, key=lambda r: (r["J0"], r["rho"])):
        g = list(group)
        modes = Counter(r["mode"] for r in g)
        stops = Counter(r["stop_reason"] for r in g)
        t.add_row(_g(J0), _g(rho), f"{_g(g[0]['r0'])} .. {_g(g[-1]['r0'])}", str(len(g)),
                  ", ".join(f"{m} {n}" for m, n in sorted(modes.items())),
                  f"{_fmt(g[0]['d_fail_bar'])} .. {_fmt(g[-1]['d_fail_bar'])}",
                  ", ".join(f"{s} {n}" for s, n in sorted(stops.items())))
    modes = Counter(r["mode"] for r in rows)
    stops = Counter(r["stop_reason"] for r in rows)
    c = Table(title="counts")
    c.add_column("mode")
    c.add_column("n")
    c.add_column("stop_reason")
    c.add_column("n")
    m_items, s_items = sorted(modes.items()), sorted(stops.items())
    for i in range(max(len(m_items), len(s_items))):
        m = m_items[i] if i < len(m_items) else ("", "")
        s = s_items[i] if i < len(s_items) else ("", "")
        c.add_row(m[0], str(m[1]), s[0], str(s[1]))
    return Group(t, c)


# --------------------------------------------------------------------------------------------
# figures (drawn from the table only)
# --------------------------------------------------------------------------------------------

_MODE_MARKERS = {"local": "X", "energy": "o"}
_STOP_MARKERS = {"bottomed_out": "D", "wrinkling": "s", "shank_contact": "^", "contact_loss": "v",
                 "solver_failure": "x", "end_reached": "|"}


def _curve(g, col: str):
    return g["r0"].to_numpy(float), g[col].to_numpy(float)


def map_figures(run_dir: Path, spec: FailureMapSpec) -> list[Path]:
    """One figure per J0 (Figs. 4.17-4.20) under the chosen formula, and the two formulas compared.

    Per J0: d_fail/(2 r0) against r0/R, one curve per rho/R, a marker per case by mode (local X,
    energy o); a case that ended without failure is a hollow marker at its stop (indenter at the
    support D, wrinkling s, shank contact ^, solver failure x).
    """
    import numpy as np

    from membrane_cli.figures import _plt, _save
    from membrane_cli.tables import read_table

    plt = _plt()
    run_dir = Path(run_dir)
    df = read_table(run_dir / "tables" / TABLE)
    # the governing failure under the spec's formula, from the located failures (so a table can
    # be drawn under either formula; for the run's own formula this is its d_fail_bar and mode)
    energy = "d_energy_bar" if spec.energy_formula == "corrected" else "d_energy_thesis_bar"

    def value(x):
        return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)

    chosen = [governing(value(a), value(b), s) for a, b, s in zip(df["d_local_bar"], df[energy], df["stop_reason"])]
    df["d_fail_bar"] = [np.nan if d is None else d for d, _ in chosen]
    df["mode"] = [m for _, m in chosen]
    written = []
    for J0, gJ in df.groupby("J0", sort=True):
        fig, ax = plt.subplots(figsize=(6.4, 4.6))
        seen = set()
        for k, (rho, g) in enumerate(gJ.groupby("rho", sort=True)):
            color = f"C{k % 10}"
            g = g.sort_values("r0")
            r0, d = _curve(g, "d_fail_bar")
            ax.plot(r0, d, "-", color=color, lw=1.4, label=rf"$\bar{{\rho}}={rho:g}$")
            for mode, marker in _MODE_MARKERS.items():
                sel = (g["mode"] == mode).to_numpy()
                if sel.any():
                    ax.plot(r0[sel], d[sel], marker, color=color, ms=6, ls="none")
                    seen.add(("mode", mode))
            for _, row in g[g["mode"].isin(["none", "unknown"])].iterrows():
                marker = _STOP_MARKERS.get(row["stop_reason"], "*")
                ax.plot(row["r0"], row["stop_d_bar"], marker, mfc="none", mec=color, ms=7, ls="none")
                seen.add(("stop", row["stop_reason"]))
        for kind, name in sorted(seen):
            if kind == "mode":
                ax.plot([], [], _MODE_MARKERS[name], color="0.3", ls="none", label=f"{name} failure")
            else:
                ax.plot([], [], _STOP_MARKERS.get(name, "*"), mfc="none", mec="0.3", ls="none",
                        label=f"no failure: {name.replace('_', ' ')}")
        ax.set_xlabel(r"$r_0/R$")
        ax.set_ylabel(r"$d/(2r_0)$ at failure")
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(rf"$J_0={J0:g}$, $E_p$ {spec.energy_formula}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: the curves fill the box
        number = THESIS_FIGURES.get(float(J0))
        stem = f"fig{number}_failure_map_J{J0:g}" if number else f"failure_map_J{J0:g}"
        written.append(_save(fig, run_dir / "figures" / f"{stem}.{spec.format}"))

    # the two formulas: the same paths, the governing failure under each E_p (fmin skips a
    # missing failure; both missing stays NaN)
    J0s = sorted(df["J0"].unique())
    if not J0s:
        return written
    fig, axes = plt.subplots(1, len(J0s), figsize=(5.2 * len(J0s), 4.4), squeeze=False)
    for ax, J0 in zip(axes[0], J0s):
        gJ = df[df["J0"] == J0]
        for k, (rho, g) in enumerate(gJ.groupby("rho", sort=True)):
            g = g.sort_values("r0")
            color = f"C{k % 10}"
            local = g["d_local_bar"].to_numpy(float)
            for col, ls in (("d_energy_bar", "-"), ("d_energy_thesis_bar", "--")):
                d = np.fmin(local, g[col].to_numpy(float))
                ax.plot(g["r0"], d, ls, color=color, lw=1.4, label=rf"$\bar{{\rho}}={rho:g}$" if ls == "-" else None)
        ax.set_title(rf"$J_0={J0:g}$", fontsize=10)
        ax.set_xlabel(r"$r_0/R$")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel(r"$d/(2r_0)$ at failure")
    axes[0][0].plot([], [], "-", color="0.3", label=r"corrected $E_p$ (2.212)")
    axes[0][0].plot([], [], "--", color="0.3", label=r"printed $E_p$ (2.227)")
    axes[0][0].legend(fontsize=8)
    written.append(_save(fig, run_dir / "figures" / f"failure_map_formulas.{spec.format}"))
    return written


# --------------------------------------------------------------------------------------------
# API and resume
# --------------------------------------------------------------------------------------------


def failure_map(spec: FailureMapSpec | Mapping[str, Any] | None = None, /, **options) -> list[dict[str, Any]]:
    """The map's rows (columns :data:`COLUMNS`, sorted by J0, rho, r0), computed without files.

    Takes the fields of :class:`FailureMapSpec` as a spec, a dict or keywords
    (``failure_map(J0=5, rho=[0.1, 0.5], r0="1.1:1.5:0.1", workers=2)``).
    """
    data = spec.model_dump() if isinstance(spec, RunSpec) else dict(spec or {})
    data.update(options)
    data.setdefault("command", "failure-map")
    spec = validate(FailureMapSpec, data)
    kw = dict(tol=spec.tol, path_tol=spec.path_tol, energy_formula=spec.energy_formula, keep_rows=False)
    tasks = [((J0, rho, r0), kw) for J0, rho, r0 in spec.cases()]
    rows = []
    with contextlib.closing(execute(tasks, workers=spec.workers or default_workers(),
                                    scheduler=spec.scheduler)) as results:
        for args, result in results:
            if isinstance(result, BaseException):
                raise WorkerLost(f"{case_name(*args)} lost with its worker: {result}") from result
            rows.append(result["row"])
    return sort_rows(rows)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def resume(run_dir: str | Path, *, workers: int | str | None = None, scheduler: str | None = None,
           figures: bool | None = None, argv: list[str] | None = None, json_out: bool = False,
           quiet: bool = False) -> tuple[int, dict]:
    """Finish the map of ``run_dir`` in that folder, solving only the cases its table lacks.

    The physics comes from ``run_dir/spec.json``; ``workers`` / ``scheduler`` (either replaces
    both) and ``figures`` may change.  Raises :class:`SpecError` (exit 2) before any work when
    the folder is not a failure-map run folder or its run is still going.
    """
    import json
    import platform

    path = Path(run_dir)
    spec_path = path / "spec.json"
    if not spec_path.is_file() or not (path / "manifest.json").is_file():
        raise SpecError(f"'resume' must be a failure-map run folder holding spec.json and manifest.json: {str(path)!r}")
    try:
        manifest = json.loads((path / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SpecError(f"'resume' run folder has an unreadable manifest.json: {str(path)!r}: {exc}") from None
    if manifest.get("command") != "failure-map":
        raise SpecError(f"'resume' must be a failure-map run folder, not {manifest.get('command')!r}: {str(path)!r}")
    pid = manifest.get("pid")
    if (manifest.get("status") == "RUNNING" and manifest.get("host") == platform.node() and isinstance(pid, int)
            and pid != os.getpid() and _pid_alive(pid)):
        raise SpecError(f"'resume' run folder is still being written by process {pid}: {str(path)!r}")
    overrides: dict[str, Any] = {}
    if workers is not None or scheduler is not None:
        overrides.update(workers=workers, scheduler=scheduler)
    if figures is not None:
        overrides["figures"] = figures
    spec = spec_from_file(spec_path, "failure-map", overrides)
    run = RunFolder.reopen(path, argv=argv)
    return run_job(spec, argv=argv, json_out=json_out, quiet=quiet, run=run)
