"""Whole-process time of the everyday commands beside the import floor (issue 12).

    python benchmarks/startup_bench.py [--runs 5] [--tree DIR ...] [--out benchmarks/out/startup]

Each command of the issue runs as a fresh process (``python -m membrane_cli ...``, run folders
in a temporary directory) once to warm the file cache, then ``--runs`` times, all commands in
turn (round robin: the drift of a shared machine hits every command alike).  Wall time is
``time.perf_counter`` around ``subprocess.run``, CPU time (user + sys) the children's
``resource.getrusage``.  The floor, ``python -c "from scipy.integrate import solve_bvp"`` (what
any solve must import), runs in the same rounds, and every median is also given as a ratio to
the floor's: on a busy machine the ratios hold better than the seconds.

Every process gets the same bytecode cache, in a temporary folder (``PYTHONPYCACHEPREFIX``,
with ``PYTHONDONTWRITEBYTECODE`` unset; the warm-up round fills it): an installed package has
its ``.pyc`` files, and a shell that forbids writing them (as this workplace's does) would
otherwise make every measured process compile the package's sources again (~0.06 s), while
no checkout measured is written to.

``--tree DIR`` adds another checkout (imported with ``PYTHONPATH=DIR``), e.g. a worktree of the
commit before a change, measured in the same rounds; the checkout this file belongs to is always
measured.  Then the default run (``membrane indent --J0 15 --rho 0.5``) of this checkout is
broken down: start-up and imports (a process that imports what the run imports), and from a
run's manifest the core's solves, measurements and the rest of the continuation, the tables and
the figures; the rest is the run folder, the manifest and the summary.  Writes ``startup.csv`` (one line per tree and command) and ``breakdown.csv``.

Whole-process figures only: nothing here times a function inside the process it runs in.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[2]  # the checkout this module belongs to

#: (name, arguments of ``python -m membrane_cli``); None: the floor, run as its own python -c
COMMANDS: list[tuple[str, list[str] | None]] = [
    ("membrane indent --J0 15 --rho 0.5", ["indent", "--J0", "15", "--rho", "0.5"]),
    ("  --no-figures", ["indent", "--J0", "15", "--rho", "0.5", "--no-figures"]),
    ("  --no-figures --json --quiet", ["indent", "--J0", "15", "--rho", "0.5", "--no-figures", "--json", "--quiet"]),
    ("membrane penetration-energy", ["penetration-energy"]),
    ("membrane critical-inflation", ["critical-inflation"]),
    ("membrane --help", ["--help"]),
]
FLOOR = 'from scipy.integrate import solve_bvp'
FLOOR_NAME = 'floor: python -c "from scipy.integrate import solve_bvp"'


def _env(tree: Path, work: Path, **extra) -> dict:
    """The environment of a measured process: ``tree`` first on the path, bytecode cached in
    ``work/pycache`` (module docstring; the sources' absolute paths keep the trees apart)."""
    env = dict(os.environ, PYTHONPATH=str(tree), PYTHONPYCACHEPREFIX=str(work / "pycache"), **extra)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _argv(tree: Path, args: list[str] | None, out: Path, work: Path) -> tuple[list[str], dict]:
    env = _env(tree, work, PYTHONWARNINGS="ignore")
    if args is None:
        return [sys.executable, "-c", FLOOR], env
    run_args = list(args)
    if args and args[0] != "--help":
        run_args += ["--out", str(out)]
    return [sys.executable, "-m", "membrane_cli", *run_args], env


def _time(argv: list[str], env: dict, cwd: Path) -> tuple[float, float, int]:
    """Wall and CPU seconds of one process (and of the processes it waited for), and its exit
    code.  ``cwd`` outside any checkout: ``python -m`` puts the working directory first on
    sys.path, before PYTHONPATH."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.returncode


def measure(trees: list[Path], runs: int, work: Path, log=print) -> list[dict]:
    """Median, min and max wall and CPU time of every command of every tree, and of the floor."""
    jobs = [("", FLOOR_NAME, None)] + [(str(t), name, args) for t in trees for name, args in COMMANDS]
    samples: dict[tuple[str, str], list[tuple[float, float, int]]] = {(t, n): [] for t, n, _ in jobs}
    for rnd in range(runs + 1):  # round 0 warms the file cache and is not counted
        for tree, name, args in jobs:
            argv, env = _argv(Path(tree or HERE), args, work, work)
            s = _time(argv, env, work)
            if rnd:
                samples[(tree, name)].append(s)
        log(f"round {rnd}/{runs} done")
    floor = statistics.median(w for w, _, _ in samples[("", FLOOR_NAME)])
    floor_cpu = statistics.median(c for _, c, _ in samples[("", FLOOR_NAME)])
    rows = []
    for tree, name, _ in jobs:
        w = [s[0] for s in samples[(tree, name)]]
        c = [s[1] for s in samples[(tree, name)]]
        rows.append({"tree": tree or "-", "command": name.strip(), "runs": len(w),
                     "wall_median_s": statistics.median(w), "wall_min_s": min(w), "wall_max_s": max(w),
                     "cpu_median_s": statistics.median(c),
                     "wall_over_floor": statistics.median(w) / floor,
                     "cpu_over_floor": statistics.median(c) / floor_cpu,
                     "exit_codes": " ".join(sorted({str(s[2]) for s in samples[(tree, name)]}))})
    return rows


#: what the default run imports before it solves (its own modules pull in numpy and scipy),
#: with the import hooks ``cli.main`` installs (membrane_cli/skipped_docs.py, lazy_submodules.py)
IMPORTS = ("from membrane_cli import lazy_submodules, skipped_docs; skipped_docs.install(); "
           "lazy_submodules.install(); "
           "import membrane_cli.cli, membrane_cli.runner, membrane_cli.commands.indent, "
           "membrane_cli.core.continuation")


def breakdown(tree: Path, work: Path, runs: int) -> list[tuple[str, float]]:
    """Where the default run's time goes: start-up and imports (the median wall time of a
    process importing what it imports), then what its manifest says it did (one run, whose own
    wall time is the whole the parts are taken from: on a shared machine the median of the
    rounds above is another moment's)."""
    env = _env(tree, work)
    imports = statistics.median(_time([sys.executable, "-c", IMPORTS], env, work)[0] for _ in range(runs))
    out = work / "breakdown"
    argv, env = _argv(tree, COMMANDS[0][1], out, work)
    whole, _, code = _time(argv, env, work)
    if code != 0:
        raise RuntimeError(f"the breakdown run exited with {code}")
    (manifest,) = out.glob("*/manifest.json")
    m = json.loads(manifest.read_text())
    case = m["cases"][0]["timings"]
    job = m.get("timings") or {}
    parts = [("whole process (wall, this run)", whole),
             (f"start-up and imports (python -c '{IMPORTS.split('; ')[-1][7:]}', median)", imports)]
    solve, measure_s = case.get("solve_s"), case.get("measure_s")
    if solve is not None:
        parts.append((f"core: {case.get('n_solves')} solves (solve_bvp)", solve))
    if measure_s is not None:
        parts.append((f"core: measuring the {case.get('n_solves')} states", measure_s))
    if solve is not None and measure_s is not None:
        parts.append(("core: the rest of the continuation", case["total_s"] - solve - measure_s))
    for key, label in (("tables_s", "tables (CSV)"), ("figures_s", "figures (after the tables)")):
        if key in job:
            parts.append((label, job[key]))
    parts.append(("the rest (run folder, manifest, summary, exit)", whole - sum(s for _, s in parts[1:])))
    return parts


def write_csv(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def table(rows: list[dict]) -> str:
    """The Markdown table of the README's Performance section."""
    lines = ["| tree | command | wall median (min-max) | wall / floor | CPU median | CPU / floor |",
             "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| {r['tree']} | `{r['command']}` | {r['wall_median_s']:.2f} s ({r['wall_min_s']:.2f}-"
                     f"{r['wall_max_s']:.2f}) | {r['wall_over_floor']:.2f} | {r['cpu_median_s']:.2f} s | "
                     f"{r['cpu_over_floor']:.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="counted runs of each command (median of these)")
    ap.add_argument("--tree", action="append", default=[], type=Path,
                    help="another checkout to measure in the same rounds (repeatable)")
    ap.add_argument("--out", type=Path, default=HERE / "benchmarks" / "out" / "startup")
    ap.add_argument("--no-breakdown", action="store_true")
    args = ap.parse_args(argv)
    trees = [HERE] + [t.resolve() for t in args.tree]
    with tempfile.TemporaryDirectory(prefix="membrane-startup-") as tmp:
        work = Path(tmp)
        load = os.getloadavg()[0]
        rows = measure(trees, args.runs, work, log=lambda m: print(m, file=sys.stderr))
        write_csv(args.out / "startup.csv", rows)
        print(f"median of {args.runs} whole-process runs per command, round robin; load average {load:.1f} "
              f"at the start, {os.getloadavg()[0]:.1f} at the end ({os.cpu_count()} CPUs)")
        print(table(rows))
        if not args.no_breakdown:
            parts = breakdown(HERE, work, args.runs)
            write_csv(args.out / "breakdown.csv", [{"part": p, "seconds": s} for p, s in parts])
            print("\nbreakdown of `membrane indent --J0 15 --rho 0.5` (this checkout):")
            for p, s in parts:
                print(f"  {p:60s} {s:7.3f} s")
    print(f"\nwritten: {args.out / 'startup.csv'}" + ("" if args.no_breakdown else f", {args.out / 'breakdown.csv'}"))
    return 0
