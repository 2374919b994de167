"""scipy imported without its array-API docstring notes, in the command line's process only
(issue 12).

scipy 1.16 and 1.17 add an "Array API Standard Support" note to the docstring of a few hundred
functions while they are imported (``scipy._lib._array_api.xp_capabilities``): each docstring
is parsed by ``FunctionDoc`` and written out again.  That is 0.09 s of the 0.45-0.5 s that
``from scipy.integrate import solve_bvp`` takes on this machine (median of 4: 0.47 -> 0.38 s),
for text that a command never reads.

:func:`install` (called by ``membrane_cli.cli.main``, never by the library: a notebook's scipy
keeps its notes) puts an import hook in front of ``sys.meta_path`` that does nothing until
``scipy._lib._array_api`` is imported, wherever from; once that module has run its own code,
the hook swaps the module's ``FunctionDoc`` for :class:`_AsWritten`, which hands the
decorator each docstring as written (scipy's rewrite adds the note and respells a ufunc's
signature line).  Nothing else changes: the functions, and the capabilities table scipy's own
tests read, are scipy's.  A command that never imports scipy (``--help``,
``penetration-energy``) pays nothing for the hook, since it imports nothing itself.

Only for the scipy versions whose decorator was read (``VERIFIED``, where it calls
``FunctionDoc(f)``, appends to ``doc['Notes']`` and splits ``str(doc)`` after its first
line); any other version gets its notes as usual.  ``tests/test_scipy_docs.py`` checks both.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys

#: the module whose docstring notes are skipped
TARGET = "scipy._lib._array_api"
#: scipy versions (major, minor) whose xp_capabilities decorator uses FunctionDoc as above
VERIFIED = {(1, 16), (1, 17)}


class _AsWritten:
    """What ``xp_capabilities`` needs of a FunctionDoc, without parsing: ``doc['Notes']`` to
    append to (dropped), and ``str(doc)`` as a signature line and the docstring as written."""

    def __init__(self, f, *args, **kwargs):
        self._doc = getattr(f, "__doc__", None) or ""
        self._sections: dict[str, list] = {}

    def __getitem__(self, key):
        return self._sections.setdefault(key, [])

    def __setitem__(self, key, value):
        self._sections[key] = value

    def __str__(self):
        return "\n" + self._doc


def _verified() -> bool:
    version = getattr(sys.modules.get("scipy"), "__version__", "")
    try:
        major, minor = (int(p) for p in version.split(".")[:2])
    except ValueError:
        return False
    return (major, minor) in VERIFIED


class _Patching(importlib.abc.Loader):
    """The target's own loader, then the swap."""

    def __init__(self, loader):
        self.loader = loader

    def __getattr__(self, name):  # get_source, get_resource_reader, ...: the loader's own
        return getattr(self.loader, name)

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module):
        # the swap before the module's code runs would be undone by its own import of
        # FunctionDoc; the decorator looks the name up when it is applied, which is later
        # (by the modules that import this one), so swapping right after is in time
        self.loader.exec_module(module)
        if _verified() and getattr(module, "FunctionDoc", None) is not None:
            module.FunctionDoc = _AsWritten


class _Hook(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name != TARGET:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        spec.loader = _Patching(spec.loader)
        return spec


def install() -> None:
    """Skip scipy's array-API docstring notes in this process (before scipy is imported; a
    scipy already imported keeps them)."""
    if TARGET in sys.modules or any(isinstance(f, _Hook) for f in sys.meta_path):
        return
    sys.meta_path.insert(0, _Hook())
