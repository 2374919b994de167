"""A run imports what it uses and nothing else (issue 12): checked on sys.modules in a subprocess.

No test here times anything; the timings are benchmarks/startup_bench.py's.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: runs the CLI in this process, then prints which of the watched modules it imported
PROBE = """
import json, sys
sys.argv = ["membrane", *{args!r}]
from membrane_cli.cli import main
try:
    main()
except SystemExit as exc:
    code = exc.code
watched = ("matplotlib", "pandas", "rich", "scipy", "scipy.integrate", "scipy.optimize", "scipy.interpolate",
           "membrane_cli.figures", "multiprocessing")
print("MODULES:" + json.dumps([m for m in watched if m in sys.modules]), file=sys.stderr)
"""


def _imported(args, tmp_path) -> list[str]:
    r = subprocess.run([sys.executable, "-c", PROBE.format(args=[str(a) for a in args])],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    line = next((ln for ln in r.stderr.splitlines() if ln.startswith("MODULES:")), None)
    assert line is not None, r.stderr
    return json.loads(line[len("MODULES:"):])


def test_indent_without_figures_imports_no_matplotlib_pandas_or_rich(tmp_path):
    """`indent --no-figures --json --quiet` solves (scipy) but never imports matplotlib, pandas
    (tables are written with the csv module), rich (no progress bar or summary), the figure code,
    multiprocessing (no figure workers) or scipy.interpolate (the solution splines are
    bvp_swaps.CubicPieces)."""
    mods = _imported(["indent", "--until", "0.01", "--no-figures", "--json", "--quiet", "--out", tmp_path], tmp_path)
    assert "scipy.integrate" in mods
    assert not {"matplotlib", "pandas", "rich", "membrane_cli.figures", "multiprocessing",
                "scipy.interpolate"} & set(mods), mods


def test_indent_summary_imports_no_rich(tmp_path):
    """The summary of `indent --no-figures` on stdout (off a terminal: no progress bar) is plain
    text: rich is not imported for it."""
    mods = _imported(["indent", "--until", "0.01", "--no-figures", "--out", tmp_path], tmp_path)
    assert "rich" not in mods and "scipy.integrate" in mods, mods


def test_indent_with_figures_draws_them_in_workers(tmp_path):
    """With figures the workers import matplotlib; the solving process does not."""
    mods = _imported(["indent", "--until", "0.01", "--json", "--out", tmp_path], tmp_path)
    assert "matplotlib" not in mods and "pandas" not in mods, mods
    (run,) = tmp_path.glob("*-indent-*")
    assert len(list((run / "figures").glob("*.png"))) == 12  # Figs. 4.2-4.12 and the shape figure


@pytest.mark.parametrize("command", ["penetration-energy", "critical-inflation"])
@pytest.mark.parametrize("figures", [False, True])
def test_closed_forms_import_no_scipy_or_pandas(command, figures, tmp_path):
    """The closed forms need numpy only: no scipy (critical-inflation's roots are a port of brentq),
    no pandas (their figures read the tables into numpy columns), the figure code only for figures:
    penetration-energy draws its figure itself (matplotlib), critical-inflation in a worker forked when
    its job starts (multiprocessing; matplotlib only in the worker)."""
    mods = _imported([command, "--figures" if figures else "--no-figures", "--json", "--out", tmp_path], tmp_path)
    drawn = ["matplotlib", "membrane_cli.figures"] if command == "penetration-energy" else \
        ["membrane_cli.figures", "multiprocessing"]
    assert mods == (drawn if figures else []), mods
    if figures:
        (run,) = tmp_path.glob(f"*-{command}-*")
        assert len(list((run / "figures").glob("*.png"))) == (1 if command == "penetration-energy" else 2)


@pytest.mark.parametrize("command", ["penetration-energy", "critical-inflation"])
def test_closed_form_summaries_import_no_rich(command, tmp_path):
    """Their summaries on stdout are plain text: without --json nothing of rich is imported either."""
    mods = _imported([command, "--no-figures", "--out", tmp_path], tmp_path)
    assert mods == [], mods


VALIDATE = """
import sys
from membrane_cli.specs import SPECS, validate
spec = validate(SPECS[{command!r}], {{"command": {command!r}, "pressure": "constant"}}
                if {command!r} == "indent" else {{"command": {command!r}}})
spec.notes()
print(",".join(m for m in ("scipy", "scipy.integrate", "matplotlib", "pandas") if m in sys.modules))
"""


@pytest.mark.parametrize("command", ["indent", "penetration-energy", "critical-inflation", "failure-map"])
def test_spec_validation_does_not_import_the_solver(command):
    """Validating a spec (and its notes) never imports scipy's BVP solver; only the failure map's
    default r0 grid needs anything of scipy at all (its critical inflation)."""
    r = subprocess.run([sys.executable, "-c", VALIDATE.format(command=command)], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    mods = r.stdout.strip().split(",") if r.stdout.strip() else []
    assert "scipy.integrate" not in mods and "matplotlib" not in mods and "pandas" not in mods, mods
    if command != "failure-map":
        assert mods == [], mods
