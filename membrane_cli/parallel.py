"""Running independent cases in other processes: a process pool or a Dask cluster, and capped
one-process-per-case runs.

:func:`execute`       ``membrane failure-map``: every case to a :class:`ProcessPoolExecutor` (or
                      to a Dask scheduler through its ``concurrent.futures`` interface); results
                      in completion order; a lost worker's cases come back as exceptions
:func:`run_isolated`  the stress matrix (:mod:`membrane_cli.devtools.stress`): each case in its
                      own forked process with a wall-time cap, so a case that hangs is killed and
                      one that crashes the interpreter is recorded, not the end of the matrix

Workers get one BLAS thread each (N workers on N cores, not N x N threads, as Dask's nanny
does).  Nothing here knows what a case is: tasks are ``(args, kwargs)`` for a function that
takes and returns plain (picklable) data.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from membrane_cli.errors import MembraneError, SpecError

BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def lost_hint(exc: BaseException) -> str:
    """What to say about a pool whose workers died at once (BrokenProcessPool): from a script
    without the ``if __name__ == "__main__":`` guard, every worker imports the script again as
    it starts and calls the map once more, which multiprocessing refuses in a starting process,
    and the pool breaks before any case has run."""
    if type(exc).__name__ != "BrokenProcessPool":
        return ""
    return ("; the worker processes ended abruptly: called from a script, put the call under "
            "'if __name__ == \"__main__\":' (each worker imports the script as it starts), or "
            "pass workers=1")


class WorkerLost(MembraneError, RuntimeError):
    """A worker process died (or a Dask worker was lost); the finished cases are kept."""

    exit_code = 1


def default_workers() -> int:
    """Every core this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def one_blas_thread() -> None:
    """One BLAS thread per process (unless the environment says otherwise).

    Worker processes copy this environment when they start, before they import numpy; in the
    process itself it only takes effect if numpy is not imported yet.
    """
    for var in BLAS_THREAD_VARS:
        os.environ.setdefault(var, "1")


def process_pool(n: int, preload: Iterable[str] = ()):
    """A process pool whose workers fork from a server that has already imported ``preload``.

    ``forkserver`` rather than ``fork``: the parent may run a progress-bar thread, and forking a
    threaded process can deadlock; the preload keeps each worker's start at a fork, not at an
    import of scipy.
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    one_blas_thread()
    try:
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(list(preload))
        _start_forkserver()
    except ValueError:  # no forkserver on this platform
        ctx = mp.get_context()
    return ProcessPoolExecutor(max_workers=n, mp_context=ctx)


def _start_forkserver() -> None:
    """Start the forkserver so that it imports this process's copy of the package.

    It is started as ``python -c ...``, which puts the working directory first on sys.path,
    and Python 3.11's forkserver ignores the parent's sys.path: run from a checkout, the workers
    of an installed package imported the checkout's modules, and so ran other code than the
    parent (found when the compiled library was installed but not built in the checkout: the
    pool's rows differed from Dask's in the last digits).  PYTHONSAFEPATH (Python >= 3.11)
    leaves the working directory out, and PYTHONPATH starts with the folder this package was
    imported from; both only for the server's start.
    """
    from multiprocessing import forkserver

    root = str(Path(__file__).resolve().parent.parent)
    saved = {k: os.environ.get(k) for k in ("PYTHONSAFEPATH", "PYTHONPATH")}
    os.environ["PYTHONSAFEPATH"] = "1"
    os.environ["PYTHONPATH"] = os.pathsep.join([root] + ([saved["PYTHONPATH"]]
                                                         if saved["PYTHONPATH"] else []))
    try:
        forkserver.ensure_running()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


#: how long the up-front probe of a scheduler's address waits for its port to accept
PROBE_TIMEOUT_S = 5.0


def unreachable(address: str) -> str:
    """Why nothing accepts connections at a tcp scheduler ``address`` ([tcp://]host:port), or ""
    (also for other schemes, which only Dask can try).  Checked with the spec, so that a map
    sent nowhere is bad input before its run folder exists (Dask's own connect waited 20 s
    inside the run and left a FAILED folder)."""
    import socket

    scheme, _, rest = address.rpartition("://")
    if scheme not in ("", "tcp"):
        return ""
    host, _, port = rest.rpartition(":")
    host = host.strip("[]")
    try:
        with socket.create_connection((host, int(port)), timeout=PROBE_TIMEOUT_S):
            return ""
    except (OSError, ValueError) as exc:
        return f"nothing accepts connections at {host}:{port} ({exc})"


def _dask_executor(scheduler: str):
    """(client, executor) of the Dask scheduler at ``scheduler``; SpecError when it cannot be had."""
    try:
        from distributed import Client
    except ImportError:
        raise SpecError("'scheduler' needs Dask distributed: pip install 'membrane[cluster]'") from None
    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise SpecError(f"'scheduler' must be a reachable Dask scheduler: {scheduler!r}: {exc}") from None
    return client, client.get_executor(pure=False)


def execute(tasks: list[tuple[tuple, dict]], fn: Callable[..., Any], *, workers: int = 1,
            scheduler: str | None = None, preload: Iterable[str] = ()) -> Iterator[tuple[tuple, Any]]:
    """Run ``fn(*args, **kwargs)`` for every task; yield ``(args, result or exception)`` as each ends.

    ``workers == 1`` without a scheduler runs in this process, in order.  Otherwise every task is
    submitted at once to a pool of ``workers`` processes (:func:`process_pool` with ``preload``),
    or to the Dask scheduler at ``scheduler`` (``distributed.Client(address).get_executor()``),
    and results arrive in completion order.  A lost worker's tasks come back as exceptions; the
    others still arrive.  Close the generator (``contextlib.closing``) to stop early: what has
    not started is cancelled and the pool's running workers are terminated.
    """
    if not tasks:
        return
    if scheduler is None and workers <= 1:
        for args, kwargs in tasks:
            yield args, fn(*args, **kwargs)
        return
    from concurrent.futures import as_completed

    client = None
    if scheduler is not None:
        client, executor = _dask_executor(scheduler)
    else:
        # no more processes than cores: the cases are CPU-bound, and each process holds ~100 MB
        # (--workers 100000 on a 2,650-case grid would have started 2,650 of them)
        executor = process_pool(min(workers, len(tasks), default_workers()), preload)
    futures = {}
    complete = False
    try:
        for args, kwargs in tasks:
            futures[executor.submit(fn, *args, **kwargs)] = args
        for fut in as_completed(futures):
            try:
                result = fut.result()
            except Exception as exc:  # noqa: BLE001 - the task itself never raises: its worker was lost
                result = exc
            yield futures[fut], result
        complete = True
    finally:
        # interrupted (Ctrl-C, the consumer stopped): cancel what has not started, do not wait
        for fut in futures:
            fut.cancel()
        if client is not None:
            executor.shutdown(wait=complete)
            client.close()
        else:
            if not complete:
                # a SIGTERM reaches this process only: stop the workers' running tasks too, or the
                # interpreter's exit would wait for them (private, but the documented way round)
                for proc in list(getattr(executor, "_processes", {}).values()):
                    proc.terminate()
            executor.shutdown(wait=complete, cancel_futures=True)


# --------------------------------------------------------------------------------------------
# one forked process per task, with a wall-time cap
# --------------------------------------------------------------------------------------------

#: outcomes of :func:`run_isolated`
DONE, RAISED, DIED, TIMEOUT = "done", "raised", "died", "timeout"


def _child(conn, fn, task) -> None:
    try:
        conn.send((DONE, fn(task)))
    except BaseException as exc:  # noqa: BLE001 - even a failed task (or send) must say something
        import traceback

        try:
            conn.send((RAISED, {"error_type": type(exc).__name__, "error": str(exc),
                                "traceback": traceback.format_exc()}))
        except Exception:  # noqa: BLE001
            pass
    finally:
        conn.close()


def _stop(proc) -> None:
    proc.terminate()
    proc.join(5)
    if proc.is_alive():
        proc.kill()
        proc.join(5)


def run_isolated(tasks: list, fn: Callable[[Any], Any], *, workers: int = 2, timeout: float = 600.0,
                 on_done: Callable[[Any, str, Any, float], None], preload: Iterable[str] = ()) -> None:
    """Run ``fn(task)`` for each task in its own forked process, ``workers`` at a time.

    ``on_done(task, outcome, value, seconds)`` is called as each task ends (completion order):
    ``DONE`` with fn's result; ``RAISED`` with ``{"error_type", "error", "traceback"}``; ``DIED``
    (killed, segfault, out of memory) with the exit code; ``TIMEOUT`` (over ``timeout`` s, the
    process is killed) with None.  ``preload`` modules are imported before forking, so every
    child runs the same code (and starts at once) even if the files change while this runs.
    """
    import importlib
    import multiprocessing as mp
    from multiprocessing.connection import wait

    for name in preload:
        importlib.import_module(name)
    ctx = mp.get_context("fork")
    pending = list(tasks)
    running: dict = {}  # conn -> (task, process, start)
    while pending or running:
        while pending and len(running) < workers:
            task = pending.pop(0)
            recv, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(send, fn, task), daemon=True)
            proc.start()
            send.close()
            running[recv] = (task, proc, time.perf_counter())
        next_deadline = min(start + timeout for _, _, start in running.values())
        for conn in wait(list(running), timeout=max(0.05, next_deadline - time.perf_counter())):
            task, proc, start = running.pop(conn)
            try:
                outcome, value = conn.recv()
            except EOFError:  # died without a word
                proc.join(5)
                outcome, value = DIED, proc.exitcode
            conn.close()
            proc.join(5)
            on_done(task, outcome, value, time.perf_counter() - start)
        now = time.perf_counter()
        for conn, (task, proc, start) in list(running.items()):
            if now - start > timeout:
                _stop(proc)
                conn.close()
                del running[conn]
                on_done(task, TIMEOUT, None, now - start)
