"""membrane: indentation and failure of a fluid-filled spherical elastic membrane.

The package is split in two layers:

* :mod:`membrane_cli.core` -- equations, solver, continuation and energies. Pure numpy/scipy;
  it never imports typer, rich, pandas, matplotlib or file code.
* everything else (``specs``, ``cli``, ``rundir``, ``figures``) -- validation at the edge, run
  folders, tables and figures.

Importing this top-level package is cheap (no scipy), so ``membrane --help`` stays fast.
"""

__version__ = "0.1.0"
