"""membrane: indentation and failure of a fluid-filled spherical elastic membrane.

Layers, from the edge inwards (README, "Layout"):

* ``cli`` (typer only) and ``api`` (the Python surface) take options and build specs
  (``specs``: validation at the edge);
* ``runner`` runs a command's job (``commands``) in a run folder (``rundir``) with its tables
  (``tables``), figures (``figures``) and, for the failure map, worker processes (``parallel``);
* ``core`` -- equations, solver, continuation and energies, numpy and scipy only, importing
  nothing outside ``core``; ``baselines`` -- the thesis's shooting method and the DOP853
  reference; ``devtools`` -- the benchmark and the stress matrix.

Importing this top-level package is cheap (no scipy), so ``membrane --help`` stays fast.
"""

__version__ = "0.1.0"
