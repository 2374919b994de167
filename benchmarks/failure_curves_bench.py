"""Failure maps by event curves against the path method: times, solve counts, fallbacks, agreement.

Runs ``membrane failure-map`` on the same grid with ``--method curve`` and ``--method path`` (each
in its own run folder, the whole process timed, as a user runs it) and compares every case:
``d_local_bar``, ``d_energy_bar``, ``d_energy_thesis_bar``, ``d_wrinkle_bar``, ``d_fail_bar``,
``stop_d_bar`` within ``--agree`` (1e-6 absolute in d/(2 r0)) and ``stop_reason``, ``mode`` equal.
Default grid: the thesis's (J0 2, 5, 10, 15 x rho/R 0.01, 0.1, 0.2, 0.5, 1 x r0/R from 1.05 in steps
of 0.05 below the printed formula's critical inflation, ``--energy-formula thesis``: 265 cases).

    .venv/bin/python benchmarks/failure_curves_bench.py                      # thesis grid, 2 workers
    .venv/bin/python benchmarks/failure_curves_bench.py --r0-step 0.005 --methods curve \
        --reference benchmarks/out/failure_map_path.csv       # the finer grid, checked where they overlap
    .venv/bin/python benchmarks/failure_curves_bench.py --reference runs/<path map>/tables/failure_map.csv

Prints a table (method, cases, wall s, CPU s (with ``--workers 1`` only), summed case s, solves, curve cases, new
anchors among them, fallbacks, load average)
and the disagreements; writes ``benchmarks/out/failure_curves_bench.csv`` (one line per method)
and ``benchmarks/out/failure_curves_cases.csv`` (every case: both methods' values side by side).
A script, not a timed test: the machine may be shared, so read the load average it prints.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
COMPARED = ("d_local_bar", "d_energy_bar", "d_energy_thesis_bar", "d_wrinkle_bar", "d_fail_bar", "stop_d_bar")
EQUAL = ("stop_reason", "mode")


def run_map(method: str, args, runs: Path) -> dict:
    """One ``membrane failure-map`` process; its wall time, rows and manifest."""
    exe = Path(sys.executable).with_name("membrane")
    cmd = [str(exe), "failure-map", "--J0", args.J0, "--rho", args.rho, "--r0-step", args.r0_step,
           "--energy-formula", args.energy_formula, "--wrinkling", args.wrinkling, "--method", method,
           "--workers", str(args.workers), "--no-figures", "--json", "--quiet", "--out", str(runs / method)]
    load0 = os.getloadavg()[0]
    cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    # CPU seconds of the map, whatever else shares the cores (unlike the wall time); only with
    # one worker, which runs in the map's process: pool workers fork from a forkserver that does
    # not wait for them, so their CPU time never reaches this process's children's account
    cpu = (cpu1.ru_utime - cpu0.ru_utime) + (cpu1.ru_stime - cpu0.ru_stime) if args.workers == 1 else None
    if proc.returncode not in (0, 3):
        raise SystemExit(f"{method}: membrane failure-map failed with exit code {proc.returncode}: {proc.stderr}")
    out = json.loads(proc.stdout)
    manifest = json.loads((Path(out["run_dir"]) / "manifest.json").read_text())
    curves = manifest["failure_map"].get("curves", {})
    rows = out["rows"]
    return {"method": method, "cases": len(rows), "wall_s": wall, "cpu_s": cpu, "case_time_sum_s": sum(r["time_s"] for r in rows),
            "n_solves": sum(r["n_solves"] for r in rows), "n_curve": curves.get("n_curve", 0),
            "n_anchored": curves.get("n_anchored", 0), "n_fallback": curves.get("n_fallback", 0), "n_coarse": curves.get("n_coarse", 0),
            "load_avg_1min_before": load0, "load_avg_1min_after": os.getloadavg()[0],
            "rows": rows, "run_dir": out["run_dir"]}


def read_reference(path: str) -> list[dict]:
    """A failure_map.csv written by a path-method map, as the JSON rows are."""
    rows = []
    with open(path, newline="") as fh:
        for raw in csv.DictReader(fh):
            row = {k: (None if v == "" else v) for k, v in raw.items()}
            for k in ("J0", "rho", "r0", *COMPARED, "time_s"):
                row[k] = None if row[k] is None else float(row[k])
            row["n_solves"] = int(row["n_solves"])
            rows.append(row)
    return rows


def compare(curve: list[dict], path: list[dict], agree: float) -> tuple[list[dict], list[str], float]:
    """Case by case: (rows side by side, disagreements, largest difference in d/(2 r0))."""
    def key_of(r):  # the finer grid's r0 1 + 20 * 0.005 is the thesis grid's 1 + 2 * 0.05 to rounding
        return (r["J0"], r["rho"], round(r["r0"], 9))

    ref = {key_of(r): r for r in path}
    side, bad, worst = [], [], 0.0
    for c in curve:
        key = key_of(c)
        p = ref.get(key)
        if p is None:
            continue  # a case of a finer grid that the reference does not have
        line = {"J0": key[0], "rho": key[1], "r0": key[2]}
        for col in COMPARED:
            a, b = c[col], p[col]
            line[f"{col}_curve"], line[f"{col}_path"] = a, b
            if (a is None) != (b is None):
                bad.append(f"{key} {col}: curve {a}, path {b}")
            elif a is not None:
                worst = max(worst, abs(a - b))
                if abs(a - b) > agree:
                    bad.append(f"{key} {col}: curve {a:.10g}, path {b:.10g} ({abs(a - b):.2g})")
        for col in EQUAL:
            line[f"{col}_curve"], line[f"{col}_path"] = c[col], p[col]
            if c[col] != p[col]:
                bad.append(f"{key} {col}: curve {c[col]}, path {p[col]}")
        line.update(n_solves_curve=c["n_solves"], n_solves_path=p["n_solves"], time_s_curve=c["time_s"],
                    time_s_path=p["time_s"])
        side.append(line)
    return side, bad, worst


def write_rows(path: Path, rows: list[dict]) -> None:
    from membrane_cli.commands.failure_cases import COLUMNS

    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(COLUMNS))
        w.writeheader()
        w.writerows({k: ("" if r.get(k) is None else r[k]) for k in COLUMNS} for r in rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--J0", default="2,5,10,15")
    ap.add_argument("--rho", default="0.01,0.1,0.2,0.5,1")
    ap.add_argument("--r0-step", default="0.05")
    ap.add_argument("--energy-formula", default="thesis")
    ap.add_argument("--wrinkling", default="relax")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--methods", default="curve,path", help="comma list of curve, path [curve,path]")
    ap.add_argument("--reference", default=None, help="a path-method failure_map.csv to compare with instead")
    ap.add_argument("--agree", type=float, default=1e-6)
    ap.add_argument("--out", default=str(HERE / "out"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = Path(tempfile.mkdtemp(prefix="failure-curves-bench-"))
    results = [run_map(m, args, runs) for m in args.methods.split(",")]
    by = {r["method"]: r for r in results}
    print(f"\nfailure-map --method curve vs path ({os.cpu_count()} cores, {args.workers} workers; J0 {args.J0}; "
          f"rho {args.rho}; r0 step {args.r0_step}; --energy-formula {args.energy_formula}; --wrinkling "
          f"{args.wrinkling})")
    print(f"{'method':>6} {'cases':>6} {'wall s':>7} {'CPU s':>7} {'sum case s':>10} {'solves':>7} {'curve':>6} {'anchors':>7} {'fallback':>8} "
          f"{'coarse':>6} {'load':>9}")
    for r in results:
        print(f"{r['method']:>6} {r['cases']:>6} {r['wall_s']:>7.1f} {r['cpu_s'] if r['cpu_s'] is None else round(r['cpu_s'], 1)!s:>7} {r['case_time_sum_s']:>10.1f} {r['n_solves']:>7} "
              f"{r['n_curve']:>6} {r['n_anchored']:>7} {r['n_fallback']:>8} {r['n_coarse']:>6} "
              f"{r['load_avg_1min_before']:>4.1f}-{r['load_avg_1min_after']:<4.1f}")
    path_rows = by["path"]["rows"] if "path" in by else (read_reference(args.reference) if args.reference else None)
    if "path" in by:  # the reference of later runs on finer grids (--reference)
        write_rows(out / "failure_map_path.csv", by["path"]["rows"])
    if "curve" in by and path_rows is not None:
        side, bad, worst = compare(by["curve"]["rows"], path_rows, args.agree)
        print(f"\nagreement: {len(side)} cases compared, largest difference {worst:.3g} in d/(2 r0), "
              f"{len(bad)} disagreement(s) beyond {args.agree:g} or in stop_reason / mode")
        for line in bad[:40]:
            print("  " + line)
        if side:
            with open(out / "failure_curves_cases.csv", "w", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(side[0]))
                w.writeheader()
                w.writerows({k: ("" if v is None else v) for k, v in line.items()} for line in side)
    with open(out / "failure_curves_bench.csv", "w", newline="") as fh:
        cols = [k for k in results[0] if k != "rows"]
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows({k: r[k] for k in cols} for r in results)
    print(f"\nwritten: {out / 'failure_curves_bench.csv'}, {out / 'failure_curves_cases.csv'}; run folders in {runs}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
