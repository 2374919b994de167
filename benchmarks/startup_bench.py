"""Whole-process time of the everyday commands beside the import floor (issue 12).

    python benchmarks/startup_bench.py [--runs 5] [--tree DIR ...] [--out benchmarks/out/startup]

Prints the median of 5 runs of each command and its ratio to the floor
(``python -c "from scipy.integrate import solve_bvp"``, measured in the same rounds), then the
breakdown of the default ``membrane indent --J0 15 --rho 0.5``; writes CSV.  How it measures:
:mod:`membrane_cli.devtools.startup`.
"""

from __future__ import annotations

import sys
from pathlib import Path

# run from a checkout without installing: the package is the folder next to this one
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from membrane_cli.devtools.startup import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
