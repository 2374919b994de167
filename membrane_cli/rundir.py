"""Run folders: ``runs/<UTC time>-<command>-<case id>/`` that never overwrite (README, "Run folders").

Layout::

    spec.json       the validated spec, written before any work
    manifest.json   status RUNNING -> COMPLETED | FAILED | INTERRUPTED (set in a ``finally``),
                    start/stop times, versions, git commit, command line, host, each case's stop
    tables/         CSV tables, the source of truth
    figures/        drawn from the tables
    run.log         progress and warnings of the run

A folder is claimed with an exclusive ``mkdir``; two runs started in the same second get
``...-2``, ``...-3`` suffixes instead of sharing a folder.  JSON is written sorted and indented,
through a temporary file and ``os.replace`` so a crash never leaves half a manifest.
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import math
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from membrane_cli import __version__
from membrane_cli.errors import OutputError, SpecError

RUNNING, COMPLETED, FAILED, INTERRUPTED = "RUNNING", "COMPLETED", "FAILED", "INTERRUPTED"
MAX_SUFFIX = 1000


def jsonable(obj: Any) -> Any:
    """Plain JSON data: numpy scalars to Python, NaN and inf to null (JSON has neither)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, int):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, "item"):  # numpy scalar (or 0-d array)
        return jsonable(obj.item())
    if hasattr(obj, "tolist"):
        return jsonable(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def write_json(path: Path, data: Any) -> None:
    """Sorted, indented JSON via a temporary file and an atomic rename."""
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        json.dump(jsonable(data), fh, sort_keys=True, indent=2, allow_nan=False)
        fh.write("\n")
    os.replace(tmp, path)


def utc_now() -> _dt.datetime:
    return _dt.datetime.now(_dt.timezone.utc)


def _iso(t: _dt.datetime) -> str:
    return t.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def check_out_dir(out: str | Path) -> Path:
    """Make sure runs can be written under ``out`` before any work starts (else SpecError, exit 2)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SpecError(f"'out' must be a directory that can be written: {str(out)!r} is a file")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SpecError(f"'out' must be a directory that can be written: {str(out)!r} cannot be made: "
                        f"{exc.strerror or exc}") from None
    probe = out / f".membrane-write-test-{os.getpid()}"
    try:
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        # the probe's own error names the probe (on /proc: "No such file or directory"), so the
        # message says what was tried
        raise SpecError(f"'out' must be a directory that can be written: no file can be written in "
                        f"{str(out)!r}: {exc.strerror or exc}") from None
    return out


#: the distributions whose versions a manifest records
VERSIONED = ("numpy", "scipy", "pandas", "matplotlib", "pydantic", "typer")


def versions() -> dict[str, str | None]:
    """Versions of Python and the numerical stack, from the installed distributions' folder
    names (``numpy-1.26.4.dist-info``): importing :mod:`importlib.metadata` (and the email
    parser it reads METADATA with) cost every run 0.05 s; :func:`_dist_versions` lists the
    same folders in a few ms, and the metadata is read only for a distribution not found so."""
    out: dict[str, str | None] = {"python": platform.python_version(), "membrane": __version__}
    found = _dist_versions(VERSIONED)
    for dist in VERSIONED:
        if dist not in found:
            from importlib import metadata

            try:
                found[dist] = metadata.version(dist)
            except metadata.PackageNotFoundError:
                found[dist] = None
        out[dist] = found[dist]
    return out


def _dist_versions(names) -> dict[str, str]:
    """``name -> version`` of the ``NAME-VERSION.dist-info`` folders on ``sys.path``, first one
    found for each name (the one Python imports), as pip writes them for wheels and editables."""
    wanted, found = set(names), {}
    for entry in sys.path:
        try:
            listing = os.listdir(entry or ".")
        except OSError:
            continue
        for item in listing:
            if item.endswith(".dist-info"):
                name, _, version = item[:-len(".dist-info")].partition("-")
                name = name.lower().replace("-", "_")
                if name in wanted and name not in found and version:
                    found[name] = version
        if len(found) == len(wanted):
            break
    return found


def git_state() -> dict[str, Any]:
    """Commit (and whether the tree has local changes) of the checkout the package runs from."""
    here = str(Path(__file__).resolve().parent)
    procs = []
    try:
        # both at once: each is a process start and a walk of the repository (0.01-0.02 s)
        for args in (["rev-parse", "HEAD"], ["status", "--porcelain", "--untracked-files=no"]):
            procs.append(subprocess.Popen(["git", "-C", here, *args], stdout=subprocess.PIPE,
                                          stderr=subprocess.DEVNULL, text=True))
        (commit, _), (status, _) = (p.communicate(timeout=5) for p in procs)
        if procs[0].returncode != 0:
            return {"commit": None, "dirty": None}
        return {"commit": commit.strip(), "dirty": bool(status.strip()) if procs[1].returncode == 0 else None}
    except (OSError, subprocess.SubprocessError):
        for p in procs:
            p.kill()
            p.wait()
        return {"commit": None, "dirty": None}


class RunFolder:
    """One run's folder and manifest.  Use :meth:`create`, then as a context manager.

    On leaving the ``with`` block the manifest gets its final status: COMPLETED after a normal
    exit, INTERRUPTED after ``KeyboardInterrupt``, FAILED after any other exception (the error
    message is recorded).  If the manifest itself can no longer be written, that is logged to
    stderr and the original exception propagates.
    """

    def __init__(self, path: Path, manifest: dict[str, Any]):
        self.path = path
        self.tables = path / "tables"
        self.figures = path / "figures"
        self.manifest = manifest
        self.logger = logging.getLogger(f"membrane.run.{path.name}")
        self._handler: logging.Handler | None = None

    # -- creation --------------------------------------------------------------------------
    @classmethod
    def create(cls, out: Path, command: str, case_id: str, spec_data: dict, *, argv: list[str] | None = None,
               notes: list[str] = ()) -> "RunFolder":
        """Claim a new folder under ``out``, write ``spec.json`` and a RUNNING manifest."""
        started = utc_now()
        base = f"{started:%Y%m%dT%H%M%SZ}-{command}-{case_id}"
        path = None
        for k in range(1, MAX_SUFFIX + 1):
            candidate = out / (base if k == 1 else f"{base}-{k}")
            try:
                candidate.mkdir(parents=False, exist_ok=False)  # exclusive: the claim is atomic
            except FileExistsError:
                continue
            except OSError as exc:
                raise OutputError(f"cannot create the run folder under {str(out)!r}: {exc}") from exc
            path = candidate
            break
        if path is None:
            raise OutputError(f"no free run-folder name for {base!r} after {MAX_SUFFIX} tries")
        try:
            (path / "tables").mkdir()
            (path / "figures").mkdir()
            write_json(path / "spec.json", spec_data)
        except OSError as exc:
            raise OutputError(f"cannot write the run folder {str(path)!r}: {exc}") from exc
        manifest = {
            "status": RUNNING,
            "command": command,
            "command_line": list(sys.argv if argv is None else argv),
            "started_utc": _iso(started),
            "stopped_utc": None,
            "duration_s": None,
            "host": platform.node(),
            "pid": os.getpid(),
            "versions": versions(),
            "git": git_state(),
            "spec": "spec.json",
            "notes": list(notes),
            "cases": [],
            "error": None,
        }
        run = cls(path, manifest)
        run._started = started
        run.write_manifest()
        run._open_log()
        for note in notes:
            run.logger.warning(note)
        return run

    @classmethod
    def reopen(cls, path: Path, *, argv: list[str] | None = None) -> "RunFolder":
        """Reopen an existing run folder to finish its work (``membrane failure-map --resume``).

        The manifest goes back to RUNNING (its earlier status and the new command line are kept
        under ``resumed``); ``started_utc`` stays the first start, so ``duration_s`` spans every
        session; ``run.log`` is appended to.
        """
        import json

        path = Path(path)
        try:
            manifest = json.loads((path / "manifest.json").read_text(encoding="utf-8"))
        except (OSError, ValueError) as exc:
            raise OutputError(f"cannot read {str(path / 'manifest.json')!r}: {exc}") from exc
        now = utc_now()
        try:
            started = _dt.datetime.fromisoformat(manifest["started_utc"].replace("Z", "+00:00"))
        except (KeyError, AttributeError, ValueError):
            started = now
        manifest.setdefault("resumed", []).append({
            "started_utc": _iso(now), "previous_status": manifest.get("status"),
            "command_line": list(sys.argv if argv is None else argv), "pid": os.getpid(), "host": platform.node(),
        })
        manifest.update(status=RUNNING, stopped_utc=None, duration_s=None, error=None, pid=os.getpid(),
                        host=platform.node(), versions=versions(), git=git_state())
        run = cls(path, manifest)
        run._started = started
        run.write_manifest()
        run._open_log()
        run.logger.info("resumed (previous status %s)", manifest["resumed"][-1]["previous_status"])
        return run

    def _open_log(self) -> None:
        handler = logging.FileHandler(self.path / "run.log", encoding="utf-8")
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        self.logger.addHandler(handler)
        self.logger.setLevel(logging.DEBUG)
        self.logger.propagate = False
        self._handler = handler

    # -- updates ---------------------------------------------------------------------------
    def write_manifest(self) -> None:
        try:
            write_json(self.path / "manifest.json", self.manifest)
        except OSError as exc:
            raise OutputError(f"cannot write {str(self.path / 'manifest.json')!r}: {exc}") from exc

    def add_case(self, record: dict[str, Any]) -> None:
        """Record a finished case (id, parameters, stop, table) and rewrite the manifest."""
        self.manifest["cases"].append(record)
        self.write_manifest()

    def relative(self, p: Path) -> str:
        return str(Path(p).relative_to(self.path))

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> "RunFolder":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            status = COMPLETED
        elif issubclass(exc_type, KeyboardInterrupt):
            status = INTERRUPTED
        else:
            status = FAILED
            self.manifest["error"] = f"{exc_type.__name__}: {exc}"
        self.finish(status, exc_info=(exc_type, exc, tb) if status == FAILED else None)
        return False

    def finish(self, status: str, exc_info=None) -> None:
        stopped = utc_now()
        self.manifest["status"] = status
        self.manifest["stopped_utc"] = _iso(stopped)
        self.manifest["duration_s"] = round((stopped - self._started).total_seconds(), 3)
        try:
            if exc_info is not None:
                self.logger.error("run failed", exc_info=exc_info)
            self.logger.info("status %s", status)
        except Exception:  # a log that cannot be written must not hide the real error
            pass
        try:
            self.write_manifest()
        except OutputError as exc:
            print(f"membrane: warning: {exc}", file=sys.stderr)
        finally:
            if self._handler is not None:
                self.logger.removeHandler(self._handler)
                try:
                    self._handler.close()
                except OSError:
                    pass
                self._handler = None
