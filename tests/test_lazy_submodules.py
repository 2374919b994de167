"""membrane_cli/lazy_submodules.py: numpy's f2py, testing and ma load on first use in the command
line's processes; each check runs in a fresh interpreter (this one has them imported)."""

from __future__ import annotations

import json
import subprocess
import sys

from membrane_cli.lazy_submodules import LAZY


def _run(code: str) -> dict:
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout.strip().splitlines()[-1])


STATE = """
import importlib.util, json, sys
def state(names):
    return {n: ("absent" if n not in sys.modules else
                "lazy" if type(sys.modules[n]) is importlib.util._LazyModule else "executed")
            for n in names}
"""


def _sweeps() -> bool:
    """Whether this scipy copies numpy's namespace (scipy >= 1.15's array_api_compat) and this
    numpy loads its submodules on attribute access (numpy >= 2): where the hook saves work."""
    import importlib.util

    import numpy

    return (int(numpy.__version__.split(".")[0]) >= 2
            and importlib.util.find_spec("scipy._lib.array_api_compat.numpy") is not None)


def test_a_run_of_the_command_line_executes_none_of_them(tmp_path):
    """``membrane indent --no-figures`` (scipy 1.17 clones numpy's namespace while it imports)
    leaves each of them unexecuted.  Under older versions, whose scipy uses numpy.testing as it
    is imported (scipy 1.11), the run only has to work."""
    ran = _run(STATE + f"""
sys.argv = ["membrane", "indent", "--no-figures", "--quiet", "--out", {str(tmp_path)!r}]
from membrane_cli.cli import main
try:
    main()
except SystemExit as exc:
    assert not exc.code, exc.code
print(json.dumps(state({LAZY!r})))
""")
    if _sweeps():
        assert set(ran.values()) <= {"absent", "lazy"}, ran


def test_they_work_when_used():
    """A lazy module runs in full at its first attribute read, by attribute or import statement."""
    got = _run(STATE + f"""
from membrane_cli import lazy_submodules
lazy_submodules.install()
import numpy
from scipy.integrate import solve_bvp
before = state({LAZY!r})
numpy.testing.assert_allclose(1.0, 1.0 + 1e-12)
import numpy.ma as ma
total = int(ma.masked_array([1, 2, 3], mask=[0, 1, 0]).sum())
import numpy.f2py
has_main = callable(numpy.f2py.run_main)
print(json.dumps(dict(before=before, after=state({LAZY!r}), total=total, has_main=has_main)))
""")
    assert got["total"] == 4 and got["has_main"]
    assert set(got["after"].values()) == {"executed"}
    if _sweeps():
        assert set(got["before"].values()) <= {"absent", "lazy"}, got["before"]


def test_only_the_command_line_installs_the_hook_and_once():
    """The library (a notebook's import of membrane_cli) leaves numpy's modules alone; install()
    twice is one hook."""
    got = _run("""
import json, sys
import membrane_cli.api
from membrane_cli.core import continuation
from membrane_cli import lazy_submodules
library = sum(isinstance(f, lazy_submodules._Hook) for f in sys.meta_path)
lazy_submodules.install(); lazy_submodules.install()
print(json.dumps(dict(library=library, cli=sum(isinstance(f, lazy_submodules._Hook) for f in sys.meta_path))))
""")
    assert got == {"library": 0, "cli": 1}
