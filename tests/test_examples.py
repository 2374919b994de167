"""The examples under examples/ run as they are (a reader copies them into a notebook)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_notebook_api_example_runs(tmp_path):
    """examples/notebook_api.py runs to its end and writes its figure."""
    r = subprocess.run([sys.executable, str(EXAMPLES / "notebook_api.py"), str(tmp_path)], capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "IndentResult(J15_rho0.5_r1.5" in r.stdout and "mode changes at J0" in r.stdout
    assert (tmp_path / "notebook_api.png").stat().st_size > 10_000
