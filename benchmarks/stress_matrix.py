"""Stress matrix of issue 7: every corner of the parameter space through ``run_indentation``.

The matrix, its pass rules and the report are :mod:`membrane_cli.devtools.stress` (also used by
``tests/test_stress.py``, so the rules are one); this script selects cases, runs them two at a
time in forked processes with a wall-time cap, and writes as cases finish, so a killed matrix
keeps what it finished and ``--resume`` continues it.  Outputs (``benchmarks/out/stress/``,
gitignored):

* ``stress_matrix.csv``  one row per case (``CASE_COLUMNS``)
* ``stress_rows.csv``    one row per flagged state (``--all-rows``: every state)
* ``stress_meta.json``   which code ran (package path, git commit, local changes) and how

Usage::

    .venv/bin/python benchmarks/stress_matrix.py                # the whole matrix, 2 workers
    .venv/bin/python benchmarks/stress_matrix.py --only J0=15 --only tol=1e-3
    .venv/bin/python benchmarks/stress_matrix.py --resume       # skip cases already in the CSV
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

# run from a checkout without installing: the package is the folder next to this one
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from membrane_cli.parallel import one_blas_thread  # noqa: E402

one_blas_thread()  # the pool, not BLAS, uses the cores (before numpy loads)

from membrane_cli.devtools import stress, stress_report  # noqa: E402
from membrane_cli.tables import AppendTable  # noqa: E402

OUT_DIR = Path(__file__).resolve().parent / "out" / "stress"  # own folder: out/ is shared


def _parse_only(items) -> dict:
    sel: dict = {}
    for it in items or ():
        key, _, val = it.partition("=")
        sel.setdefault(key, []).append(val)
    return sel


def _selected(case: stress.Case, sel: dict) -> bool:
    for key, vals in sel.items():
        v = getattr(case, key if key != "r0" else "r0_label")
        if isinstance(v, float):
            if not any(math.isclose(v, float(x)) for x in vals):
                return False
        elif str(v) not in vals:
            return False
    return True


def _write_meta(path: Path, args, n_cases: int) -> None:
    """Which code ran: the package path, its git commit and whether the tree had local changes."""
    import membrane_cli

    pkg = Path(membrane_cli.__file__).resolve().parent
    git = {}
    for key, cmd in (("commit", ["rev-parse", "HEAD"]), ("status", ["status", "--porcelain", "--untracked-files=no"])):
        try:
            git[key] = subprocess.run(["git", "-C", str(pkg), *cmd], capture_output=True, text=True,
                                      timeout=10).stdout.strip()
        except (OSError, subprocess.SubprocessError):
            git[key] = None
    meta = {"started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "package": str(pkg), "git": git,
            "n_cases": n_cases, "workers": args.workers, "timeout_s": args.timeout, "resume": args.resume,
            "only": args.only, "issue7": args.issue7, "python": sys.version.split()[0], "argv": sys.argv}
    path.write_text(json.dumps(meta, indent=2, sort_keys=True) + "\n")


def _arguments(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=600.0, help="wall-time cap per case, s")
    ap.add_argument("--out", type=Path, default=OUT_DIR)
    ap.add_argument("--only", action="append", metavar="KEY=VALUE",
                    help="keep cases with J0/rho/r0/pressure/tol = VALUE (r0 by label, e.g. pmax); repeatable")
    ap.add_argument("--issue7", action="store_true",
                    help="issue 7's matrix only (stress.ISSUE7: 1296 of the 2478 cases), --only within it")
    ap.add_argument("--resume", action="store_true", help="skip cases already in stress_matrix.csv")
    ap.add_argument("--all-rows", action="store_true", help="write every state to stress_rows.csv")
    ap.add_argument("--report-only", action="store_true", help="print the report of the existing CSV")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    return ap.parse_args(argv)


def main(argv=None) -> int:
    args = _arguments(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    case_csv, rows_csv = args.out / "stress_matrix.csv", args.out / "stress_rows.csv"
    if args.report_only:
        stress_report.report(stress_report.read_summaries(case_csv))
        return 0
    sel = _parse_only(args.only)
    matrix = stress.matrix_cases(**stress.ISSUE7) if args.issue7 else stress.matrix_cases()
    cases = [c for c in matrix if _selected(c, sel)]
    if args.list:
        for c in cases:
            print(c.id)
        print(f"{len(cases)} cases", file=sys.stderr)
        return 0
    done = {s["id"] for s in stress_report.read_summaries(case_csv)} if args.resume else set()
    # loose tolerances first: the whole matrix's shape shows early, the slow 1e-8 cases last
    todo = sorted((c for c in cases if c.id not in done), key=lambda c: -c.tol)
    _write_meta(args.out / "stress_meta.json", args, len(cases))
    print(f"{len(cases)} cases selected, {len(todo)} to run, {args.workers} workers, cap {args.timeout:g} s",
          file=sys.stderr, flush=True)
    # NaN as "nan": a non-finite worst diagnostic must stay distinguishable from a missing one
    cw = AppendTable(case_csv, stress.CASE_COLUMNS, append=args.resume, nan="nan")
    rw = AppendTable(rows_csv, stress.ROW_COLUMNS, append=args.resume, nan="nan")
    t0 = time.perf_counter()
    n_done = 0

    def on_done(case, summary, recs):
        nonlocal n_done
        n_done += 1
        cw.append(summary)
        for rec in recs:
            if args.all_rows or rec["flags"]:
                rw.append(rec)
        print(f"[{n_done}/{len(todo)} {time.perf_counter() - t0:.0f}s] {case.id}: {summary['outcome']}"
              f" d={stress_report.number(summary.get('stop_d_bar')):.4g} rows={summary.get('n_rows', '')}"
              f" flagged={summary.get('n_flagged_rows', '')} {stress_report.number(summary.get('time_s')):.1f}s",
              file=sys.stderr, flush=True)

    try:
        stress.run_pool(todo, workers=args.workers, timeout=args.timeout, on_done=on_done)
    finally:
        cw.close()
        rw.close()
    wanted = {c.id for c in cases}
    stress_report.report([s for s in stress_report.read_summaries(case_csv) if s["id"] in wanted])
    return 0


if __name__ == "__main__":
    sys.exit(main())
