"""numpy's test and Fortran-wrapping submodules loaded on first use, in the command line's
processes only (issue 12).

scipy 1.17 copies numpy's namespace into its array-API layer while ``scipy.special`` is
imported (``scipy._lib.array_api_compat``'s ``clone_module``: ``hasattr(numpy, name)`` for every
name of ``dir(numpy)``).  numpy loads its submodules on first attribute access, so that copy
executes every one of them, among them three that no run of ``membrane`` uses:

- ``numpy.f2py``, the Fortran wrapper generator (its ``crackfortran`` alone ~50 ms);
- ``numpy.testing``, with ``unittest``;
- ``numpy.ma``, masked arrays.

Measured on this machine in a ``membrane indent --no-figures`` process (``-X importtime``):
the three took 55 ms, now 0.3 ms; in 12 whole-process pairs against the code before, that run's
wall time 0.978 of it (1.16 s against 1.19 s) and its memory 97.4 -> 93.7 MiB.  (A probe of
``from scipy.integrate import solve_bvp`` alone, cold: 0.52-0.69 -> 0.44-0.47 s.)
``numpy.random`` and ``numpy.polynomial`` were tried too and are executed anyway (scipy uses
them as it is imported), so they are not listed.

:func:`install` (called by ``membrane_cli.cli.main``, never by the library: a notebook's numpy
is the user's) puts an import hook in front of ``sys.meta_path`` that gives those modules
``importlib.util.LazyLoader``: importing one creates the module object, and its code runs in
full at the first attribute read, wherever that happens (a module that is used is loaded then,
as it would have been).  A module already imported is left as it is.
``tests/test_lazy_submodules.py`` checks that they are not executed by a run and that they work
when used.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys

#: the submodules loaded on their first attribute read instead of when imported
LAZY = ("numpy.f2py", "numpy.testing", "numpy.ma")


class _Hook(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name not in LAZY:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec  # what the import system would have found; LazyLoader needs exec_module
        spec.loader = importlib.util.LazyLoader(spec.loader)
        return spec


def install() -> None:
    """Load :data:`LAZY` on first use in this process (those not imported yet)."""
    if any(isinstance(f, _Hook) for f in sys.meta_path):
        return
    sys.meta_path.insert(0, _Hook())
