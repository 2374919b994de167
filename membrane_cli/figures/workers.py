"""Figures drawn in worker processes that start with the run (issue 12).

matplotlib takes half a second to import and each figure a tenth of a second or more to draw,
while the solve uses one of the machine's cores.  ``membrane indent`` starts :class:`Painters`
before it solves: a worker is forked from the run (so numpy, pydantic and the specs come with
it) and, overlapping the solve, imports what drawing needs (matplotlib and the figure modules;
no scipy, whose PCHIP is :mod:`membrane_cli.core.cubic`'s; no pandas, the tables are read
into numpy columns) and builds matplotlib's mathtext grammar once (a tenth of a second the
first label would pay), then waits.  When the tables are written, :meth:`Painters.draw` sends
it the job; it forks itself for the other share (the fork has matplotlib already) and each
runs the figure code and builds, draws and saves only the figures it takes
(:func:`membrane_cli.figures.style.claim`: each figure goes to whichever process reaches it
first), so the figure code and the files are those of one process, on both cores.

If a worker cannot be started, dies or reports an error, the figures are drawn in this process
as they were without workers, so a failing figure fails the run as it always did.  Where fork
is not available the workers are spawned (they then import numpy and the specs too).

``membrane critical-inflation`` draws its two figures the same way: one worker, forked when the
job starts (a tenth of a second before its tables are written), imports matplotlib, then forks
itself so that the two figures are drawn at once; on a quiet 2-core machine that is one
figure's drawing (0.15-0.3 s) of wall time saved, for the CPU of a fork.  (Forked earlier, at
the command line's start, it had to import numpy and the specs itself: on a loaded machine
that cost 0.3 s of CPU and wall time, 2.65 -> 2.94 floors, and no quiet machine was at hand to
show the gain; two *spawned* workers, each importing matplotlib, had taken it from 3.1 to
3.8 s.)  ``penetration-energy`` draws its one figure in-process: a worker would import
matplotlib no sooner than the run itself (measured: two workers for one figure cost it
1.3 -> 2.5 s CPU and gained no wall time).
"""

from __future__ import annotations

import os
from pathlib import Path

#: what a worker can draw: name -> (module, function); each takes (run_dir, spec, *args)
DRAW = {
    "indent": ("membrane_cli.figures.indent", "indent_figures"),
    "critical": ("membrane_cli.figures.closed_forms", "critical_figures"),
}
#: what the figures of a kind import when they draw, imported by a worker while the run solves
PRELOAD = {
    "indent": ("membrane_cli.figures.paths", "membrane_cli.figures.shapes", "membrane_cli.core.cubic",
               "matplotlib.legend_handler", "matplotlib.colors"),
    "critical": ("matplotlib.legend_handler",),
}


def draw_here(kind: str, run_dir: Path, spec, *args):
    """Draw in this process (every figure)."""
    import importlib

    module, name = DRAW[kind]
    return getattr(importlib.import_module(module), name)(run_dir, spec, *args)


def _serve(conn, kind: str) -> None:
    """A worker: import, wait for one request, draw its share, reply."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the run's to handle
    try:
        import importlib

        from membrane_cli.figures import style

        style.pyplot()  # matplotlib on Agg, now, while the run solves
        for module in (DRAW[kind][0], *PRELOAD.get(kind, ())):
            importlib.import_module(module)
        _warm_mathtext()
        try:
            request = conn.recv()
        except EOFError:
            return  # the run ended without figures (an error, an interrupt)
        run_dir, spec, args, (k, n), helpers = request
        ticket = style.Ticket.shared() if helpers else None  # the forks and this worker take turns
        pids = [_fork_share(kind, run_dir, spec, args, (h, n, ticket)) for h in helpers]
        conn.send(("helpers", pids))  # the run ends them if it is interrupted before the reply
        try:
            style.share(k, n, ticket)
            result = draw_here(kind, run_dir, spec, *args)
        finally:
            # every fork has ended before any reply: a run that redraws the figures itself
            # never shares a file with a fork still writing it
            failed = [pid for pid in pids if os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]) != 0]
        if failed:
            raise RuntimeError(f"{len(failed)} of the forked figure processes failed")
        conn.send(("result", result))
    except Exception as exc:  # noqa: BLE001 - reported; the run draws the figures itself
        try:
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        except Exception:  # noqa: BLE001 - the run is gone
            pass
    finally:
        conn.close()


def _fork_share(kind: str, run_dir: Path, spec, args, share: tuple) -> int:
    """Fork this worker, matplotlib and all, to draw another share of the figures (``share``:
    the arguments of :func:`membrane_cli.figures.style.share`); the pid.  The child reports by
    its exit status alone (0: its files are written) and never returns."""
    pid = os.fork()
    if pid:
        return pid
    code = 1
    try:
        from membrane_cli.figures import style

        style.share(*share)
        draw_here(kind, run_dir, spec, *args)
        code = 0
    except BaseException:  # noqa: BLE001 - the exit status says it; the run redraws everything
        pass
    finally:
        os._exit(code)  # no cleanup of the parent's state (pipes, atexit) in the fork


def _warm_mathtext() -> None:
    """Build matplotlib's mathtext grammar (a class attribute, built on the first label with a
    ``$...$``); the parse caches themselves belong to each figure's renderer and stay cold."""
    from matplotlib.font_manager import FontProperties
    from matplotlib.mathtext import MathTextParser

    MathTextParser("agg").parse(r"$d/(2r_0)$", dpi=150, prop=FontProperties(size=10))


class Painters:
    """Worker processes for a job's figures; a context manager that ends them.

    ``n`` shares of the figures (default: one per CPU, at most 2); ``n = 0`` draws in this
    process.  Where fork is available one worker is started, and forks itself for the other
    shares when the request comes: the forks have matplotlib already (each worker importing
    it was 0.4-0.5 s of CPU more per share, on a machine whose other core is solving).
    Elsewhere ``n`` workers are spawned, one per share.
    """

    def __init__(self, kind: str, n: int | None = None, log=None):
        import multiprocessing as mp

        self.kind = kind
        self.log = log or (lambda msg: None)
        self.n = min(2, os.cpu_count() or 1) if n is None else n
        fork = "fork" in mp.get_all_start_methods() and hasattr(os, "fork")
        ctx = mp.get_context("fork" if fork else "spawn")
        self.forks = fork  # one worker forks the others' shares
        self.helpers: list[int] = []  # the pids of those forks while they may be drawing
        self.workers = []
        for _ in range(min(self.n, 1) if fork else self.n):
            try:
                here, there = ctx.Pipe()
                proc = ctx.Process(target=_serve, args=(there, kind), daemon=True)
                proc.start()
                there.close()
                self.workers.append((proc, here))
            except OSError as exc:
                self.log(f"figure worker not started: {exc}")
                break

    def draw(self, run_dir: Path, spec, *args):
        """The job's figures (what its draw function returns), drawn by the workers."""
        n = self.n if self.forks else len(self.workers)
        helpers = list(range(1, n)) if self.forks else []
        replies = []
        try:
            for k, (_, conn) in enumerate(self.workers):
                conn.send((Path(run_dir), spec, args, (k, n), helpers))
            for _, conn in self.workers:
                reply = conn.recv()
                while reply[0] == "helpers":  # the forks of its other shares, then its reply
                    self.helpers += list(reply[1])
                    reply = conn.recv()
                replies.append(reply)
                self.helpers = []  # a reply comes after the worker has waited for its forks
        except (OSError, EOFError) as exc:
            replies.append(("error", f"worker lost ({type(exc).__name__}: {exc})"))
            self._end_helpers()  # a lost worker's forks must not write while this process does
        if self.workers and all(tag == "result" for tag, _ in replies):
            return replies[0][1]
        for tag, what in replies:
            if tag == "error":
                self.log(f"figure worker: {what}; drawing the figures here")
        return draw_here(self.kind, run_dir, spec, *args)

    def _end_helpers(self) -> None:
        """Kill the forks of a worker that has not replied (an interrupt, a lost worker)."""
        import signal

        for pid in self.helpers:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        self.helpers = []

    def close(self) -> None:
        self._end_helpers()
        for proc, conn in self.workers:
            conn.close()  # a worker still waiting for a request ends at once (EOFError)
            proc.join(timeout=1.0)
            if proc.is_alive():
                proc.kill()
                proc.join()
        self.workers = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
