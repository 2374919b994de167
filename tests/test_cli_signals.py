"""Real signals to a real `membrane` process (slow fake core): Ctrl-C and SIGTERM end INTERRUPTED."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

SCRIPT = """
import sys, time
sys.path.insert(0, {tests!r})
from conftest import FakeCore
import membrane_cli.api as api
fake = FakeCore()
fake.n_rows = 200
fake.sabotage = lambda n: time.sleep(0.05)
api._run_indentation = fake
sys.argv = ["membrane", "indent", "--out", {out!r}, "--no-figures", "--json"]
from membrane_cli.cli import main
main()
"""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_mid_run_leaves_interrupted_manifest_and_partial_table(tmp_path, sig):
    """A signal mid-case: exit 130, manifest INTERRUPTED, the streamed CSV readable, JSON still printed."""
    out = tmp_path / "runs"
    code = SCRIPT.format(tests=str(Path(__file__).parent), out=str(out))
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 30
    table = None
    while time.time() < deadline:  # wait until a few rows are on disk
        tables = list(out.glob("*/tables/J*.csv"))  # the case table (summary.csv gets a row per finished case)
        if tables and len(tables[0].read_text().splitlines()) >= 4:
            table = tables[0]
            break
        time.sleep(0.05)
    assert table is not None, "the run never started writing"
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=30)
    assert p.returncode == 130, stderr
    assert json.loads(stdout)["status"] == "INTERRUPTED" and "Traceback" not in stderr
    assert "run it again with: membrane run " in stderr  # the message says how to repeat it
    manifest = json.loads((table.parent.parent / "manifest.json").read_text())
    assert manifest["status"] == "INTERRUPTED" and manifest["cases"][0]["partial"] is True
    df = pd.read_csv(table)
    assert 3 <= len(df) < 200 and df["d_bar"].notna().all()
