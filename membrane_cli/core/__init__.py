"""The numerical core: equations, solver, continuation and energies (numpy and scipy only).

Nothing in this sub-package imports typer, rich, pandas, matplotlib or file code; a test checks it.
"""
