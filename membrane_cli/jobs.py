"""Jobs: a validated spec run inside a run folder, with tables, figures, progress and exit codes.

:func:`run_job` is the one place that knows the run-folder life cycle and the exit codes; each
command contributes a *job function* ``job(spec, run, ui, payload) -> (exit_code, summary)``
registered in :data:`JOBS` under its command name:

* ``run`` is the :class:`~membrane_cli.rundir.RunFolder` (write tables under ``run.tables``,
  record finished cases with ``run.add_case``);
* ``ui`` is the :class:`UI` (progress bars and messages on stderr, copied to ``run.log``);
* ``payload`` is the ``--json`` object, filled as the job goes so an interrupted run still prints
  what it finished;
* ``summary`` is ``None`` or a callable returning a rich renderable for stdout.

Adding a command (``failure-map``, ``benchmark``) is: a spec model in :mod:`membrane_cli.specs`
(``register``), a job function here (``JOBS[name] = job``), and a thin typer command in
:mod:`membrane_cli.cli` that builds the spec with ``cli.build_spec`` and calls :func:`run_job`.

Exit codes
----------
0 every case reached a physical stop or its requested end; 1 an internal error (traceback in
run.log); 2 bad input, before any work; 3 a case ended in ``solver_failure`` (its table kept);
4 the output became unwritable mid-run; 130 interrupted.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from membrane_cli.errors import MembraneError, OutputError
from membrane_cli.rundir import COMPLETED, FAILED, INTERRUPTED, RunFolder, check_out_dir, jsonable
from membrane_cli.specs import (
    CriticalInflationSpec,
    IndentSpec,
    PenetrationEnergySpec,
    RunSpec,
    dump_spec,
)

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_SOLVER, EXIT_OUTPUT, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130


# --------------------------------------------------------------------------------------------
# progress and messages (stderr only: stdout carries results)
# --------------------------------------------------------------------------------------------


class UI:
    """Messages and progress on stderr; a rich progress bar only when stderr is a terminal."""

    def __init__(self, *, quiet: bool = False, logger=None):
        self.quiet = quiet
        self.logger = logger
        self._progress = None
        if not quiet and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._progress = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TextColumn("{task.fields[status]}"),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self._progress.start()

    def info(self, msg: str) -> None:
        if self.logger is not None:
            self.logger.info(msg)
        if not self.quiet:
            self._print(msg)

    def warn(self, msg: str) -> None:
        if self.logger is not None:
            self.logger.warning(msg)
        if not self.quiet:
            self._print(f"warning: {msg}")

    def debug(self, msg: str) -> None:
        if self.logger is not None:
            self.logger.debug(msg)

    def _print(self, msg: str) -> None:
        if self._progress is not None:
            self._progress.console.print(msg, markup=False, highlight=False)
        else:
            print(msg, file=sys.stderr, flush=True)

    def task(self, description: str, total: float) -> "_Task":
        return _Task(self, description, total)

    def close(self) -> None:
        if self._progress is not None:
            self._progress.stop()
            self._progress = None


class _Task:
    """One progress bar (or nothing, off a terminal); ``update`` takes the furthest value seen."""

    def __init__(self, ui: UI, description: str, total: float):
        self.ui, self.total, self.done = ui, total, 0.0
        self.id = None
        if ui._progress is not None:
            self.id = ui._progress.add_task(description, total=total, status="")

    def update(self, value: float | None, status: str = "") -> None:
        if value is None or not math.isfinite(value):
            return
        self.done = max(self.done, min(value, self.total))
        if self.id is not None:
            self.ui._progress.update(self.id, completed=self.done, status=status)

    def finish(self, status: str) -> None:
        if self.id is not None:
            self.ui._progress.update(self.id, completed=self.total, status=status)


# --------------------------------------------------------------------------------------------
# the shared runner
# --------------------------------------------------------------------------------------------

JobFunction = Callable[[RunSpec, RunFolder, UI, dict], tuple[int, Callable | None]]
JOBS: dict[str, JobFunction] = {}


def job(name: str):
    """Register a job function under its command name."""

    def deco(fn: JobFunction) -> JobFunction:
        JOBS[name] = fn
        return fn

    return deco


def _listed_outputs(run: RunFolder) -> list[str]:
    """Every table the manifest points to (relative to the run folder)."""
    m = run.manifest
    paths = list(m.get("tables") or [])
    for case in m.get("cases") or []:
        paths += [case["table"]] if case.get("table") else []
        paths += list((case.get("profiles") or {}).values())
    fmap = m.get("failure_map") or {}
    paths += [fmap["table"]] if fmap.get("table") else []
    return [p for p in dict.fromkeys(paths) if isinstance(p, str)]


def check_outputs(run: RunFolder) -> None:
    """Raise OutputError if a table the manifest lists is not a file (removed mid-run)."""
    missing = [p for p in _listed_outputs(run) if not (run.path / p).is_file()]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise OutputError(f"{run.path / missing[0]} is missing at the end of the run{more}")


def check_manifest_written(run: RunFolder, status: str) -> None:
    """Raise OutputError unless manifest.json on disk carries ``status``.

    RunFolder.finish only warns when the final manifest cannot be written (so it never hides the
    run's own error); a run that otherwise succeeded must not then report COMPLETED (exit 0)
    while its folder still says RUNNING.
    """
    try:
        on_disk = json.loads((run.path / "manifest.json").read_text(encoding="utf-8")).get("status")
    except (OSError, ValueError) as exc:
        raise OutputError(f"cannot read back {run.path / 'manifest.json'}: {exc}") from exc
    if on_disk != status:
        raise OutputError(f"{run.path / 'manifest.json'} could not be marked {status} (it says {on_disk})")


def error(msg: str) -> None:
    """A one-line error on stderr."""
    print(f"membrane: error: {msg}", file=sys.stderr, flush=True)


def _sigterm_as_interrupt() -> Callable[[], None]:
    """Treat SIGTERM (a scheduler or ``kill``) like Ctrl-C so the manifest says INTERRUPTED.

    Returns the function restoring the previous handler.  Only the main thread may set handlers;
    elsewhere (a worker thread) this does nothing.
    """
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def handler(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, handler)
    return lambda: signal.signal(signal.SIGTERM, previous)


def run_job(spec: RunSpec, *, argv: list[str] | None = None, json_out: bool = False, quiet: bool = False,
            run: RunFolder | None = None) -> tuple[int, dict]:
    """Run ``spec`` in a new run folder; return ``(exit_code, payload)`` after printing results.

    Bad output directories are rejected (exit 2) before the folder is created; everything after
    that ends with a manifest status set in a ``finally``.  ``run``: an existing folder reopened
    with :meth:`RunFolder.reopen` (``membrane failure-map --resume``) instead of a new one.
    """
    from membrane_cli.errors import SpecError

    notes = spec.notes()
    if run is None:
        out_dir = Path(spec.out)
        try:
            check_out_dir(out_dir)
        except SpecError as exc:
            error(str(exc))
            return EXIT_BAD_INPUT, {}
        try:
            run = RunFolder.create(out_dir, spec.command, spec.case_id(), dump_spec(spec), argv=argv, notes=notes)
        except OutputError as exc:
            error(str(exc))
            return EXIT_OUTPUT, {}
    ui = UI(quiet=quiet, logger=run.logger)
    for note in notes:
        if not quiet:
            ui._print(f"warning: {note}")
    payload: dict[str, Any] = {}
    summary = None
    code = EXIT_INTERNAL
    status = FAILED
    restore_sigterm = _sigterm_as_interrupt()
    try:
        with run:
            code, summary = JOBS[spec.command](spec, run, ui, payload)
            check_outputs(run)  # COMPLETED is never written over a missing table
        check_manifest_written(run, COMPLETED)
        status = COMPLETED
    except KeyboardInterrupt:
        status, code = INTERRUPTED, EXIT_INTERRUPTED
        ui.close()
        error(f"interrupted; partial results kept in {run.path}")
    except OSError as exc:  # OutputError included: the folder became unwritable mid-run
        status, code = FAILED, EXIT_OUTPUT
        ui.close()
        error(f"output became unwritable: {exc}")
    except MembraneError as exc:
        status, code = FAILED, exc.exit_code
        ui.close()
        error(str(exc))
    except Exception as exc:  # a bug: say so in one line; the traceback is in run.log
        status, code = FAILED, EXIT_INTERNAL
        ui.close()
        error(f"internal error: {type(exc).__name__}: {exc} (traceback in {run.path / 'run.log'})")
    finally:
        ui.close()
        restore_sigterm()
    payload = {"run_dir": str(run.path.resolve()), "status": status, **payload}
    if json_out:
        sys.stdout.write(json.dumps(jsonable(payload), allow_nan=False) + "\n")
        sys.stdout.flush()
    elif not quiet and status == COMPLETED:
        from rich.console import Console

        # off a terminal (pipes, CliRunner) rich would assume 80 columns and cut the case ids
        console = Console(file=sys.stdout, width=None if sys.stdout.isatty() else 160)
        if summary is not None:
            console.print(summary())
        console.print(f"run folder: {run.path}", markup=False, highlight=False)
    return code, payload


# --------------------------------------------------------------------------------------------
# membrane indent
# --------------------------------------------------------------------------------------------


def _stop_dict(result, columns) -> dict[str, Any]:
    """The stop with every table column at the stop (the stop's row, else the last row)."""
    row = result.stop.row or (result.rows[-1] if result.rows else {})
    out = {"reason": result.stop.reason, "d_bar": result.stop.d_bar, "message": result.stop.message}
    out.update({c: row.get(c) for c in columns if c != "d_bar"})
    return out


def _profile_name(case_id: str, d_bar: float) -> str:
    return f"{case_id}_profile_{float(d_bar)!r}.csv"


@job("indent")
def indent_job(spec: IndentSpec, run: RunFolder, ui: UI, payload: dict):
    from membrane_cli import api, tables
    from membrane_cli.core.results import ALL_COLUMNS

    payload["cases"] = []
    all_cases = api.cases(spec)
    end = spec.until if spec.until is not None else 1.0
    solver_failures = 0
    for i, case in enumerate(all_cases, 1):
        label = f"[{i}/{len(all_cases)}] {case.id}"
        table_path = run.tables / f"{case.id}.csv"
        stream = tables.StreamingTable(table_path, ALL_COLUMNS)
        bar = ui.task(label, end)
        t0 = time.perf_counter()

        def on_state(row, bar=bar, stream=stream):
            stream.append(row)  # flushed: an interrupt leaves a valid partial table
            bar.update(row.get("d_bar"), f"d/(2r0)={row.get('d_bar', float('nan')):.4g}")
            ui.debug(f"{case.id} state d_bar={row.get('d_bar')} event={row.get('event') or ''}")

        base = {"id": case.id, **case.as_dict(), "pressure": spec.pressure, "material": spec.material,
                "table": str(table_path.resolve())}
        try:
            result = api.indent_case(spec, case, on_state=on_state)
        except KeyboardInterrupt:
            stream.close()
            partial = {**base, "stop": None, "partial": True, "n_rows": stream.n_rows}
            payload["cases"].append(partial)
            run.add_case({**partial, "table": run.relative(table_path)})
            raise
        stream.close()
        stream.check()  # a write failure the core may have swallowed
        tables.write_table(table_path, result.rows, ALL_COLUMNS)  # path order
        profiles = {}
        for d_bar, prof in sorted(result.profiles.items()):
            p = run.tables / _profile_name(case.id, d_bar)
            tables.write_table(p, {k: list(v) if hasattr(v, "__len__") else v for k, v in prof.items()},
                               [c for c in tables.PROFILE_COLUMNS if c in prof])
            profiles[repr(float(d_bar))] = p
        stop = _stop_dict(result, ALL_COLUMNS)
        events = [e.as_dict() for e in result.events]
        elapsed = time.perf_counter() - t0
        bar.finish(f"{stop['reason']} at {stop['d_bar']:.6g}")
        if stop["reason"] == "solver_failure":
            solver_failures += 1
        record = {
            **base,
            "stop": stop,
            "events": events,
            "profiles": {k: str(v.resolve()) for k, v in profiles.items()},
            "E_p": result.E_p,
            "E_p_thesis": result.E_p_thesis,
            "p0": result.p0,
            "warnings": list(result.warnings),
            "n_rows": len(result.rows),
            "timings": dict(result.timings),
        }
        payload["cases"].append(record)
        run.add_case({
            **record,
            "stop": {k: stop[k] for k in ("reason", "d_bar", "message")},
            "table": run.relative(table_path),
            "profiles": {k: run.relative(v) for k, v in profiles.items()},
        })
        for w in result.warnings:
            ui.warn(f"{case.id}: {w}")
        msg = f"{case.id}: {stop['reason']} at d/(2 r0) = {stop['d_bar']:.6g} ({len(result.rows)} states, {elapsed:.2f} s)"
        if stop["reason"] == "solver_failure" and stop["message"]:
            msg += f": {stop['message']}"
        if ui._progress is None:
            ui.info(msg)
        else:
            ui.debug(msg)
    if spec.figures:
        from membrane_cli import figures

        written = figures.indent_figures(run.path, spec, [c["id"] for c in payload["cases"]])
        ui.debug(f"figures: {', '.join(p.name for p in written)}")
    return (EXIT_SOLVER if solver_failures else EXIT_OK), (lambda: _indent_summary(spec, payload))


def _fmt(x, spec: str = ".4g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


def _indent_summary(spec: IndentSpec, payload: dict):
    """The per-case table, then one line of events per case (long; kept out of the table)."""
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    ratio = "E_over_Ep" if spec.energy_formula == "corrected" else "E_over_Ep_thesis"
    t = Table(title=f"membrane indent ({spec.pressure} pressure, E_p {spec.energy_formula})")
    for col in ("case", "stop"):
        t.add_column(col, no_wrap=True)  # scripts and eyes look for these whole
    for col in ("d/(2r0)", "E/E_p", "max J/J0", "F/(G r0)"):
        t.add_column(col, justify="right", no_wrap=True)
    lines = []
    for c in payload["cases"]:
        s = c["stop"]
        t.add_row(c["id"], s["reason"], _fmt(s["d_bar"], ".6g"), _fmt(s.get(ratio)), _fmt(s.get("J_max_over_J0")),
                  _fmt(s.get("F_bar")))
        events = ", ".join(
            f"{e['kind']}{':' + e['formula'] if e.get('formula') else ''} at {e['d_bar']:.6g}" for e in c["events"]
        )
        lines.append(Text(f"{c['id']} events: {events or 'none'}"))
    return Group(t, *lines)


# --------------------------------------------------------------------------------------------
# membrane penetration-energy, membrane critical-inflation
# --------------------------------------------------------------------------------------------


@job("penetration-energy")
def penetration_energy_job(spec: PenetrationEnergySpec, run: RunFolder, ui: UI, payload: dict):
    from membrane_cli import api, tables

    res = api.penetration_energy(spec)
    table = res["table"]
    path = tables.write_table(run.tables / "penetration_energy.csv", table)
    chosen = table[api.formula_column(spec.formula)]
    payload.update(formula=spec.formula, table=str(path.resolve()),
                   rows=[{"J0": a, "rho": b, "E_p_over_AG": e} for a, b, e in zip(table["J0"], table["rho"], chosen)])
    run.manifest["tables"] = [run.relative(path)]
    if spec.figures:
        from membrane_cli import figures

        figures.penetration_figure(run.path, spec)
    ui.info(f"{len(chosen)} values of E_p/(A G) ({spec.formula}) written to {path}")
    return EXIT_OK, (lambda: _penetration_summary(spec, table))


def _penetration_summary(spec: PenetrationEnergySpec, table: dict):
    from rich.table import Table

    from membrane_cli.api import formula_column

    col = formula_column(spec.formula)
    t = Table(title=f"E_p/(A G), {spec.formula} formula (range per J0)")
    for c in ("J0", "rho", "E_p/(A G)"):
        t.add_column(c)
    for J0 in dict.fromkeys(table["J0"]):
        idx = [i for i, j in enumerate(table["J0"]) if j == J0]
        lo, hi = idx[0], idx[-1]
        t.add_row(f"{J0:g}", f"{table['rho'][lo]:g} .. {table['rho'][hi]:g}",
                  f"{table[col][lo]:.6g} .. {table[col][hi]:.6g}")
    return t


@job("critical-inflation")
def critical_inflation_job(spec: CriticalInflationSpec, run: RunFolder, ui: UI, payload: dict):
    from membrane_cli import api, tables

    res = api.critical_inflation(spec)
    crit_path = tables.write_table(run.tables / "critical_inflation.csv", res["table"], api.CRITICAL_COLUMNS)
    p_path = tables.write_table(run.tables / "inflation_pressure.csv", res["pressure_table"], api.PRESSURE_COLUMNS)
    crossovers = [{"rho": rho, "crossover_J0": j} for rho, j in res["crossover_J0"].items()]
    table = res["table"]
    payload.update(
        formula=spec.formula,
        crossover_J0=crossovers[0]["crossover_J0"] if len(crossovers) == 1 else None,
        crossovers=crossovers,
        table=str(crit_path.resolve()),
        pressure_table=str(p_path.resolve()),
        rows=[dict(zip(table, vals)) for vals in zip(*table.values())],
        warnings=res["warnings"],
    )
    run.manifest["tables"] = [run.relative(crit_path), run.relative(p_path)]
    run.manifest["crossovers"] = crossovers
    for w in res["warnings"]:
        ui.warn(w)
    for c in crossovers:
        if c["crossover_J0"] is None:
            modes = {m for m, r in zip(table["mode"], table["rho"]) if r == c["rho"]}
            ui.info(f"rho = {c['rho']:g}: no crossover; the {'/'.join(sorted(modes))} mode governs for every J0 "
                    f"({spec.formula} formula)")
        else:
            ui.info(f"rho = {c['rho']:g}: the governing mode changes at J0 = {c['crossover_J0']:.10g} "
                    f"({spec.formula} formula)")
    if spec.figures:
        from membrane_cli import figures

        figures.critical_figures(run.path, spec)
    return EXIT_OK, (lambda: _critical_summary(spec, payload))


def _critical_summary(spec: CriticalInflationSpec, payload: dict):
    from rich.table import Table

    t = Table(title=f"critical inflation, {spec.formula} formula")
    for c in ("rho", "J0 range", "mode(s)", "r0_crit range", "crossover J0"):
        t.add_column(c)
    for c in payload["crossovers"]:
        rows = [r for r in payload["rows"] if r["rho"] == c["rho"]]
        if not rows:
            continue
        modes = "/".join(sorted({r["mode"] for r in rows}))
        r0s = [r["r0_crit"] for r in rows]
        t.add_row(f"{c['rho']:g}", f"{rows[0]['J0']:g} .. {rows[-1]['J0']:g}", modes,
                  f"{min(r0s):.6g} .. {max(r0s):.6g}", _fmt(c["crossover_J0"], ".10g"))
    return t


# --------------------------------------------------------------------------------------------
# membrane reproduce
# --------------------------------------------------------------------------------------------

#: columns that record how the solver got there, not the answer; ``reproduce`` ignores them
NOISE_COLUMNS = frozenset({"solve_time_s", "mesh_nodes", "rms_residual", "bc_residual",
                           "first_integral_spread", "volume_error", "time_s", "n_solves"})


def reproduce_rtol(spec: RunSpec) -> float:
    """Tolerance a spec implies for its outputs: 100 x the solver tolerance, at least 1e-9."""
    tol = getattr(spec, "tol", None)
    return max(100.0 * tol, 1e-9) if tol is not None else 1e-9


def compare_tables(old_dir: Path, new_dir: Path, rtol: float) -> tuple[list[str], list[str]]:
    """Compare every CSV of ``old_dir/tables`` with ``new_dir/tables``; return (compared, mismatches).

    Numeric columns agree when ``|new - old| <= rtol * max(|old|, scale)`` with ``scale`` the
    column's largest magnitude (so values crossing zero are compared on the column's scale); text
    columns must be equal; :data:`NOISE_COLUMNS` are skipped.
    """
    import numpy as np

    from membrane_cli.tables import read_table

    old_files = sorted(p.name for p in (old_dir / "tables").glob("*.csv"))
    new_files = sorted(p.name for p in (new_dir / "tables").glob("*.csv"))
    mismatches = [f"{n}: missing from the new run" for n in old_files if n not in new_files]
    mismatches += [f"{n}: not in the original run" for n in new_files if n not in old_files]
    compared = []
    for name in old_files:
        if name not in new_files:
            continue
        compared.append(name)
        a, b = read_table(old_dir / "tables" / name), read_table(new_dir / "tables" / name)
        if list(a.columns) != list(b.columns):
            mismatches.append(f"{name}: columns differ")
            continue
        if len(a) != len(b):
            mismatches.append(f"{name}: {len(a)} rows in the original, {len(b)} in the new run")
            continue
        for col in a.columns:
            if col in NOISE_COLUMNS:
                continue
            x, y = a[col], b[col]
            if x.dtype.kind in "fiu" and y.dtype.kind in "fiu":
                xv, yv = x.to_numpy(float), y.to_numpy(float)
                finite = np.abs(xv[np.isfinite(xv)])
                scale = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
                ok = np.isclose(yv, xv, rtol=rtol, atol=rtol * scale, equal_nan=True)
            else:
                xs, ys = x.astype(str).where(x.notna(), ""), y.astype(str).where(y.notna(), "")
                ok = (xs == ys).to_numpy()
            if not ok.all():
                i = int(np.flatnonzero(~ok)[0])
                mismatches.append(f"{name}: column {col!r} row {i}: {x.iloc[i]!r} vs {y.iloc[i]!r}"
                                  f" ({int((~ok).sum())} value(s) differ)")
    return compared, mismatches
