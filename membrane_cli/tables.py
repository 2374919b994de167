"""CSV tables: the source of truth of every run (figures are drawn from them).

Numbers are written at full precision (Python's shortest round-trip repr), missing values as an
empty field, so ``pandas.read_csv`` gives back exactly the floats the solver produced.

Two ways of writing a table:

* :class:`AppendTable` appends one row at a time *as the work produces it* and flushes, so an
  interrupted run leaves a valid partial table: a case table of ``membrane indent`` (one row per
  converged state), ``tables/failure_map.csv`` (one row per finished case, fsynced) and the
  stress matrix's CSV files all use it;
* :func:`write_table` rewrites a finished table (path order, sorted) through a temporary file
  and an atomic rename.

Writing needs only the csv module; pandas is imported only to read a table into a DataFrame
(:func:`read_table`: the indentation and failure-map figures, reproduce); :func:`read_columns`
reads one into numpy columns.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from membrane_cli.errors import OutputError

#: columns of a profile table (deformed shape at one displacement)
PROFILE_COLUMNS: tuple[str, ...] = ("phi", "u", "h", "lam", "mu", "J", "T1", "T2", "p_c", "region")


def cell(v: Any, nan: str = "") -> Any:
    """A value as the csv module should write it: None and NaN as ``nan``, numpy scalars as Python."""
    if v is None:
        return ""
    if hasattr(v, "item") and not isinstance(v, (str, bytes)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return nan if math.isnan(v) else repr(v)
    return v


class AppendTable:
    """A CSV written row by row; every row is flushed, so the file is always a valid table.

    Parameters
    ----------
    path, columns
        The file and its columns, in order (other keys of a row are ignored).
    append : bool
        Continue an existing non-empty file (its header is kept); otherwise the file is written
        anew with a header.
    fsync : bool
        Also ``os.fsync`` every row: a row reported done then survives a crash of the machine.
    nan : str
        How NaN is written: empty (missing, the rule of the run tables) or e.g. ``"nan"`` where a
        non-finite value must stay distinguishable from a missing one.
    comment : sequence of str
        Lines written as ``# line`` before the header (:func:`read_table` skips them).

    A write failure (disk full, folder removed) is kept in :attr:`error` as well as raised (as
    :class:`~membrane_cli.errors.OutputError`), so a caller whose callback exceptions may be
    swallowed can still tell (:meth:`check`).
    """

    def __init__(self, path: Path, columns: Sequence[str], *, append: bool = False, fsync: bool = False,
                 nan: str = "", comment: Sequence[str] = ()):
        self.path = Path(path)
        self.columns = tuple(columns)
        self.fsync, self.nan = fsync, nan
        self.error: OutputError | None = None
        self.n_rows = 0
        try:
            resume = append and self.path.exists() and self.path.stat().st_size > 0
            self._fh = open(self.path, "a" if resume else "w", newline="", encoding="utf-8")
            self._writer = csv.DictWriter(self._fh, fieldnames=self.columns, extrasaction="ignore")
            if not resume:
                for line in comment:  # e.g. the units of dimensional columns
                    self._fh.write(f"# {line}\n")
                self._writer.writeheader()
                self._fh.flush()
        except OSError as exc:
            raise OutputError(f"cannot write {str(self.path)!r}: {exc}") from exc

    def append(self, row: Mapping[str, Any]) -> None:
        if self.error is not None:
            raise self.error
        try:
            self._writer.writerow({k: cell(row.get(k), self.nan) for k in self.columns})
            self._fh.flush()
            if self.fsync:
                os.fsync(self._fh.fileno())
            self.n_rows += 1
        except OSError as exc:
            self.error = OutputError(f"cannot write {str(self.path)!r}: {exc}")
            raise self.error from exc

    def rows_in_file(self) -> int:
        """The data rows the file holds now, counted in the file (after :meth:`close`).

        :attr:`n_rows` counts the appends that returned; an interrupt (Ctrl-C, SIGTERM raised as
        KeyboardInterrupt) can land after a row is written and before it is counted, and
        :meth:`close` then flushes that row too.  What a manifest says of a partial table must be
        what the table holds, so it is counted here.  The csv module writes each row in one call,
        so the file holds whole rows.
        """
        try:
            with open(self.path, newline="", encoding="utf-8") as fh:
                records = csv.reader(line for line in fh if not line.startswith("#"))
                return max(sum(1 for _ in records) - 1, 0)  # less the header
        except (OSError, UnicodeDecodeError, csv.Error):
            return self.n_rows

    def check(self) -> None:
        """Raise the write error met while appending, if any."""
        if self.error is not None:
            raise self.error

    def close(self) -> None:
        try:
            self._fh.close()
        except OSError as exc:
            if self.error is None:
                self.error = OutputError(f"cannot write {str(self.path)!r}: {exc}")


def write_table(path: Path, rows, columns: Sequence[str] | None = None, *,
                comment: Sequence[str] = ()) -> Path:
    """Write a table (row dicts or a column dict) as CSV, atomically; returns the path.
    ``comment`` lines go before the header as ``# line``.

    The csv module writes what ``pandas.DataFrame.to_csv`` wrote (shortest round-trip floats,
    missing values empty, ``\\n`` line ends, columns in order of first appearance unless given),
    without importing pandas: a quarter of a second of every run that only writes tables.
    """
    path = Path(path)
    if isinstance(rows, Mapping):
        n = max((len(v) for v in rows.values()), default=0)
        if columns is None:
            columns = list(rows)
        body = zip(*(_column_cells(rows.get(c), n) for c in columns)) if columns else iter(())
    else:
        rows = list(rows)
        if columns is None:
            columns = list(dict.fromkeys(k for row in rows for k in row))
        body = ([cell(row.get(c)) for c in columns] for row in rows)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            for line in comment:
                fh.write(f"# {line}\n")
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(columns)
            w.writerows(body)
        os.replace(tmp, path)
    except OSError as exc:
        raise OutputError(f"cannot write {str(path)!r}: {exc}") from exc
    return path


def _column_cells(values, n: int) -> list:
    """The cells of one column of a column dict, as :func:`cell` writes them, a whole column at
    a time (``tolist`` makes the Python scalars in C: a profile table of 200 rows was written
    cell by cell in 10 ms); a missing column is empty."""
    if values is None:
        return [""] * n
    vals = values.tolist() if hasattr(values, "tolist") else [cell(v) for v in values]
    if len(vals) != n:
        raise ValueError(f"columns of unequal length: {len(vals)} and {n}")
    return [("" if v != v else repr(v)) if isinstance(v, float) and not math.isfinite(v) else
            ("" if v is None else v) for v in vals]


def comment_lines(path: Path) -> list[str]:
    """The ``#`` lines before a table's header, without the ``# ``."""
    out = []
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.startswith("#"):
                break
            out.append(line[1:].strip())
    return out


def read_columns(path: Path) -> dict[str, Any]:
    """A table written here as numpy columns, without pandas: a column whose every field is a
    number or empty is float (empty fields NaN), any other column an array of str; the comment
    lines before the header skipped.  For code that only plots a table (the closed forms'
    figures): importing pandas was a seventh of such a run."""
    import numpy as np

    skip = len(comment_lines(path))
    with open(path, newline="", encoding="utf-8") as fh:
        for _ in range(skip):  # the comment lines before the header
            fh.readline()
        reader = csv.reader(fh)
        header = next(reader)
        cols = list(zip(*reader)) or [()] * len(header)
    out: dict[str, Any] = {}
    for name, values in zip(header, cols):
        try:
            out[name] = np.array([float(v) if v != "" else np.nan for v in values], dtype=float)
        except ValueError:
            out[name] = np.array(values, dtype=str)
    return out


def read_table(path: Path):
    """Read a table written here (empty fields become NaN; text columns stay text; the comment
    lines before the header skipped)."""
    import pandas as pd

    return pd.read_csv(path, keep_default_na=False, na_values=[""], skiprows=len(comment_lines(path)))
