"""``membrane collect RUN_DIR... [--out FILE]``: every case's summary row from many run folders.

A shell loop over runs (``for r0 in ...; do membrane indent --r0 $r0; done``) leaves one run
folder per run; ``membrane collect runs/*`` ends it in one table: the summary row of every case
(:data:`membrane_cli.summary.SUMMARY_COLUMNS`) of every ``indent`` and ``failure-map`` run folder
given, in the order given, after the columns :data:`LEAD_COLUMNS` (which folder, which command,
the run's status).  The rows come from the folders' tables only:

* ``indent``: ``tables/summary.csv``; a folder written before that table existed is read from
  its manifest's cases (stop and events; the failure is recomputed by the core's rule);
* ``failure-map``: ``tables/failure_map.csv``, each row's governing failure under both E_p
  formulas (a line torn by a crash is left out).

Folders of other commands (penetration-energy, critical-inflation) have no cases: they are left
out with a note.  A path that is not a run folder is bad input (exit 2), before anything is
written.  An interrupted run contributes the cases it finished (its ``status`` says
INTERRUPTED); the unfinished case is left out with a note.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from membrane_cli.errors import OutputError, SpecError
from membrane_cli.summary import SUMMARY_COLUMNS, map_summary_rows, summary_row

#: the columns in front of the summary columns
LEAD_COLUMNS: tuple[str, ...] = ("run_dir", "command", "status")
COLUMNS: tuple[str, ...] = LEAD_COLUMNS + SUMMARY_COLUMNS
#: commands whose run folders have cases
CASE_COMMANDS = ("indent", "failure-map")
SUMMARY_TABLE = "summary.csv"
MAP_TABLE = "failure_map.csv"


def _manifest(run_dir: Path) -> dict[str, Any]:
    path = run_dir / "manifest.json"
    if not path.is_file():
        raise SpecError(f"'RUN_DIR' must be a run folder holding manifest.json: {str(run_dir)!r}")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise SpecError(f"'RUN_DIR' has an unreadable manifest.json: {str(run_dir)!r}: {exc}") from None
    if not isinstance(data, dict):
        raise SpecError(f"'RUN_DIR' has a manifest.json that is not a JSON object: {str(run_dir)!r}")
    return data


def _read_csv(path: Path) -> list[dict[str, str]]:
    """Rows of a CSV written by the project; a last line cut short by a crash is dropped.  A
    table that is not text (a binary file, another encoding) is bad input."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"'RUN_DIR' has an unreadable {path.parent.name}/{path.name}: "
                        f"{str(path.parents[1])!r}: {exc}") from None
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
    reader = csv.DictReader(io.StringIO(text))
    return [r for r in reader if None not in r and all(v is not None for v in r.values())]


def _number(text: Any) -> Any:
    """A table cell as a number when it is one (empty: None)."""
    if text is None or text == "":
        return None
    try:
        v = float(text)
    except (TypeError, ValueError):
        return text
    return v if math.isfinite(v) else None


def _cases(run_dir: Path, manifest: dict) -> list[dict]:
    """The manifest's ``cases``: a list of objects, or bad input naming the folder."""
    cases = manifest.get("cases") or []
    if not isinstance(cases, list) or not all(isinstance(c, dict) for c in cases):
        raise SpecError(f"'RUN_DIR' has a manifest.json whose 'cases' is not a list of objects: "
                        f"{str(run_dir)!r}")
    return cases


def _indent_rows(run_dir: Path, manifest: dict, note: Callable[[str], None]) -> list[dict[str, Any]]:
    table = run_dir / "tables" / SUMMARY_TABLE
    if table.is_file():
        rows = []
        for raw in _read_csv(table):
            if not raw.get("case"):
                continue  # not a summary row (a table of other columns): counted as missing below
            row = {c: raw.get(c) for c in SUMMARY_COLUMNS}
            for c in SUMMARY_COLUMNS:
                if c not in ("case", "pressure", "material", "stop_reason", "mode_corrected", "mode_thesis"):
                    row[c] = _number(row[c])
            rows.append(row)
        partial = sum(1 for c in _cases(run_dir, manifest) if c.get("partial"))
    else:  # a run folder from before tables/summary.csv: its manifest has the stops and events
        from membrane_cli.core.results import Event, Stop, governing_failure

        rows, partial = [], 0
        for c in _cases(run_dir, manifest):
            if c.get("partial") or not c.get("stop"):
                partial += 1
                continue
            events = [Event(e["kind"], float(e["d_bar"]), e.get("formula")) for e in c.get("events") or []]
            stop = Stop(c["stop"]["reason"], float(c["stop"]["d_bar"]))
            failure = {f: governing_failure(events, stop, f) for f in ("corrected", "thesis")}
            rows.append(summary_row({**c, "failure": failure}))
    if partial:
        note(f"{run_dir}: {partial} unfinished case(s) of an interrupted run left out")
    return rows


def _map_rows(run_dir: Path) -> list[dict[str, Any]]:
    table = run_dir / "tables" / MAP_TABLE
    if not table.is_file():
        return []
    rows = [r for r in _read_csv(table) if r.get("J0") and r.get("rho") and r.get("r0")]
    try:
        return map_summary_rows(rows)
    except ValueError as exc:  # a cell that is no number where the map writes one
        raise SpecError(f"'RUN_DIR' has a tables/{MAP_TABLE} with a cell that is not a number: "
                        f"{str(run_dir)!r}: {exc}") from None


def collect(run_dirs: Sequence[str | Path], *, note: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """Summary rows (:data:`COLUMNS`) of every case of ``run_dirs``, in the order given.

    Every path is checked before any is read: one that is not a run folder raises
    :class:`SpecError` naming it.  ``note(message)`` hears about folders or cases left out.
    """
    note = note or (lambda msg: None)
    if not run_dirs:
        raise SpecError("'RUN_DIR' must name at least one run folder")
    folders = [(Path(d), _manifest(Path(d))) for d in run_dirs]
    out: list[dict[str, Any]] = []
    for run_dir, manifest in folders:
        command = manifest.get("command")
        if command not in CASE_COMMANDS:
            note(f"{run_dir}: a {command} run has no cases; left out")
            continue
        rows = _indent_rows(run_dir, manifest, note) if command == "indent" else _map_rows(run_dir)
        # a finished run whose table has fewer cases than its manifest: a table cut short or
        # edited, which gave a header alone (or fewer rows) without a word
        record = manifest.get("failure_map")
        expected = (len([c for c in _cases(run_dir, manifest) if not c.get("partial")]) if command == "indent"
                    else record.get("n_done") if isinstance(record, dict) else None)
        if manifest.get("status") == "COMPLETED" and isinstance(expected, int) and len(rows) < expected:
            table = SUMMARY_TABLE if command == "indent" else MAP_TABLE
            note(f"{run_dir}: tables/{table} has {len(rows)} of the run's {expected} cases "
                 "(cut short or edited?); only those are collected")
        lead = {"run_dir": str(run_dir), "command": command, "status": manifest.get("status")}
        out.extend({**lead, **r} for r in rows)
    return out


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float) and not math.isfinite(v):
        return ""
    return v


def to_csv(rows: Iterable[dict[str, Any]]) -> str:
    """The rows as CSV text, :data:`COLUMNS` in order (full precision, empty field = missing)."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: _cell(r.get(c)) for c in COLUMNS})
    return buf.getvalue()


def write(text: str, out: str | Path, run_dirs: Sequence[str | Path] = ()) -> Path:
    """Write ``text`` to ``out`` through a temporary file and an atomic rename; never over a
    table of one of the ``run_dirs`` it was collected from."""
    out = Path(out)
    for d in run_dirs:
        tables = (Path(d) / "tables").resolve()
        if out.resolve().parent == tables:
            raise SpecError(f"'--out' must not be in a collected run's tables folder: {str(out)!r}")
    if out.is_dir():
        raise SpecError(f"'--out' must be a file, not a folder: {str(out)!r}")
    if not out.parent.is_dir():
        raise SpecError(f"'--out' must be in an existing folder: {str(out)!r}")
    tmp = out.with_name(out.name + ".tmp")
    try:
        tmp.write_text(text, encoding="utf-8")
        os.replace(tmp, out)
    except OSError as exc:
        raise OutputError(f"cannot write {str(out)!r}: {exc}") from exc
    return out
