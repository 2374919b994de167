"""``membrane failure-map``: failure displacement against inflation (thesis 4.0.5, Figs. 4.17-4.20).

The job sends every case (:mod:`membrane_cli.commands.failure_cases`, what a case is and what
its row holds), or with ``method="curve"`` every (J0, rho) with its r0 list (one unit of event
curves, :mod:`membrane_cli.core.curve_map`), to a process pool or a Dask cluster
(:mod:`membrane_cli.parallel`), appends each finished case to ``tables/failure_map.csv`` (and
each unit's located mode changes to ``tables/failure_map_changes.csv``), and draws the figures
(:mod:`membrane_cli.figures.failure_map`).  No profiles, per-case tables or per-case figures are
written unless ``keep_tables`` (then the path's rows, at ``path_tol`` between events, go to
``tables/<case>.csv``).  A case with r0/R >= sqrt(J0) fails locally at d = 0; the core returns it
without a BVP solve and it is recorded in this process, never sent to a worker.

Durability
----------
Each finished case is appended to ``tables/failure_map.csv`` and flushed (and fsynced) as it
completes (in completion order); at the end the table is rewritten sorted by (J0, rho, r0), so
results do not depend on the number of workers or the order of completion.  :func:`resume`
finishes an interrupted map in its own run folder, solving only the cases the table lacks (a
torn last line is dropped).  A worker that dies (``BrokenProcessPool``, a lost Dask worker)
costs only the cases in flight: every case that finished is in the table, and the run ends
FAILED with a hint to resume.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

from membrane_cli import tables
from membrane_cli.commands.failure_cases import (
    CHANGE_COLUMNS,
    CHANGES_TABLE,
    COLUMNS,
    TABLE,
    WORKER_MODULES,
    decided_by_inflation,
    group_tasks,
    read_rows,
    row_key,
    solve_case,
    solve_group_unit,
    sort_rows,
    submission_order,
)
from membrane_cli.errors import SpecError
from membrane_cli.parallel import WorkerLost, default_workers, execute
from membrane_cli.rundir import RunFolder
from membrane_cli.runner import EXIT_OK, EXIT_SOLVER, UI, run_job
from membrane_cli.specs import FailureMapSpec, case_name, fmt, g, spec_from_file

#: the function the job sends to workers (a module attribute so tests can substitute one)
CASE_FUNCTION: Callable[..., dict] = solve_case
#: the function the curve method sends to workers: one (J0, rho) and its r0 list
GROUP_FUNCTION: Callable[..., dict] = solve_group_unit


def _eta(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    seconds = int(round(seconds))
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


def _rows_so_far(path: Path, cases: list[tuple], ui: UI) -> dict[tuple, dict]:
    """The cases already in the table (resume), the table cleaned of torn lines; {case: row}."""
    done_rows, torn = read_rows(path)
    wanted = set(cases)
    done = {row_key(r): r for r in done_rows if row_key(r) in wanted}
    if torn:
        ui.warn(f"{torn} torn or malformed line(s) of {TABLE} dropped; those cases are solved again")
    if done_rows or torn:
        # clean the table before appending (a torn last line would corrupt the next row)
        tables.write_table(path, sort_rows(done.values()), COLUMNS)
        ui.info(f"resuming: {len(done)} of {len(cases)} cases already in {TABLE}")
    return done


class _Collector:
    """Takes each finished case: appends its row, reports progress, keeps the lost ones."""

    def __init__(self, spec: FailureMapSpec, run: RunFolder, ui: UI, payload: dict, n_todo: int, n_done: int):
        self.spec, self.run, self.ui, self.payload = spec, run, ui, payload
        self.n_todo, self.n_before = n_todo, n_done
        self.n_cases = n_todo + n_done
        self.lost: list[tuple[tuple, BaseException]] = []
        self.n_new = 0
        self.t0 = time.perf_counter()
        self.bar = ui.task("failure map", float(max(n_todo, 1)))
        self.table = tables.AppendTable(run.tables / TABLE, COLUMNS, append=True, fsync=True)
        self.changes = (tables.AppendTable(run.tables / CHANGES_TABLE, CHANGE_COLUMNS, append=True, fsync=True)
                        if spec.method == "curve" else None)
        self.curve_stats: Counter = Counter()

    def __call__(self, args: tuple, result: dict | BaseException) -> None:
        if isinstance(result, BaseException):
            self.lost.append((args, result))
            self.ui.warn(f"{_unit_name(args)}: lost with its worker: {type(result).__name__}: {result}")
            return
        if "group_rows" in result:  # a (J0, rho) of the curve method
            for row in result["changes"]:
                self.changes.append(row)
            self.curve_stats.update({k: v for k, v in result["stats"].items() if isinstance(v, int)})
            # "methods" is missing where the core failed for the whole unit: every row still goes
            # in the table (each a solver_failure saying why), never dropped by the zip
            methods = result.get("methods") or ["path"] * len(result["group_rows"])
            for r0, row, how in zip(args[2], result["group_rows"], methods, strict=True):
                self.case((args[0], args[1], r0), {"row": row, "rows": None}, how)
            return
        self.case(args, result, "path")

    def case(self, args: tuple, result: dict, how: str) -> None:
        row = result["row"]
        self.table.append(row)
        if result.get("rows") is not None:
            from membrane_cli.core.results import ALL_COLUMNS

            tables.write_table(self.run.tables / f"{case_name(*args)}.csv", result["rows"], ALL_COLUMNS)
        self.payload["rows"].append(row)
        self.n_new += 1
        eta = self.elapsed() / self.n_new * (self.n_todo - self.n_new - len(self.lost))
        self.bar.update(float(self.n_new), f"{self.n_new}/{self.n_todo} cases, ETA {_eta(eta)}")
        d = row["d_fail_bar"]
        msg = (f"[{self.n_before + self.n_new}/{self.n_cases}] {case_name(*args)}: {row['mode']}"
               + (f" at {fmt(d)}" if d is not None else "")
               + f"; stop {row['stop_reason']} at {fmt(row['stop_d_bar'])} ({row['n_solves']} solves, "
                 f"{row['time_s']:.2f} s, {how})")
        if row["stop_reason"] == "solver_failure":
            msg += f": {row['stop_message']}"
        self.ui.news(msg)

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def close(self) -> None:
        self.table.close()
        if self.changes is not None:
            self.changes.close()
        self.bar.finish(f"{self.n_new}/{self.n_todo} cases in {_eta(self.elapsed())}")


def _unit_name(args: tuple) -> str:
    """A case's name, or a curve unit's: J0, rho and its r0 range."""
    if isinstance(args[2], tuple):
        return f"J{g(args[0])}_rho{g(args[1])}_r{g(args[2][0])}-{g(args[2][-1])}"
    return case_name(*args)


def failure_map_job(spec: FailureMapSpec, run: RunFolder, ui: UI, payload: dict):
    path = run.tables / TABLE
    cases = spec.cases()
    done = _rows_so_far(path, cases, ui)
    todo = [c for c in cases if c not in done]
    workers = spec.workers or default_workers()
    where = f"on the Dask scheduler {spec.scheduler}" if spec.scheduler else (
        "in this process" if workers == 1 else f"on {workers} worker processes")
    run.manifest["failure_map"] = {"table": run.relative(path), "n_cases": len(cases), "n_done_before": len(done),
                                   "executor": where}
    run.write_manifest()
    payload["rows"] = [done[c] for c in cases if c in done]

    kw = dict(tol=spec.tol, path_tol=spec.path_tol, energy_formula=spec.energy_formula, keep_rows=spec.keep_tables,
              wrinkling=spec.wrinkling)
    # decided by the inflated sphere (no BVP solve): here, without a round trip to a worker
    immediate = [((J0, rho, r0), kw) for J0, rho, r0 in todo if decided_by_inflation(J0, r0)]
    remote = sorted(((c, kw) for c in todo if not decided_by_inflation(c[0], c[2])),
                    key=lambda t: submission_order(*t[0]))
    function = CASE_FUNCTION
    if spec.method == "curve":
        # a curve is continued from case to case: one (J0, rho) is one unit of work
        remote, function = group_tasks([c for c, _ in remote], kw), GROUP_FUNCTION
    ui.info(f"{len(todo)} case(s) to solve ({len(immediate)} decided by the inflated sphere) {where}"
            + (f", {len(remote)} event-curve unit(s)" if spec.method == "curve" else ""))
    collect = _Collector(spec, run, ui, payload, len(todo), len(done))
    try:
        for batch, n, scheduler, fn in ((immediate, 1, None, CASE_FUNCTION),
                                        (remote, workers, spec.scheduler, function)):
            # closing: an interrupt shuts the pool down now, not when the generator is collected
            with contextlib.closing(execute(batch, fn, workers=n, scheduler=scheduler,
                                            preload=WORKER_MODULES)) as results:
                for args, result in results:
                    collect(args, result)
    finally:
        collect.close()
    return _finish(spec, run, ui, payload, collect, len(cases))


def _finish(spec: FailureMapSpec, run: RunFolder, ui: UI, payload: dict, collect: _Collector, n_cases: int):
    """Sorted table, manifest counts, figures; WorkerLost when a worker took cases with it."""
    path = run.tables / TABLE
    rows = sort_rows(payload["rows"])
    payload["rows"] = rows
    counts = {"mode": dict(Counter(r["mode"] for r in rows)),
              "stop_reason": dict(Counter(r["stop_reason"] for r in rows))}
    run.manifest["failure_map"].update(n_done=len(rows), n_solved_now=collect.n_new, wall_s=round(collect.elapsed(), 3),
                                       counts=counts, lost=[_unit_name(a) for a, _ in collect.lost],
                                       method=spec.method, curves=dict(collect.curve_stats))
    if collect.lost:
        run.write_manifest()
        raise WorkerLost(f"{len(collect.lost)} case(s) lost with a worker ({type(collect.lost[0][1]).__name__}); "
                         f"{len(rows)} of {n_cases} finished cases are in {path}; "
                         f"finish with: membrane failure-map --resume {run.path}")
    tables.write_table(path, rows, COLUMNS)  # sorted: independent of completion order
    run.manifest["tables"] = [run.relative(path)]
    changes = _sorted_changes(run.tables / CHANGES_TABLE)
    payload["changes"] = changes
    if spec.method == "curve":
        tables.write_table(run.tables / CHANGES_TABLE, changes, CHANGE_COLUMNS)
        run.manifest["tables"].append(run.relative(run.tables / CHANGES_TABLE))
        stats = collect.curve_stats
        ui.info(f"event curves: {stats.get('n_curve', 0)} case(s) from curves ({stats.get('n_anchored', 0)} of "
                f"them new anchors from their own coarse paths), {stats.get('n_fallback', 0)} fallback(s) to "
                f"the path method, {stats.get('n_coarse', 0)} coarse path check(s)")

    run.write_manifest()
    if spec.figures:
        from membrane_cli.figures.failure_map import map_figures

        written = map_figures(run.path, spec)
        ui.debug(f"figures: {', '.join(p.name for p in written)}")
    failures = counts["stop_reason"].get("solver_failure", 0)
    if failures:
        ui.warn(f"{failures} case(s) ended in solver_failure (stop_message in {TABLE})")
    return (EXIT_SOLVER if failures else EXIT_OK), (lambda: _summary(spec, rows))


def _sorted_changes(path: Path) -> list[dict]:
    """The changes table's rows (appended by unit, a resumed map's too), sorted, torn lines dropped."""
    import csv

    if not path.is_file():
        return []
    with open(path, newline="", encoding="utf-8") as fh:
        lines = fh.read().splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines = lines[:-1]
    out = []
    for raw in csv.DictReader(lines):
        if None in raw or any(raw.get(c) is None for c in CHANGE_COLUMNS):
            continue
        row: dict[str, Any] = dict(raw)
        for c in ("J0", "rho", "r0", "d_bar", "r0_before", "r0_after"):
            row[c] = float(raw[c]) if raw[c] not in ("", None) else None
        out.append(row)
    return sorted(out, key=lambda r: (r["J0"], r["rho"], r["change"].startswith("critical"), r["r0_before"] or 0.0,
                                      r["change"]))


def _summary(spec: FailureMapSpec, rows: list[dict]):
    """One line per (J0, rho), then the counts by mode and by stop reason."""
    from rich.console import Group
    from rich.table import Table

    words = {"corrected": "corrected E_p", "thesis": "printed E_p"}[spec.energy_formula]
    t = Table(title=f"membrane failure-map ({words}): displacement at failure d/(2 r0)")
    # two columns, not "a .. b": the first and the last case of the curve, not a range of values
    for col in ("J0", "rho", "r0 first .. last", "cases", "modes", "d_fail at first r0", "d_fail at last r0",
                "stops"):
        t.add_column(col, justify="right" if col.startswith("d_fail") else "left")
    for (J0, rho), group in itertools.groupby(rows, key=lambda r: (r["J0"], r["rho"])):
        rs = list(group)
        modes = Counter(r["mode"] for r in rs)
        stops = Counter(r["stop_reason"] for r in rs)
        t.add_row(g(J0), g(rho), f"{g(rs[0]['r0'])} .. {g(rs[-1]['r0'])}", str(len(rs)),
                  ", ".join(f"{m} {n}" for m, n in sorted(modes.items())),
                  fmt(rs[0]["d_fail_bar"]), fmt(rs[-1]["d_fail_bar"]),
                  ", ".join(f"{s} {n}" for s, n in sorted(stops.items())))
    c = Table(title="counts")
    for col in ("mode", "n", "stop_reason", "n"):
        c.add_column(col)
    m_items = sorted(Counter(r["mode"] for r in rows).items())
    s_items = sorted(Counter(r["stop_reason"] for r in rows).items())
    for m, s in itertools.zip_longest(m_items, s_items, fillvalue=("", "")):
        c.add_row(m[0], str(m[1]), s[0], str(s[1]))
    return Group(t, c)


# --------------------------------------------------------------------------------------------
# resume
# --------------------------------------------------------------------------------------------


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _check_resumable(path: Path) -> None:
    """SpecError unless ``path`` is a failure-map run folder that no live process is writing."""
    import json
    import platform

    if not (path / "spec.json").is_file() or not (path / "manifest.json").is_file():
        raise SpecError(f"'resume' must be a failure-map run folder holding spec.json and manifest.json: {str(path)!r}")
    try:
        manifest = json.loads((path / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SpecError(f"'resume' run folder has an unreadable manifest.json: {str(path)!r}: {exc}") from None
    if not isinstance(manifest, dict):
        raise SpecError(f"'resume' run folder has a manifest.json that is not a JSON object: {str(path)!r}")
    if manifest.get("command") != "failure-map":
        raise SpecError(f"'resume' must be a failure-map run folder, not {manifest.get('command')!r}: {str(path)!r}")
    # the tables before anything is written: a table that is not a file (a directory in its
    # place) read as empty, so every case was solved again before the write failed (exit 4)
    for name in (TABLE, CHANGES_TABLE):
        table = path / "tables" / name
        if table.exists() and not table.is_file():
            raise SpecError(f"'resume' run folder's table is not a file: {str(table)!r}")
    # the table's header before anything is written: a rejected resume left a COMPLETED run
    # marked FAILED (SpecError), with a 'resumed' entry
    read_rows(path / "tables" / TABLE)
    pid = manifest.get("pid")
    if (manifest.get("status") == "RUNNING" and manifest.get("host") == platform.node() and isinstance(pid, int)
            and pid != os.getpid() and _pid_alive(pid)):
        raise SpecError(f"'resume' run folder is still being written by process {pid}: {str(path)!r}")


def resume(run_dir: str | Path, *, workers: int | str | None = None, scheduler: str | None = None,
           figures: bool | None = None, argv: list[str] | None = None, json_out: bool = False,
           quiet: bool = False) -> tuple[int, dict]:
    """Finish the map of ``run_dir`` in that folder, solving only the cases its table lacks.

    The physics comes from ``run_dir/spec.json``; ``workers`` / ``scheduler`` (either replaces
    both) and ``figures`` may change.  Raises :class:`SpecError` (exit 2) before any work when
    the folder is not a failure-map run folder or its run is still going.
    """
    path = Path(run_dir)
    _check_resumable(path)
    overrides: dict[str, Any] = {}
    if workers is not None or scheduler is not None:
        overrides.update(workers=workers, scheduler=scheduler)
    if figures is not None:
        overrides["figures"] = figures
    spec = spec_from_file(path / "spec.json", "failure-map", overrides)
    run = RunFolder.reopen(path, argv=argv)
    return run_job(spec, failure_map_job, argv=argv, json_out=json_out, quiet=quiet, run=run)
