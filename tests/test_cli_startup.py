"""Start-up: `membrane --help` and `--version` stay light (no scipy, pandas or matplotlib)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from membrane_cli import __version__

HEAVY = ("scipy", "matplotlib", "pandas")

PROBE = """
import sys
sys.argv = ["membrane", *{args!r}]
from membrane_cli.cli import main
try:
    main()
except SystemExit:
    pass
heavy = [m for m in {heavy!r} if m in sys.modules]
print("HEAVY:" + ",".join(heavy), file=sys.stderr)
"""


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["indent", "--help"], ["critical-inflation", "--help"]])
def test_help_and_version_do_not_import_heavy_modules(args):
    """--help and --version leave scipy, matplotlib and pandas unimported (fast start-up)."""
    r = subprocess.run([sys.executable, "-c", PROBE.format(args=args, heavy=HEAVY)], capture_output=True,
                       text=True, timeout=60)
    assert "HEAVY:\n" in r.stderr, r.stderr
    assert r.stdout


def test_version(invoke):
    """--version prints the package version."""
    r = invoke("--version")
    assert r.exit_code == 0 and r.stdout.strip() == f"membrane {__version__}"


def test_help_lists_every_command(invoke):
    """The top-level help names every command."""
    r = invoke("--help")
    assert r.exit_code == 0
    for cmd in ("indent", "penetration-energy", "critical-inflation", "run", "reproduce"):
        assert cmd in r.stdout


def test_indent_help_names_the_thesis_flags(invoke):
    """Flags are declared with the thesis's spelling (--J0, --rho, --r0)."""
    r = invoke("indent", "--help")
    for flag in ("--J0", "--rho", "--r0", "--until", "--stop-on-energy", "--energy-formula", "--profiles-at",
                 "--tol", "--method", "--out", "--no-figures", "--format", "--json", "--quiet", "--spec"):
        assert flag in r.stdout, flag


def test_core_imports_no_cli_or_plotting():
    """Importing the core leaves typer, rich, pandas and matplotlib out of sys.modules."""
    code = ("import sys, membrane_cli.core.results, membrane_cli.core.materials;"
            "print([m for m in ('typer', 'rich', 'pandas', 'matplotlib') if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.stdout.strip() == "[]", r.stdout + r.stderr
