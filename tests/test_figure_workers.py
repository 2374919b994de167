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


def _take_all(n_figures: int, share, costs) -> list[int]:
    """The figures this process takes of a sequence of n (as the figure code claims them),
    each taking ``costs[i]`` seconds to "draw"."""
    import time

    from membrane_cli.figures import style

    style.share(*share)
    mine = []
    try:
        for i in range(n_figures):
            if style.claim():
                mine.append(i)
                time.sleep(costs[i])
    finally:
        style.share(0, 1)
    return mine


def test_with_a_ticket_every_figure_is_drawn_once_by_whoever_is_free():
    """Processes sharing a Ticket take each figure exactly once, and one that drew a dear figure
    leaves the cheap ones after it to the other (static shares would split them by count)."""
    import json
    import os

    from membrane_cli.figures import style

    if not hasattr(os, "fork"):
        pytest.skip("no fork here: spawned workers use the static shares")
    costs = [0.3] + [0.01] * 19  # the first figure (a shape figure) costs as much as the rest
    ticket = style.Ticket()
    r, w = os.pipe()
    ready_r, ready_w = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            os.write(ready_w, b"1")
            os.write(w, json.dumps(_take_all(len(costs), (1, 2, ticket), costs)).encode())
        finally:
            os._exit(0)
    os.close(w)
    # both start together: a fork that started late on a loaded machine would find every figure
    # taken, which says nothing about the sharing
    assert os.read(ready_r, 1) == b"1"
    here = _take_all(len(costs), (0, 2, ticket), costs)
    os.waitpid(pid, 0)
    with os.fdopen(r) as f:
        there = json.loads(f.read())
    assert sorted(here + there) == list(range(len(costs)))  # each figure once
    dear = 0 if 0 in here else 1
    took = [here, there]
    assert len(took[dear]) <= 3 and len(took[1 - dear]) >= 17, took  # the other drew the rest


def test_without_a_ticket_the_shares_are_by_weight():
    """Spawned workers (no shared memory) each know their share from the weights alone: the
    two shares are disjoint, cover every figure and balance the weights."""
    from membrane_cli.figures import style

    def shares(k):
        style.share(k, 2)
        try:
            return [i for i, w in enumerate([2.5, 1, 1, 1, 1, 1]) if style.claim(w)]
        finally:
            style.share(0, 1)

    a, b = shares(0), shares(1)
    assert sorted(a + b) == list(range(6)) and not set(a) & set(b)
    assert a == [0, 4] and b == [1, 2, 3, 5]  # each figure to the lighter share: 3.5 against 4


def test_without_shared_memory_the_workers_share_by_weight(fake_core, invoke, tmp_path, monkeypatch):
    """Where no ticket can be shared (no POSIX semaphores, as in some containers) the worker and
    its fork split the figures by weight: every figure drawn once, none redrawn here."""
    import os

    from membrane_cli.figures import style

    if not hasattr(os, "fork"):
        pytest.skip("no fork here: spawned workers use the static shares anyway")

    def no_semaphores(self):
        raise OSError(38, "Function not implemented")

    monkeypatch.setattr(style.Ticket, "__init__", no_semaphores)
    assert style.Ticket.shared() is None
    r = invoke("indent", "--out", tmp_path)
    assert r.exit_code == 0, r.stderr
    (run,) = run_folders(tmp_path)
    assert len(list((run / "figures").glob("*.png"))) == 11
    assert "drawing the figures here" not in (run / "run.log").read_text()


def test_a_fork_parses_its_own_labels(tmp_path):
    """A fork starts with no shared mathtext parser: a parse holds FreeType faces whose open
    font files a fork shares with its parent, and two processes reading one file at once got
    each other's glyphs (FT_Load_Glyph errors, once a wrong letter)."""
    import os

    from membrane_cli.figures import style

    if not hasattr(os, "fork"):
        pytest.skip("no fork here")
    plt = style.pyplot()
    fig, ax = plt.subplots()
    ax.set_xlabel(r"$d/(2r_0)$")
    style.save(fig, tmp_path / "label.png")  # draws with the shared parser, which keeps it
    assert style._SharedMathText.parsers
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        try:
            os.write(w, str(len(style._SharedMathText.parsers)).encode())
        finally:
            os._exit(0)
    os.close(w)
    os.waitpid(pid, 0)
    with os.fdopen(r) as f:
        assert f.read() == "0"
    assert style._SharedMathText.parsers  # the parent keeps its own
