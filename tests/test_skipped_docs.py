"""The command line's scipy and matplotlib imports without the docstrings they write
(membrane_cli/skipped_docs.py, issue 12): scipy's array-API notes and matplotlib's property
tables are gone, nothing else is, and a scipy whose decorator was not read keeps its notes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: run in a fresh interpreter: scipy is imported once per process
PROBE = r"""
import json, sys
from membrane_cli import skipped_docs
if sys.argv[1] != "plain":
    if sys.argv[1] == "unverified":
        skipped_docs.VERIFIED = set()
    skipped_docs.install()
import numpy as np
from scipy.integrate import solve_bvp
import scipy.special
import scipy._lib._array_api as xp

table = xp.xp_capabilities_table
noted = [f for f in table if "Array API Standard Support" in (getattr(f, "__doc__", None) or "")]
# y'' = -y on (0, pi/2), y(0) = 0, y(pi/2) = 1: y = sin x
x = np.linspace(0.0, np.pi / 2, 11)
res = solve_bvp(lambda x, y: np.vstack([y[1], -y[0]]), lambda a, b: np.array([a[0], b[0] - 1.0]),
                x, np.zeros((2, x.size)), tol=1e-8)
print(json.dumps({"version": __import__("scipy").__version__, "swapped": xp.FunctionDoc is skipped_docs._AsWritten,
                  "table": len(table), "noted": len(noted), "y": res.sol(x)[0].tolist(),
                  "doc_gamma": (scipy.special.gamma.__doc__ or "")[:300]}))
"""


def _probe(mode: str) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def plain():
    # scipy before 1.14 has no array-API capabilities table (1.11: not the module either), and
    # the hook then has nothing to skip
    xp = pytest.importorskip("scipy._lib._array_api")
    if not hasattr(xp, "xp_capabilities_table"):
        pytest.skip("this scipy writes no array-API docstring notes")
    return _probe("plain")


def test_the_notes_are_skipped_and_nothing_else_changes(plain):
    from membrane_cli import skipped_docs

    major, minor = (int(p) for p in plain["version"].split(".")[:2])
    if (major, minor) not in skipped_docs.VERIFIED:
        pytest.skip(f"scipy {plain['version']} is not one whose decorator was read")
    hooked = _probe("hooked")
    assert plain["noted"] > 100  # scipy writes its notes without the hook
    assert hooked["swapped"] and hooked["noted"] == 0
    assert hooked["table"] == plain["table"]  # the capabilities scipy's tests read are all there
    assert hooked["y"] == plain["y"]  # the same solve, bit for bit
    # a docstring is scipy's as written (the rewrite also respelled its signature line)
    assert "The gamma function is defined as" in hooked["doc_gamma"]


def test_an_unread_scipy_version_keeps_its_notes(plain):
    unverified = _probe("unverified")
    assert not unverified["swapped"]
    assert unverified["noted"] == plain["noted"]


def test_the_cli_installs_it_and_help_imports_no_scipy():
    code = ("import sys; from membrane_cli import cli; sys.argv = ['membrane', '--help']\n"
            "try:\n    cli.main()\nexcept SystemExit:\n    pass\n"
            "from membrane_cli import skipped_docs\n"
            "print(any(isinstance(f, skipped_docs._Hook) for f in sys.meta_path), 'scipy' in sys.modules,\n"
            "      'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "True False False"


#: matplotlib in a fresh interpreter, with or without the hook: the docstrings, the signatures
#: and a drawing
MPL_PROBE = r"""
import hashlib, inspect, json, sys
from membrane_cli import skipped_docs
if sys.argv[1] == "hooked":
    skipped_docs.install()
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.artist import Artist
from matplotlib.lines import Line2D
from matplotlib.text import Text

fig, ax = plt.subplots(figsize=(3, 2), dpi=80)
ax.plot([0, 1, 2], [0, 1, 4], lw=2, marker="o", label="$d/(2r_0)$")
ax.set(xlabel="x", title="t")  # set() with keywords, as the figure code calls it
ax.legend()
fig.canvas.draw()
print(json.dumps({
    "line_doc": Line2D.set.__doc__, "artist_doc": Artist.set.__doc__, "plot_doc": ax.plot.__doc__,
    "signatures": [str(inspect.signature(c.set)) for c in (Line2D, Text, type(ax))],
    "pixels": hashlib.sha256(bytes(fig.canvas.buffer_rgba())).hexdigest()}))
"""


def _mpl(mode: str) -> dict:
    out = subprocess.run([sys.executable, "-c", MPL_PROBE, mode], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


def test_matplotlibs_property_tables_are_skipped_and_nothing_else_changes():
    from membrane_cli import skipped_docs

    plain, hooked = _mpl("plain"), _mpl("hooked")
    assert "drawstyle" in plain["line_doc"] and skipped_docs.NO_TABLE not in plain["line_doc"]
    assert skipped_docs.NO_TABLE in hooked["line_doc"] and "drawstyle" not in hooked["line_doc"]
    assert hooked["artist_doc"] == plain["artist_doc"]  # written before the swap: its table stays
    assert hooked["signatures"] == plain["signatures"]  # set() takes the same keywords
    assert hooked["pixels"] == plain["pixels"]  # and draws the same
    assert "Plot y versus x" in hooked["plot_doc"]  # the rest of the documentation is there
