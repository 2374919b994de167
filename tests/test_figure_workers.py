"""Figures drawn by worker processes are the figures one process draws (issue 12); a figure that
fails in the workers fails the run as before (tests/test_faults.py, figures/ in the way)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from conftest import run_folders
from membrane_cli.figures import workers
from membrane_cli.specs import IndentSpec


def _pixels(path):
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGBA"))


@pytest.fixture
def indent_run(fake_core, invoke, tmp_path):
    """A run folder of `membrane indent` (fake core), figures drawn by the workers."""
    r = invoke("indent", "--profiles-at", "0.1", "--out", tmp_path / "runs")
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path / "runs")
    return run


def test_workers_draw_the_pixels_of_one_process(indent_run, tmp_path):
    """Every file the workers wrote has the pixels the same figure code draws in one process."""
    drawn = sorted((indent_run / "figures").iterdir())
    assert len(drawn) == 12  # Figs. 4.2-4.12 and the shapes at the profile
    alone = tmp_path / "alone"
    shutil.copytree(indent_run, alone)
    shutil.rmtree(alone / "figures")
    (alone / "figures").mkdir()
    written = workers.draw_here("indent", alone, IndentSpec(profiles_at=(0.1,)), ["J15_rho0.5_r1.5"])
    assert sorted(p.name for p in written) == [p.name for p in drawn]
    for p in drawn:
        assert np.array_equal(_pixels(p), _pixels(alone / "figures" / p.name)), p.name


def _dies(conn, kind):
    conn.close()  # a worker that dies before it replies


def test_a_worker_that_fails_leaves_the_figures_to_this_process(fake_core, invoke, tmp_path, monkeypatch):
    """A worker that dies before replying: the figures are drawn here, the run completes."""
    monkeypatch.setattr(workers, "_serve", _dies)
    r = invoke("indent", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    assert len(list((run / "figures").glob("*.png"))) == 11
    assert "drawing the figures here" in (run / "run.log").read_text()


def _failing_share(*args):
    import os

    pid = os.fork()
    if pid == 0:
        os._exit(1)  # a forked share that fails before writing its figures
    return pid


def test_a_forked_share_that_fails_leaves_the_figures_to_this_process(fake_core, invoke, tmp_path, monkeypatch):
    """The worker forks itself for the other share; when that fork fails the worker reports an
    error and every figure is drawn here."""
    if not hasattr(__import__("os"), "fork"):
        pytest.skip("no fork here: one spawned worker per share")
    monkeypatch.setattr(workers, "_fork_share", _failing_share)
    r = invoke("indent", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    assert len(list((run / "figures").glob("*.png"))) == 11
    assert "forked figure processes failed" in (run / "run.log").read_text()
