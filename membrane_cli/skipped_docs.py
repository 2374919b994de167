"""scipy and matplotlib imported without docstring work nobody reads, in the command line's
processes only (issue 12).

Two libraries write documentation while they are imported:

- **scipy 1.16 and 1.17** add an "Array API Standard Support" note to the docstring of a few
  hundred functions (``scipy._lib._array_api.xp_capabilities``): each docstring is parsed by
  ``FunctionDoc`` and written out again.  That is 0.09 s of the 0.45-0.5 s that ``from
  scipy.integrate import solve_bvp`` takes on this machine (median of 4: 0.47 -> 0.38 s).
- **matplotlib** writes the docstring of every Artist subclass's ``set()`` as it is defined
  (``Artist.__init_subclass__``): a table of every property with its accepted values, read out
  of each setter's docstring (``matplotlib.artist.kwdoc``, 106 classes), and the same tables
  for the ``%(Line2D:kwdoc)s`` substitutions of other docstrings.  That is a quarter of
  ``import matplotlib.pyplot``: 0.53 -> 0.39 s (median of 6, numpy already imported), which
  ``critical-inflation``'s figure worker and ``penetration-energy`` wait for.

:func:`install` (called by ``membrane_cli.cli.main``, never by the library: a notebook's
scipy and matplotlib keep their documentation) puts an import hook in front of
``sys.meta_path`` that does nothing until one of the two modules is imported, wherever from;
once that module has run its own code, the hook swaps one of its functions:

- scipy's ``FunctionDoc`` for :class:`_AsWritten`, which hands the decorator each docstring as
  written (scipy's rewrite adds the note and respells a ufunc's signature line).  The
  functions, and the capabilities table scipy's own tests read, are scipy's.  Only for the
  scipy versions whose decorator was read (``VERIFIED``, where it calls ``FunctionDoc(f)``,
  appends to ``doc['Notes']`` and splits ``str(doc)`` after its first line); any other
  version gets its notes as usual.
- matplotlib's ``kwdoc`` for :func:`_no_property_table`, so that a ``set()`` docstring says
  where its table went.  ``kwdoc`` is called only to write docstrings (matplotlib 3.7 and
  3.11 alike); ``set()`` itself, its signature, ``setp`` and the property inspector are
  matplotlib's.  Artist's own ``set()``, written while ``matplotlib.artist`` runs, keeps its
  table.

A command that never imports either (``--help``) pays nothing for the hook.
``tests/test_skipped_docs.py`` checks each swap, that nothing else changes, and the versions
left alone.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import sys

#: scipy versions (major, minor) whose xp_capabilities decorator uses FunctionDoc as above
VERIFIED = {(1, 16), (1, 17)}
#: what a matplotlib ``set()`` docstring says instead of its property table
NO_TABLE = ("Properties: not listed in this process (membrane's command line skips the table); "
            "see matplotlib's documentation or `matplotlib.artist.ArtistInspector`.")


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


def _no_property_table(artist) -> str:
    return NO_TABLE


def _verified() -> bool:
    version = getattr(sys.modules.get("scipy"), "__version__", "")
    try:
        major, minor = (int(p) for p in version.split(".")[:2])
    except ValueError:
        return False
    return (major, minor) in VERIFIED


def _skip_scipy_notes(module) -> None:
    if _verified() and getattr(module, "FunctionDoc", None) is not None:
        module.FunctionDoc = _AsWritten


def _skip_property_tables(module) -> None:
    if callable(getattr(module, "kwdoc", None)):
        module.kwdoc = _no_property_table


#: the modules whose docstring work is skipped -> the swap made right after each has run
TARGETS = {"scipy._lib._array_api": _skip_scipy_notes, "matplotlib.artist": _skip_property_tables}


class _Patching(importlib.abc.Loader):
    """The target's own loader, then the swap."""

    def __init__(self, loader, swap):
        self.loader, self.swap = loader, swap

    def __getattr__(self, name):  # get_source, get_resource_reader, ...: the loader's own
        return getattr(self.loader, name)

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module):
        # a swap before the module's code runs would be undone by its own definitions; both
        # names are looked up when they are called, which is later (scipy's decorator when
        # the modules that import it apply it, kwdoc when the Artist subclasses of the other
        # matplotlib modules are defined), so swapping right after is in time
        self.loader.exec_module(module)
        self.swap(module)


class _Hook(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        swap = TARGETS.get(name)
        if swap is None:
            return None
        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        spec.loader = _Patching(spec.loader, swap)
        return spec


def install() -> None:
    """Skip the docstring work of :data:`TARGETS` in this process (before they are imported;
    a module already imported keeps its documentation)."""
    if any(isinstance(f, _Hook) for f in sys.meta_path):
        return
    sys.meta_path.insert(0, _Hook())
