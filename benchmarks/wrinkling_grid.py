"""Thesis failure-map grid cases that stop at wrinkling, and where they end past it.

Scans the grid of the thesis's failure maps (J0 in {2, 5, 10, 15}, rho in {0.01, 0.1, 0.2, 0.5, 1}
within rho <= min(J0 - 1, 1), r0 = 1.05, 1.10, ... below the printed critical inflation: the
failure-map command's default grid) with the failure-map path method (tol 1e-6, path_tol 1e-2,
events only) and ``wrinkling="stop"``; every case that stops at ``wrinkling`` is run again with
``wrinkling="relax"`` and must end in a named stop other than wrinkling or a solver failure.

    .venv/bin/python benchmarks/wrinkling_grid.py            # the whole grid (~5 min, one core)
    .venv/bin/python benchmarks/wrinkling_grid.py --r0-max 1.15

Prints one line per wrinkling case and exits 1 if any relaxed run fails the rule.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from membrane_cli.core.continuation import run_indentation  # noqa: E402
from membrane_cli.core.materials import Varga  # noqa: E402
from membrane_cli.core.penetration import in_domain  # noqa: E402
from membrane_cli.specs.models import auto_r0  # noqa: E402

J0_VALUES = (2.0, 5.0, 10.0, 15.0)
RHO_VALUES = (0.01, 0.1, 0.2, 0.5, 1.0)
PATH = dict(tol=1e-6, path_tol=1e-2, dense=False, pressure="volume")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--r0-max", type=float, default=None, help="skip cases with larger r0")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", RuntimeWarning)
    n_cases, found, bad = 0, [], []
    t0 = time.perf_counter()
    for J0 in J0_VALUES:
        for rho in RHO_VALUES:
            if not in_domain(rho, J0):
                continue
            for r0 in auto_r0(J0, rho, 0.05):
                if args.r0_max is not None and r0 > args.r0_max + 1e-12:
                    continue
                n_cases += 1
                stop = run_indentation(Varga(J0), r0=r0, rho=rho, wrinkling="stop", **PATH).stop
                if stop.reason != "wrinkling":
                    continue
                t = time.perf_counter()
                res = run_indentation(Varga(J0), r0=r0, rho=rho, wrinkling="relax", **PATH)
                ok = res.stop.reason not in ("wrinkling", "solver_failure")
                found.append((J0, rho, r0))
                if not ok:
                    bad.append((J0, rho, r0))
                print(f"J0 {J0:g} rho {rho:g} r0 {r0:g}: wrinkling at d/(2 r0) = {stop.d_bar:.7f}"
                      f" -> {res.stop.reason} at {res.stop.d_bar:.7f}"
                      f" ({time.perf_counter() - t:.1f} s){'' if ok else '  FAILS: ' + res.stop.message}",
                      flush=True)
    print(f"{n_cases} grid cases, {len(found)} stop at wrinkling with wrinkling='stop', "
          f"{len(found) - len(bad)} of them reach a named stop past it "
          f"({time.perf_counter() - t0:.0f} s)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
