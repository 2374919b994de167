"""Work-precision study of issue 6: the collocation core against the thesis's RK4 shooting.

    python benchmarks/work_precision.py [--quick] [--scenes a,b,b_shank,c,d] [--repeats N]
                                        [--out benchmarks/out/work_precision] [--profile]

The same function as ``membrane benchmark`` (:func:`membrane_cli.devtools.benchmark.run`); the
study itself, its scenes and how it measures are described in :mod:`membrane_cli.devtools.benchmark`.
"""

from __future__ import annotations

import sys
from pathlib import Path

# run from a checkout without installing: the package is the folder next to this one
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from membrane_cli.devtools.benchmark import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
