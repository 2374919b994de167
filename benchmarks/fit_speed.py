"""Benchmark of the fit (``membrane fit``, issue 15): cost of one forward evaluation, time and
accuracy of a three-parameter fit to 25 points, and what the data can identify.

Case: J0 = 10, rho = 0.5, r0 = 1.5 (inflated radius A = 10 um, so R = 6.67 um and the indenter
a = 3.33 um), G = 0.05 N/m, 25 points evenly spaced to d/(2 r0) = 0.6, made by the core as exact
states (tol 1e-6) with seeded 1% multiplicative noise; volume-controlled and constant pressure.

    .venv/bin/python benchmarks/fit_speed.py                    # forward cost + both fits
    .venv/bin/python benchmarks/fit_speed.py --identifiability  # Fisher-information table
    .venv/bin/python benchmarks/fit_speed.py --coverage 20      # 20 seeds: do the 95% CIs cover?

Writes ``benchmarks/out/fit/`` (CSV per study).  A script, not a timed test: the machine is
shared, so it prints the load average and both wall and CPU (process) time; the CPU time is
what an idle machine's wall time would be (the core is single-threaded).
"""

from __future__ import annotations

import argparse
import csv
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
TRUTH = {"G": 0.05, "J0": 10.0, "r0": 1.5}
RHO, A_UM, D_MAX = 0.5, 10.0, 0.6


def _load() -> str:
    try:
        return "load average %.2f %.2f %.2f" % os.getloadavg()
    except OSError:
        return "load average unknown"


def make_data(pressure: str, n: int, seed: int, noise: float = 0.01, top: float = D_MAX):
    from membrane_cli import fitting

    d_bar = np.linspace(top / n, top, n)
    F_bar = fitting.synthetic_curve(d_bar, J0=TRUTH["J0"], r0=TRUTH["r0"], rho=RHO,
                                    pressure=pressure, tol=1e-6)
    F_nN = TRUTH["G"] * A_UM * 1e-6 * F_bar * 1e9
    F_nN = F_nN * (1 + noise * np.random.default_rng(seed).standard_normal(n))
    a_um = RHO * A_UM / TRUTH["r0"]
    return fitting.prepare_data(2 * A_UM * d_bar, F_nN, length_unit="um", force_unit="nN",
                                indenter_radius=a_um, inflated_radius=A_UM), d_bar


def forward_cost(pressure: str, repeat: int = 3) -> dict:
    from membrane_cli import fitting

    d_bar = np.linspace(D_MAX / 25, D_MAX, 25)
    out = {}
    for tol in (fitting.GRID_TOL, fitting.DEFAULT_TOL, 1e-5):
        walls, cpus = [], []
        for _ in range(repeat):
            m = fitting.ForwardModel(d_bar, RHO / TRUTH["r0"], pressure=pressure, tol=tol)
            t, c = time.perf_counter(), time.process_time()
            m(TRUTH["J0"], TRUTH["r0"])
            walls.append(time.perf_counter() - t)
            cpus.append(time.process_time() - c)
        out[tol] = (statistics.median(walls), statistics.median(cpus))
    return out


def one_fit(pressure: str, n: int = 25, seed: int = 0, **kw):
    from membrane_cli import fitting

    data, _ = make_data(pressure, n, seed)
    t, c = time.perf_counter(), time.process_time()
    res = fitting.fit(data, pressure=pressure, **kw)
    return res, time.perf_counter() - t, time.process_time() - c


def speed(out: Path) -> None:
    rows = []
    for pressure in ("volume", "constant"):
        cost = forward_cost(pressure)
        for tol, (w, c) in cost.items():
            print(f"[{pressure}] one forward evaluation (path to d/(2 r0) = {D_MAX}, 25 points) "
                  f"at tol {tol:g}: wall {w:.2f} s, cpu {c:.2f} s", flush=True)
        res, wall, cpu = one_fit(pressure)
        errs = {k: res.value(k) / v - 1 for k, v in TRUTH.items()}
        cover = {k: res.ci95(k)[0] <= v <= res.ci95(k)[1] for k, v in TRUTH.items()}
        t = res.timings
        print(f"[{pressure}] 3-parameter fit to 25 points, 1% noise: wall {wall:.1f} s, cpu "
              f"{cpu:.1f} s; {t['n_paths']} paths ({t['n_paths_start']} for the start, "
              f"nfev {res.optimizer['nfev']}, njev {res.optimizer['njev']}, 1 to the failure); "
              f"start {t['start_s']:.1f} s, optimize {t['optimize_s']:.1f} s, predict "
              f"{t['predict_s']:.1f} s", flush=True)
        for k in TRUTH:
            lo, hi = res.ci95(k)
            print(f"    {k:3s} {res.value(k):.6g} (truth {TRUTH[k]:g}, error {errs[k]:+.2%}), "
                  f"95% CI [{lo:.4g}, {hi:.4g}] covers: {cover[k]}")
        for w in res.warnings:
            print(f"    warning: {w}")
        rows.append({"pressure": pressure, "wall_s": wall, "cpu_s": cpu, "n_paths": t["n_paths"],
                     "forward_wall_s": cost[res.optimizer["tol"]][0],
                     "forward_cpu_s": cost[res.optimizer["tol"]][1],
                     **{f"err_{k}": e for k, e in errs.items()},
                     **{f"covers_{k}": v for k, v in cover.items()}})
    _write(out / "fit_speed.csv", rows)


def identifiability(out: Path) -> None:
    """95% half-widths (relative) of the parameters at 1% noise and 25 points from the Jacobian
    at the truth (Fisher information): all free, J0 fixed, r0 fixed."""
    from membrane_cli import fitting
    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import make_material

    cases = [(10, 1.5, 0.5), (10, 1.3, 0.3), (15, 1.5, 0.5), (5, 1.5, 0.5), (2, 1.15, 0.3),
             (1.3, 1.02, 0.2)]
    rows = []
    for pressure in ("volume", "constant"):
        for J0, r0, rho in cases:
            full = run_indentation(make_material("varga", J0), r0=r0, rho=rho, pressure=pressure,
                                   tol=1e-4, dense=False, path_tol=1e-2)
            top = 0.9 * full.stop.d_bar
            d_bar = np.linspace(top / 25, top, 25)
            m = fitting.ForwardModel(d_bar, rho / r0, pressure=pressure)
            b = m(J0, r0).F_bar
            z = [np.log(J0 - 1), np.log(r0 - 1)]
            cols = [np.ones_like(b)]
            for k in range(2):
                zz = list(z)
                zz[k] += 1e-3
                cols.append((m(1 + np.exp(zz[0]), 1 + np.exp(zz[1])).F_bar / b - 1) / 1e-3)
            J = np.array(cols).T
            var = 1e-4  # (1% noise)^2

            def hw(idx):
                cov = np.linalg.pinv(J[:, idx].T @ J[:, idx]) * var
                sd = np.sqrt(np.diag(cov))
                scale = {0: 1.0, 1: (J0 - 1) / J0, 2: (r0 - 1) / r0}
                return {i: 1.96 * sd[j] * scale[i] for j, i in enumerate(idx)}, cov, sd

            a, cov, sd = hw([0, 1, 2])
            C = cov / np.outer(sd, sd)
            f, _, _ = hw([0, 2])
            g, _, _ = hw([0, 1])
            row = {"pressure": pressure, "J0": J0, "r0": r0, "rho": rho,
                   "stop": full.stop.reason, "d_bar_max": top,
                   "G_all": a[0], "J0_all": a[1], "r0_all": a[2], "corr_G_J0": C[0, 1],
                   "corr_G_r0": C[0, 2], "corr_J0_r0": C[1, 2], "G_J0_fixed": f[0],
                   "r0_J0_fixed": f[2], "G_r0_fixed": g[0], "J0_r0_fixed": g[1]}
            rows.append(row)
            print(f"[{pressure}] J0 {J0:g} r0 {r0:g} rho {rho:g} (to {top:.3f}, 0.9 of "
                  f"{full.stop.reason}): 95% half-width G {a[0]:.1%} J0 {a[1]:.1%} r0 "
                  f"{a[2]:.2%}, corr(G, J0) {C[0, 1]:.4f}; J0 fixed: G {f[0]:.1%}; r0 fixed: "
                  f"G {g[0]:.1%}", flush=True)
    _write(out / "fit_identifiability.csv", rows)


def coverage(out: Path, n_seeds: int, pressure: str) -> None:
    rows = []
    for seed in range(n_seeds):
        res, wall, cpu = one_fit(pressure, seed=seed, predict=False)
        row = {"seed": seed, "wall_s": wall, "cpu_s": cpu}
        for k, v in TRUTH.items():
            lo, hi = res.ci95(k)
            row[f"{k}"] = res.value(k)
            row[f"covers_{k}"] = lo <= v <= hi
        rows.append(row)
        print(f"seed {seed}: " + ", ".join(f"{k} {row[k]:.4g} {'in' if row['covers_' + k] else 'OUT'}"
                                           for k in TRUTH) + f" ({cpu:.0f} s cpu)", flush=True)
    for k in TRUTH:
        frac = sum(r[f"covers_{k}"] for r in rows) / len(rows)
        print(f"{k}: the 95% CI covers the truth in {frac:.0%} of {len(rows)} fits")
    _write(out / f"fit_coverage_{pressure}.csv", rows)


def _write(path: Path, rows: list[dict]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print(f"wrote {path}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--identifiability", action="store_true")
    ap.add_argument("--coverage", type=int, default=0, metavar="N")
    ap.add_argument("--pressure", default="volume", help="for --coverage [volume]")
    ap.add_argument("--out", default=str(HERE / "out" / "fit"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    print(_load(), f"python {sys.version.split()[0]}", flush=True)
    if args.identifiability:
        identifiability(out)
    elif args.coverage:
        coverage(out, args.coverage, args.pressure)
    else:
        speed(out)
    print(_load())
    return 0


if __name__ == "__main__":
    sys.exit(main())
