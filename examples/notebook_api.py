"""The Python API as a notebook uses it: one case, its failure, its path, shapes and figures.

Run it as a script (``python examples/notebook_api.py [OUT_DIR]``) or paste the cells into a
notebook; the test suite runs it (tests/test_examples.py).  Quantities are nondimensional: R = 1,
G = 1; ``rho`` is rho/R, ``r0`` is r0/R, ``d_bar`` is d/(2 r0).
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed; in a notebook leave this out
import matplotlib.pyplot as plt

from membrane_cli import api

out = Path(sys.argv[1] if len(sys.argv) > 1 else "examples/out")
out.mkdir(parents=True, exist_ok=True)

# %% One case: the thesis's main case, indented to d/(2 r0) = 0.3 (a loose tolerance: quick)
(res,) = api.indent(J0=15, rho=0.5, r0=1.5, until=0.3, tol=1e-5)
print(res)  # a short repr: the stop and the governing failure under each E_p formula
print(res.failure_text())
print(res.failure["corrected"], res.failure["thesis"])

# %% The path as a DataFrame: the columns of tables/<case>.csv
df = res.to_frame()
print(df[["d_bar", "F_bar", "lambda_0_bar", "E_over_Ep", "J_max_over_J0"]].tail(3).to_string(index=False))

# %% Profiles: at a displacement the path passed (solved on demand), and at the stop
prof = res.profile(0.15)
print(f"profile at d/(2 r0) = {prof.attrs['d_bar']}: {len(prof)} points, max J = {prof['J'].max():.4f}")
stop = res.profile_at_stop()
print(f"at the stop: max J/J0 = {stop['J'].max() / 15:.4f}")

# %% The CLI's figures, into your own Axes
fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4))
res.plot("F_bar", ax=ax1)
res.plot_shape(ax=ax2)  # the deformed membrane at the stop, to scale
fig.savefig(out / "notebook_api.png", dpi=100, bbox_inches="tight")
print(f"figure: {out / 'notebook_api.png'}")

# %% The closed forms as DataFrames
crit = api.critical_inflation(J0="2:3:0.5", formula="thesis")
print(crit[["J0", "r0_crit", "mode"]].to_string(index=False))
print("mode changes at J0 =", crit.attrs["crossover_J0"])
