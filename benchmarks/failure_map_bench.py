"""Benchmark of ``membrane failure-map`` on the thesis's whole grid (section 4.0.5, Figs. 4.17-4.20).

Grid: J0 in {2, 5, 10, 15} x rho/R in {0.01, 0.1, 0.2, 0.5, 1} (rho <= min(J0 - 1, 1)) x r0/R from
1.05 in steps of 0.05 below the printed formula's critical inflation (the failure map's default
r0 grid).  Runs the map with each requested worker count (default 1 and 2), each in its own run
folder, and reports wall time, cases per second and the speed-up over the first count; then the
counts by mode and by stop reason, the slowest cases, and every case that ended in
``solver_failure`` with its message (identical across worker counts, or it says so).

    .venv/bin/python benchmarks/failure_map_bench.py               # 1 and 2 workers, whole grid
    .venv/bin/python benchmarks/failure_map_bench.py --workers 2 --J0 5

Writes ``benchmarks/out/failure_map_bench.csv`` (one line per worker count) and
``benchmarks/out/failure_map_cases.csv`` (every case of the last run with its time and stop).
This is a script, not a timed test: the machine is shared, so read the load average it prints.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", default="1,2", help="comma list of worker counts [1,2]")
    ap.add_argument("--J0", default="2,5,10,15")
    ap.add_argument("--rho", default="0.01,0.1,0.2,0.5,1")
    ap.add_argument("--r0-step", default="0.05")
    ap.add_argument("--tol", default=None, help="event tolerance [the command's default]")
    ap.add_argument("--path-tol", default=None, help="path tolerance [the command's default]")
    ap.add_argument("--method", default=None, choices=("curve", "path"),
                    help="the map's method [the command's default, curve]")
    ap.add_argument("--out", default=str(HERE / "out"))
    args = ap.parse_args(argv)

    from membrane_cli.commands.failure_map import failure_map_job
    from membrane_cli.core.penetration import in_domain
    from membrane_cli.runner import run_job
    from membrane_cli.specs import FailureMapSpec, parse_values, validate

    J0s = parse_values(args.J0, "J0")
    rhos = parse_values(args.rho, "rho")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = Path(tempfile.mkdtemp(prefix="failure-map-bench-"))
    results, tables = [], {}
    for n in (int(w) for w in args.workers.split(",")):
        # one map when every rho fits every J0 (the thesis's grid); otherwise J0 by J0, added up
        groups = [list(J0s)] if all(in_domain(r, J) for J in J0s for r in rhos) else [[J] for J in J0s]
        t0 = time.perf_counter()
        rows = []
        for group in groups:
            ok = tuple(r for r in rhos if in_domain(r, min(group)))
            data = dict(command="failure-map", J0=group, rho=list(ok), r0_step=args.r0_step, workers=n,
                        figures=False, out=str(runs / f"w{n}"))
            if args.tol:
                data["tol"] = args.tol
            if args.path_tol:
                data["path_tol"] = args.path_tol
            if args.method:
                data["method"] = args.method
            spec = validate(FailureMapSpec, data)
            code, payload = run_job(spec, failure_map_job, argv=sys.argv, quiet=True)
            if code not in (0, 3):
                print(f"J0 = {group}, {n} worker(s): the map failed with exit code {code}", file=sys.stderr)
                return code or 1
            rows += payload["rows"]
        wall = time.perf_counter() - t0
        tables[n] = rows
        results.append({"workers": n, "cases": len(rows), "wall_s": wall, "cases_per_s": len(rows) / wall,
                        "case_time_sum_s": sum(r["time_s"] for r in rows),
                        "n_solves": sum(r["n_solves"] for r in rows),
                        "load_avg_1min": os.getloadavg()[0]})
        print(f"{n} worker(s): {len(rows)} cases in {wall:.1f} s", file=sys.stderr, flush=True)
    _report(args, results, tables, out, runs)
    print(json.dumps({"results": results}), file=sys.stderr)
    return 0


def _report(args, results: list[dict], tables: dict, out: Path, runs: Path) -> None:
    """Timings per worker count, counts, slowest cases and solver failures; the two CSV files."""
    from membrane_cli.commands.failure_cases import COLUMNS

    base = results[0]["wall_s"]
    for r in results:
        r["speed_up"] = base / r["wall_s"]
    print(f"\nmembrane failure-map benchmark ({platform.node()}, {os.cpu_count()} cores; "
          f"J0 {args.J0}; rho {args.rho}; r0 step {args.r0_step}; method {args.method or 'curve (default)'})")
    print(f"{'workers':>7} {'cases':>6} {'wall s':>8} {'cases/s':>8} {'speed-up':>8} {'sum case s':>10} "
          f"{'solves':>7} {'load':>5}")
    for r in results:
        print(f"{r['workers']:>7} {r['cases']:>6} {r['wall_s']:>8.1f} {r['cases_per_s']:>8.3f} {r['speed_up']:>8.2f} "
              f"{r['case_time_sum_s']:>10.1f} {r['n_solves']:>7} {r['load_avg_1min']:>5.1f}")
    last = tables[results[-1]["workers"]]
    print("\nby mode:", dict(sorted(Counter(r["mode"] for r in last).items())))
    print("by stop_reason:", dict(sorted(Counter(r["stop_reason"] for r in last).items())))
    same = all(_strip(tables[n]) == _strip(last) for n in tables)
    print("rows identical across worker counts (time_s aside):", same)
    print("\nslowest cases:")
    for r in sorted(last, key=lambda r: -r["time_s"])[:8]:
        print(f"  J0={r['J0']:g} rho={r['rho']:g} r0={r['r0']:g}: {r['time_s']:.1f} s, {r['n_solves']} solves, "
              f"{r['mode']}, stop {r['stop_reason']} at {r['stop_d_bar']:.4g}")
    bad = [r for r in last if r["stop_reason"] == "solver_failure"]
    print(f"\nsolver_failure: {len(bad)} case(s)")
    for r in bad:
        print(f"  J0={r['J0']:g} rho={r['rho']:g} r0={r['r0']:g} at d/(2r0)={r['stop_d_bar']:.4g}: {r['stop_message']}")

    with open(out / "failure_map_bench.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(results[0]))
        w.writeheader()
        w.writerows(results)
    with open(out / "failure_map_cases.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        w.writeheader()
        w.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in last)
    print(f"\nwritten: {out / 'failure_map_bench.csv'}, {out / 'failure_map_cases.csv'}; run folders in {runs}")


def _strip(rows):
    return [{k: v for k, v in r.items() if k != "time_s"} for r in rows]


if __name__ == "__main__":
    sys.exit(main())
