"""The runner: a validated spec run inside a run folder, with progress, messages and exit codes.

:func:`run_job` is the one place that knows the run-folder life cycle and the exit codes.  Each
command (:mod:`membrane_cli.commands`) contributes a *job function*
``job(spec, run, ui, payload) -> (exit_code, summary)``:

* ``run`` is the :class:`~membrane_cli.rundir.RunFolder` (write tables under ``run.tables``,
  record finished cases with ``run.add_case``);
* ``ui`` is the :class:`UI` (progress bars and messages on stderr, copied to ``run.log``);
* ``payload`` is the ``--json`` object, filled as the job goes so an interrupted run still prints
  what it finished;
* ``summary`` is ``None`` or a callable returning what goes to stdout: plain text (a ``str``,
  printed as it is: rich takes a few hundredths of a second to import) or a rich renderable.

A job's floating-point warnings (numpy's "invalid value encountered" in a trial solve that the
continuation then rejects and retries) are routine and never reach the user; with ``quiet``
nothing but errors reaches stderr.

Exit codes
----------
0 every case reached a physical stop or its requested end; 1 an internal error (traceback in
run.log); 2 bad input, before any work; 3 a case ended in ``solver_failure`` (its table kept);
4 the output became unwritable mid-run; 130 interrupted.
"""

from __future__ import annotations

import contextlib
import json
import math
import sys
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from membrane_cli.errors import MembraneError, OutputError, SpecError
from membrane_cli.rundir import COMPLETED, FAILED, INTERRUPTED, RunFolder, check_out_dir, jsonable
from membrane_cli.specs import RunSpec, dump_spec

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_SOLVER, EXIT_OUTPUT, EXIT_INTERRUPTED = 0, 1, 2, 3, 4, 130


# --------------------------------------------------------------------------------------------
# progress and messages (stderr only: stdout carries results)
# --------------------------------------------------------------------------------------------


class UI:
    """Messages and progress on stderr; a rich progress bar only when stderr is a terminal."""

    def __init__(self, *, quiet: bool = False, logger=None):
        self.quiet = quiet
        self.logger = logger
        self.warnings: list[str] = []  #: every warning, for the --json object (also when quiet)
        self.progress = None  #: the rich Progress, or None off a terminal (and when quiet)
        if not quiet and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self.progress = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TextColumn("{task.fields[status]}"),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=False,
            )
            self.progress.start()

    @property
    def has_bar(self) -> bool:
        """A progress bar shows the news, so per-case lines go to the log only."""
        return self.progress is not None

    def info(self, msg: str) -> None:
        if self.logger is not None:
            self.logger.info(msg)
        if not self.quiet:
            self.print(msg)

    def warn(self, msg: str) -> None:
        self.warnings.append(msg)
        if self.logger is not None:
            self.logger.warning(msg)
        if not self.quiet:
            self.print(f"warning: {msg}")

    def debug(self, msg: str) -> None:
        if self.logger is not None:
            self.logger.debug(msg)

    def news(self, msg: str) -> None:
        """A line per finished case: on stderr without a progress bar, else in the log only."""
        if self.has_bar:
            self.debug(msg)
        else:
            self.info(msg)

    def print(self, msg: str) -> None:
        """A line on stderr (above the progress bar, if there is one), not logged."""
        if self.progress is not None:
            self.progress.console.print(msg, markup=False, highlight=False)
        else:
            print(msg, file=sys.stderr, flush=True)

    def task(self, description: str, total: float) -> "Task":
        return Task(self, description, total)

    def close(self) -> None:
        if self.progress is not None:
            self.progress.stop()
            self.progress = None


class Task:
    """One progress bar (or nothing, off a terminal); ``update`` takes the furthest value seen."""

    def __init__(self, ui: UI, description: str, total: float):
        self.ui, self.total, self.done = ui, total, 0.0
        self.id = None
        if ui.progress is not None:
            self.id = ui.progress.add_task(description, total=total, status="")

    def update(self, value: float | None, status: str = "") -> None:
        if value is None or not math.isfinite(value):
            return
        self.done = max(self.done, min(value, self.total))
        if self.id is not None and self.ui.progress is not None:
            self.ui.progress.update(self.id, completed=self.done, status=status)

    def finish(self, status: str) -> None:
        if self.id is not None and self.ui.progress is not None:
            self.ui.progress.update(self.id, completed=self.total, status=status)


def error(msg: str) -> None:
    """A one-line error on stderr."""
    print(f"membrane: error: {msg}", file=sys.stderr, flush=True)


# --------------------------------------------------------------------------------------------
# checks at the end of a run
# --------------------------------------------------------------------------------------------


def _listed_outputs(run: RunFolder) -> list[str]:
    """Every table the manifest points to (relative to the run folder)."""
    m = run.manifest
    paths = []  # the cases' own tables first: a message names the first one missing
    for case in m.get("cases") or []:
        paths += [case["table"]] if case.get("table") else []
        paths += list((case.get("profiles") or {}).values())
        paths += [s["table"] for s in case.get("shapes") or [] if isinstance(s, dict) and s.get("table")]
    paths += list(m.get("tables") or [])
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


# --------------------------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------------------------

JobFunction = Callable[[RunSpec, RunFolder, UI, dict], tuple[int, Callable | None]]


@contextlib.contextmanager
def quiet_numerics(quiet: bool):
    """Floating-point warnings of trial solves silenced; with ``quiet`` every warning."""
    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        if quiet:
            warnings.simplefilter("ignore")
        yield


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


def _new_folder(spec: RunSpec, argv: list[str] | None, notes: list[str]) -> tuple[RunFolder | None, int]:
    """A new run folder under ``spec.out``, or (None, exit code) after a one-line error."""
    out_dir = Path(spec.out)
    try:
        check_out_dir(out_dir)
    except SpecError as exc:
        error(str(exc))
        return None, EXIT_BAD_INPUT
    try:
        return RunFolder.create(out_dir, spec.command, spec.case_id(), dump_spec(spec), argv=argv,
                                notes=notes), EXIT_OK
    except OutputError as exc:
        error(str(exc))
        return None, EXIT_OUTPUT


def _again(spec: RunSpec, run: RunFolder) -> str:
    """The command that finishes (failure map: ``--resume``) or repeats an interrupted run."""
    if spec.command == "failure-map":
        return f"finish it with: membrane failure-map --resume {run.path}"
    return f"run it again with: membrane run {run.path / 'spec.json'}"


def _ended(exc: BaseException, run: RunFolder, spec: RunSpec) -> tuple[str, int, str]:
    """(status, exit code, message) of a run that ended in ``exc``."""
    if isinstance(exc, KeyboardInterrupt):
        return INTERRUPTED, EXIT_INTERRUPTED, f"interrupted; partial results kept in {run.path}; {_again(spec, run)}"
    if isinstance(exc, OSError):  # OutputError included: the folder became unwritable mid-run
        return FAILED, EXIT_OUTPUT, f"output became unwritable: {exc}"
    if isinstance(exc, MembraneError):
        return FAILED, exc.exit_code, str(exc)
    # a bug: say so in one line; the traceback is in run.log
    return FAILED, EXIT_INTERNAL, f"internal error: {type(exc).__name__}: {exc} (traceback in {run.path / 'run.log'})"


def _print_results(run: RunFolder, status: str, payload: dict, summary, *, json_out: bool, quiet: bool) -> None:
    if json_out:
        sys.stdout.write(json.dumps(jsonable(payload), allow_nan=False) + "\n")
        sys.stdout.flush()
    elif not quiet and status == COMPLETED:
        shown = summary() if summary is not None else None
        if shown is None or isinstance(shown, str):  # plain text: printed as it is, no rich
            sys.stdout.write((shown + "\n" if shown else "") + f"run folder: {run.path}\n")
            sys.stdout.flush()
            return
        from rich.console import Console

        # off a terminal (pipes, CliRunner) rich would assume 80 columns and cut the case ids
        console = Console(file=sys.stdout, width=None if sys.stdout.isatty() else 160)
        console.print(shown)
        console.print(f"run folder: {run.path}", markup=False, highlight=False)


def run_job(spec: RunSpec, job: JobFunction, *, argv: list[str] | None = None, json_out: bool = False,
            quiet: bool = False, run: RunFolder | None = None) -> tuple[int, dict]:
    """Run ``job`` for ``spec`` in a new run folder; return ``(exit_code, payload)`` after printing results.

    Bad output directories are rejected (exit 2) before the folder is created; everything after
    that ends with a manifest status set in a ``finally``.  ``run``: an existing folder reopened
    with :meth:`RunFolder.reopen` (``membrane failure-map --resume``) instead of a new one.
    """
    notes = spec.notes()
    if run is None:
        run, code = _new_folder(spec, argv, notes)
        if run is None:
            return code, {}
    ui = UI(quiet=quiet, logger=run.logger)
    for note in notes:
        if not quiet:
            ui.print(f"warning: {note}")
    payload: dict[str, Any] = {}
    summary = None
    restore_sigterm = _sigterm_as_interrupt()
    try:
        with run, quiet_numerics(quiet):
            code, summary = job(spec, run, ui, payload)
            check_outputs(run)  # COMPLETED is never written over a missing table
        check_manifest_written(run, COMPLETED)
        status = COMPLETED
    except (KeyboardInterrupt, Exception) as exc:  # noqa: BLE001 - every end gets a status, a code, a line
        status, code, msg = _ended(exc, run, spec)
        ui.close()
        error(msg)
    finally:
        ui.close()
        restore_sigterm()
    # every warning of the run (the spec's notes and what the job warned on stderr), also in --json
    warned = notes + [w for w in payload.get("warnings") or [] if w not in notes]
    warned += [w for w in ui.warnings if w not in warned]
    payload = {"run_dir": str(run.path.resolve()), "status": status, **payload, "warnings": warned}
    _print_results(run, status, payload, summary, json_out=json_out, quiet=quiet)
    return code, payload
