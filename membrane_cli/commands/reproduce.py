"""``membrane reproduce RUN_DIR``: rerun a run folder's spec into a new folder, compare the tables.

Numeric columns agree within :func:`reproduce_rtol` relative to the column's scale, text columns
must be equal, :data:`NOISE_COLUMNS` (how the solver got there, not the answer) are skipped.
"""

from __future__ import annotations

import json
from pathlib import Path

from membrane_cli.errors import SpecError
from membrane_cli.runner import error, run_job
from membrane_cli.specs import RunSpec, spec_from_file

#: columns that record how the solver got there, not the answer; ``reproduce`` ignores them
NOISE_COLUMNS = frozenset({"solve_time_s", "mesh_nodes", "rms_residual", "bc_residual",
                           "first_integral_spread", "volume_error", "time_s", "n_solves"})


def reproduce_rtol(spec: RunSpec) -> float:
    """Tolerance a spec implies for its outputs: 100 x the solver tolerance, at least 1e-9."""
    tol = getattr(spec, "tol", None)
    return max(100.0 * tol, 1e-9) if tol is not None else 1e-9


def _column_mismatch(name: str, col: str, x, y, rtol: float) -> str | None:
    """The first differing value of a column, or None if the column agrees."""
    import numpy as np

    if x.dtype.kind in "fiu" and y.dtype.kind in "fiu":
        xv, yv = x.to_numpy(float), y.to_numpy(float)
        finite = np.abs(xv[np.isfinite(xv)])
        scale = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
        ok = np.isclose(yv, xv, rtol=rtol, atol=rtol * scale, equal_nan=True)
    else:
        xs, ys = x.astype(str).where(x.notna(), ""), y.astype(str).where(y.notna(), "")
        ok = (xs == ys).to_numpy()
    if ok.all():
        return None
    i = int(np.flatnonzero(~ok)[0])
    return (f"{name}: column {col!r} row {i}: {_plain(x.iloc[i])} vs {_plain(y.iloc[i])} "
            f"({int((~ok).sum())} value(s) differ)")


def _plain(v) -> str:
    """A table value as the CSV writes it: 0.9, 12, 'text' (not numpy's np.float64(0.9))."""
    if hasattr(v, "item"):
        v = v.item()
    return repr(v) if isinstance(v, str) else str(v)


def compare_tables(old_dir: Path, new_dir: Path, rtol: float) -> tuple[list[str], list[str]]:
    """Compare every CSV of ``old_dir/tables`` with ``new_dir/tables``; return (compared, mismatches).

    Numeric columns agree when ``|new - old| <= rtol * max(|old|, scale)`` with ``scale`` the
    column's largest magnitude (so values crossing zero are compared on the column's scale); text
    columns must be equal; :data:`NOISE_COLUMNS` are skipped.
    """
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
        tables = []
        for which, folder in (("the original", old_dir), ("the new run", new_dir)):
            try:
                tables.append(read_table(folder / "tables" / name))
            except (ValueError, OSError) as exc:  # pandas' EmptyDataError, ParserError: ValueErrors
                mismatches.append(f"{name}: unreadable in {which} ({type(exc).__name__}: {exc})")
        if len(tables) < 2:
            continue
        a, b = tables
        if list(a.columns) != list(b.columns):
            mismatches.append(f"{name}: columns differ")
            continue
        if len(a) != len(b):
            mismatches.append(f"{name}: {len(a)} rows in the original, {len(b)} in the new run")
            continue
        for col in a.columns:
            if col not in NOISE_COLUMNS:
                found = _column_mismatch(name, col, a[col], b[col], rtol)
                mismatches += [found] if found else []
    return compared, mismatches


def reproduce(run_dir: str | Path, *, out: str | None = None, figures: bool | None = None,
              argv: list[str] | None = None, json_out: bool = False, quiet: bool = False) -> int:
    """Rerun ``run_dir/spec.json`` (into a new folder beside it unless ``out``), compare, print the verdict.

    Returns the exit code: 0 the tables match, 1 they differ, the rerun's own code if it did not
    complete.  Raises :class:`SpecError` (exit 2) before any work when ``run_dir`` holds no valid spec.
    """
    from membrane_cli.commands import job_for

    run_dir = Path(run_dir)
    spec_path = run_dir / "spec.json"
    if not spec_path.is_file():
        raise SpecError(f"'RUN_DIR' must be a run folder holding spec.json: {str(run_dir)!r}")
    overrides = {"out": out if out is not None else str(run_dir.parent)}
    if figures is not None:
        overrides["figures"] = figures
    spec = spec_from_file(spec_path, None, overrides)
    code, payload = run_job(spec, job_for(spec.command), argv=argv, json_out=False, quiet=True)
    new_dir = payload.get("run_dir")
    if code not in (0, 3) or new_dir is None:  # the rerun itself failed: say how, keep its code
        error(f"the rerun did not complete (exit {code}){': ' + new_dir if new_dir else ''}")
        return code or 1
    rtol = reproduce_rtol(spec)
    compared, mismatches = compare_tables(run_dir, Path(new_dir), rtol)
    if json_out:
        print(json.dumps({"verdict": "match" if not mismatches else "mismatch", "original": str(run_dir.resolve()),
                          "run_dir": new_dir, "rtol": rtol, "tables": compared, "mismatches": mismatches}))
    elif not quiet:
        if mismatches:
            print(f"MISMATCH: {mismatches[0]}" + (f" (+{len(mismatches) - 1} more)" if len(mismatches) > 1 else "")
                  + f" [rtol {rtol:g}; new run {new_dir}]")
        else:
            print(f"MATCH: {len(compared)} table(s) agree within rtol {rtol:g} [new run {new_dir}]")
    return 0 if not mismatches else 1
