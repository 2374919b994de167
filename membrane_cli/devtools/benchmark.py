"""Work-precision study: the collocation core against the thesis's RK4 shooting baseline (issue 6).

Run it as ``membrane benchmark`` or ``python benchmarks/work_precision.py`` (the same function,
:func:`run`); ``--quick`` is a CI-sized subset.  The measurements, the speed-up at matched error,
the table, the CSV files and the figure are :mod:`.benchmark_points`.  It writes under ``benchmarks/out/work_precision/``
(gitignored: CSV files, the figure ``work_precision.png``, ``profile_b.txt``),
not into a run folder: it is a measurement of this machine, not a result of the model.

Scenes
------
=====  ===================================================================================
a      J0 = 15, rho = 0.5, r0 = 1.5, V = V0, the state at d/(2 r0) = 0.3
b      the same case from first contact to its located terminal stop.  The core follows the
       membrane onto the cylinder (four-region model) to local failure; the baseline has no
       shank model and stops at shank contact.  So (b) has two parts: ``b`` (the core's whole
       run to local failure, collocation only) and ``b_shank`` (both methods to the located
       shank contact, the core with ``stop_at_shank=True``: the same problem for both)
c      permeable, J0 = 10, rho = 0.1, r0 = 1.5, p = p0, the state at d/(2 r0) = 0.2
d      small indenter, J0 = 5, rho = 0.01, r0 = 1.2, V = V0, the state at d/(2 r0) = 0.04.
       The issue asks for d/(2 r0) = 0.2, but no such state exists: local failure is at 0.0521
       and the branch turns back in d at 0.0583 (lam0 -> infinity, the penetrated limit), so
       0.04 (J/J0 = 0.61 at the pole) stands in for it.
=====  ===================================================================================

Settings: collocation ``tol`` 1e-3 ... 1e-10; shooting ``n_div`` 250 ... 20000 (per half).

What is timed
-------------
* Single states (a, c, d): one solve at the scene's d from a converged state at d - 0.01 solved
  at the *same* setting (its own mesh / its own Jacobian), so the time is that of one
  continuation step, not of reaching the state.  Collocation: ``Continuation.solve`` (the core's
  solve, two passes below tol 1e-5) from the pruned mesh of the nearby state; shooting:
  :func:`shooting_state` with the nearby state as guess (its Jacobian passed on, as in the path).
* Scene b: the whole run (``run_indentation``), dense (every step reported at ``tol``; only for
  tol >= 1e-8, tighter dense runs take minutes) and sparse (``dense=False,
  path_tol=max(tol, 1e-4)``: loose steps, events located at ``tol``); the baseline's whole run
  is :func:`run_indentation_shooting`.
* Median wall time of ``repeats`` runs (5; quick mode 1) after one untimed warm-up.

Errors
------
Relative errors of F/(G r0), p/p0, phi_c1 and E/(A G) (and, for b, the absolute error of the
located stop d/(2 r0)) against a reference at the tightest settings.  Single states: the DOP853
shooting of :mod:`membrane_cli.baselines.dop853` (rtol 1e-12, Newton to max |R| <= 1e-11), started
from the tightest collocation state perturbed by 1e-6, and confirmed by that collocation state
(tol 1e-10) and by the baseline at n_div = 20000.  (The core itself cannot be the reference at
a tighter tol: at 1e-11 solve_bvp exceeds 200000 nodes.)  Paths: the core's sparse run at
tol 1e-10; b_shank's shank-contact displacement is confirmed by a DOP853 secant location.  The
confirmations are printed and written (``work_precision_refs.csv``).  ``err`` is the largest of
the errors of a row; an exact 0 (a reference's own row, p at constant pressure) is left out of
the figure.
"""

from __future__ import annotations

import math
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from membrane_cli.devtools.benchmark_points import (
    COLL_TOLS,
    CSV_COLUMNS,
    DENSE_MIN_TOL,
    NEAR,
    PATH_NDIV,
    QUANTITIES,
    QUICK_NDIV,
    QUICK_TOLS,
    SCENES,
    SHOOT_NDIV,
    Point,
    Scene,
    errors,
    figure,
    floors,
    format_table,
    speedups,
    timed,
    write_csv,
)
from membrane_cli.devtools.benchmark_refs import confirm_shank, single_reference, x_of
from membrane_cli.specs.values import fmt

# ------------------------------------------------------------------------------------------
# single states
# ------------------------------------------------------------------------------------------


def _coll_near(scene: Scene, tol: float, d_near: float):
    """The core's converged point at d_near at ``tol``: a plain d-continuation on ``Continuation`` at
    max(tol, 1e-8) (first contact does not converge at 1e-11), then a solve at ``tol``.
    Returns (path object at ``tol``, point)."""
    from membrane_cli.core.bvp import SolveFailure, pruned_mesh
    from membrane_cli.core.continuation import Continuation, full_params

    path_tol = max(tol, 1e-8)
    P = Continuation(scene.material(), scene.r0, scene.rho, scene.pressure, path_tol, 20000)
    pt = None
    for d0 in (scene.first_d_bar, scene.first_d_bar / 10.0):
        try:
            pt = P.first_contact(d0)
            break
        except SolveFailure:
            continue
    if pt is None:
        raise RuntimeError(f"scene {scene.key}: no first contact at tol {tol:g}")
    step = pt.d_bar
    while pt.d_bar < d_near:
        target = min(d_near, pt.d_bar + step)
        idx = pruned_mesh(pt.state)
        try:
            new = P.solve("d", target, pt.state.x[idx], pt.state.y[:, idx], full_params(pt))
        except SolveFailure:
            step *= 0.5
            if step < 1e-7:
                raise RuntimeError(f"scene {scene.key}: path to d = {d_near} failed at {pt.d_bar}")
            continue
        pt = new
        step = min(2.0 * step, 0.02)
    if path_tol != tol:
        P = Continuation(scene.material(), scene.r0, scene.rho, scene.pressure, tol, 20000)
        pt = P.solve("d", d_near, *_coll_guess(pt))
    return P, pt


def _coll_guess(pt):
    from membrane_cli.core.bvp import pruned_mesh
    from membrane_cli.core.continuation import full_params

    idx = pruned_mesh(pt.state)
    return pt.state.x[idx], pt.state.y[:, idx], full_params(pt)


def coll_single(scene: Scene, tol: float, repeats: int) -> Point:
    pt = Point(scene.key, "collocation", "tol", tol)
    try:
        P, near = _coll_near(scene, tol, scene.d_bar - NEAR)
        guess = _coll_guess(near)
        pt.times, res = timed(lambda: P.solve("d", scene.d_bar, *guess), repeats)
    except Exception as exc:  # a failed setting is a data point, not the end of the study
        pt.status = f"failed: {type(exc).__name__}: {exc}"[:200]
        return pt
    pt.row = res.row
    pt.near_row = near.row
    pt.n_solves = 1
    return pt


def shoot_single(scene: Scene, n_div: int, repeats: int, x_near: np.ndarray) -> Point:
    """Baseline solve at d from its own converged state at d - NEAR (itself solved from the
    reference's unknowns there, so a coarse grid that cannot start from first contact still gets
    its chance)."""
    from membrane_cli.baselines.shooting import shooting_state

    pt = Point(scene.key, "shooting", "n_div", n_div)
    m = scene.material()
    kw = dict(r0=scene.r0, rho=scene.rho, pressure=scene.pressure, n_div=int(n_div))
    try:
        near = shooting_state(m, d_bar=scene.d_bar - NEAR, guess=x_near, **kw)
        pt.times, st = timed(lambda: shooting_state(m, d_bar=scene.d_bar, guess=near, **kw),
                              repeats)
    except Exception as exc:
        pt.status = f"failed: {type(exc).__name__}: {exc}"[:200]
        return pt
    pt.row = st.row()
    pt.n_solves = 1
    return pt


# ------------------------------------------------------------------------------------------
# whole runs (scene b)
# ------------------------------------------------------------------------------------------


def coll_path(scene: Scene, tol: float, repeats: int, sparse: bool) -> Point:
    from membrane_cli.core.continuation import run_indentation

    pt = Point(scene.key, "collocation-sparse" if sparse else "collocation", "tol", tol)
    kw = dict(r0=scene.r0, rho=scene.rho, pressure=scene.pressure, tol=tol,
              stop_at_shank=scene.stop_at_shank)
    if sparse:
        kw.update(dense=False, path_tol=max(tol, 1e-4))
    m = scene.material()
    pt.times, res = timed(lambda: run_indentation(m, **kw), repeats, warmup=False)
    _take_stop(pt, res)
    return pt


def shoot_path(scene: Scene, n_div: int, repeats: int) -> Point:
    from membrane_cli.baselines.shooting_path import run_indentation_shooting

    pt = Point(scene.key, "shooting", "n_div", n_div)
    m = scene.material()
    pt.times, res = timed(lambda: run_indentation_shooting(
        m, r0=scene.r0, rho=scene.rho, pressure=scene.pressure, n_div=int(n_div)), repeats,
        warmup=False)
    _take_stop(pt, res)
    return pt


def _take_stop(pt: Point, res) -> None:
    pt.stop = res.stop.reason
    pt.d_stop = res.stop.d_bar
    pt.row = res.stop.row or None
    pt.n_solves = int(res.timings.get("n_solves", 0))
    if res.stop.reason == "solver_failure":
        pt.status = f"solver_failure: {res.stop.message}"[:200]


# ------------------------------------------------------------------------------------------
# start-up
# ------------------------------------------------------------------------------------------


def _membrane_cmd() -> list[str]:
    exe = Path(sys.executable).with_name("membrane")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "membrane_cli"]


def startup_times(repeats: int) -> dict[str, list[float]]:
    """Wall times of ``membrane --help`` and a default ``membrane penetration-energy`` (subprocess)."""
    cmd = _membrane_cmd()
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name, args in (("membrane --help", ["--help"]),
                           ("membrane penetration-energy", ["penetration-energy", "--out", tmp])):
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                subprocess.run(cmd + args, capture_output=True, check=True, timeout=300)
                times.append(time.perf_counter() - t0)
            out[name] = times
    return out



# ------------------------------------------------------------------------------------------
# the study
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Settings:
    """The ladders of one study: collocation tolerances, baseline n_div (states, whole runs)."""

    tols: tuple
    n_divs: tuple
    path_ndivs: tuple
    repeats: int


def _single_scene(scene: Scene, s: Settings, log) -> tuple[list[Point], list[dict]]:
    """A single-state scene: the core's ladder, the DOP853 reference, the baseline's ladder."""
    points = []
    for tol in s.tols:
        p = coll_single(scene, tol, s.repeats)
        points.append(p)
        log(f"  collocation tol={tol:g}: {fmt(p.median, '.4f')} s {p.status}")
    done = [p for p in points if p.row is not None]
    if not done:
        log(f"  scene {scene.key}: no collocation state, skipped")
        return points, []
    tight = min(done, key=lambda p: p.value)
    ref, refs = single_reference(scene, tight, log)
    x_near = x_of(tight.near_row, scene.pressure)
    for n in s.n_divs:
        p = shoot_single(scene, n, s.repeats, x_near)
        points.append(p)
        log(f"  shooting n_div={n}: {fmt(p.median, '.4f')} s {p.status}")
    for p in points:
        if p.row is not None:
            p.errors = errors(p.row, ref)
    return points, refs


def _path_scene(scene: Scene, s: Settings, log) -> tuple[list[Point], list[dict]]:
    """A whole-run scene: the reference run, the core's dense and sparse runs, the baseline's."""
    # the tightest tol whose run ends in a located stop (scene b at 1e-10 exceeds max_nodes
    # while locating the shank contact: a solver_failure is no reference)
    for ref_tol in sorted({*s.tols, 1e-10, 1e-9, 1e-8}):
        ref_pt = _ref_path(scene, ref_tol)
        log(f"  reference candidate tol {ref_tol:g}: {ref_pt.stop} at d/(2 r0) = "
            f"{ref_pt.d_stop!r} ({ref_pt.median:.1f} s)")
        if ref_pt.stop != "solver_failure":
            break
    refs = [{"scene": scene.key, "check": f"reference: collocation-sparse tol {ref_tol:g}",
             "stop": ref_pt.stop, "d_stop": ref_pt.d_stop}]
    these = []
    for tol in s.tols:
        for sparse in (False, True):
            if not sparse and tol < DENSE_MIN_TOL:
                continue
            p = coll_path(scene, tol, s.repeats, sparse)
            these.append(p)
            log(f"  {p.method} tol={tol:g}: {fmt(p.median, '.3f')} s, {p.stop} at {p.d_stop!r}")
    if scene.key == "b_shank":
        for n in s.path_ndivs:
            p = shoot_path(scene, n, s.repeats)
            these.append(p)
            log(f"  shooting n_div={n}: {fmt(p.median, '.3f')} s, {p.stop} at {p.d_stop!r}")
        refs += confirm_shank(scene, ref_pt, these, log)
    for p in these:
        if p.method == "collocation-sparse" and p.value == ref_tol:
            p.status = "reference"  # its errors are zero by construction, not measured
        elif p.row is not None and p.stop == ref_pt.stop:
            p.errors = errors(p.row, ref_pt.row)
            p.errors["d_stop"] = abs(p.d_stop - ref_pt.d_stop)
        elif p.status == "ok":
            p.status = f"stop {p.stop} differs from the reference's {ref_pt.stop}"
    return these, refs


def _write_outputs(out: Path, points, refs, su, st, scenes, figures: bool) -> dict:
    files = {"csv": out / "work_precision.csv"}
    write_csv(files["csv"], [p.csv_row() for p in points], CSV_COLUMNS)
    write_csv(out / "work_precision_refs.csv", refs, ("scene", "check", "stop", "d_stop", *QUANTITIES))
    write_csv(out / "work_precision_speedup.csv", su, ("scene", "n_div", "err", "t_shoot", "t_core", "speedup", "bound"))
    if st:
        write_csv(out / "startup.csv", [{"command": k, "median_s": statistics.median(v), "runs": len(v)}
                                        for k, v in st.items()], ("command", "median_s", "runs"))
    if figures:
        files["figure"] = figure(out / "work_precision.png", points, list(scenes),
                                 {k: SCENES[k].title for k in scenes}, floors(refs, points))
    return files


def _log_results(points, su, st, scenes, log) -> None:
    log("")
    log(format_table(points))
    if su:
        log("")
        log("speed-up of the core over the baseline at matched error:")
        for s in su:
            mark = ">=" if s["bound"] else "  "
            log(f"  {s['scene']:8} n_div={s['n_div']:<6} err {s['err']:.1e}: shooting "
                f"{s['t_shoot']:.4f} s, core {fmt(s['t_core'], '.4f')} s, speed-up {mark}"
                f"{fmt(s['speedup'], '.1f')}")
    for key in scenes:
        if SCENES[key].d_bar is None:
            ok = [p for p in points if p.scene == key and p.status == "ok"
                  and p.errors.get("d_stop", math.inf) <= 1e-6]
            if ok:
                p = min(ok, key=lambda p: p.median)
                log(f"{key}: cheapest run with the stop displacement to 1e-6: {p.method} "
                    f"{p.setting}={p.value:g}, median {p.median:.3f} s "
                    f"(error {p.errors['d_stop']:.1e})")
    for k, v in st.items():
        log(f"start-up {k}: median {statistics.median(v):.3f} s of {len(v)}")


def run(*, quick: bool = False, scenes=None, repeats: int | None = None,
        out: Path | str = "benchmarks/out/work_precision", tols=None, n_divs=None, path_ndivs=None,
        startup: bool = True, figures: bool = True, log: Callable[[str], None] = print) -> dict:
    """Run the study; return ``{"points", "speedups", "refs", "startup", "files"}``.

    ``quick``: scenes a and c, tol 1e-4 and 1e-6, n_div 250 and 1000, one timed run each, the
    references at tol 1e-11 (as in the full study) -- a smoke test of the whole pipeline.
    """
    warnings.simplefilter("ignore", RuntimeWarning)  # trial iterates of failed solves
    out = Path(out)
    if scenes is None:
        scenes = ["a", "c"] if quick else ["a", "b", "b_shank", "c", "d"]
    s = Settings(tols=tuple(tols) if tols else (QUICK_TOLS if quick else COLL_TOLS),
                 n_divs=tuple(n_divs) if n_divs else (QUICK_NDIV if quick else SHOOT_NDIV),
                 path_ndivs=tuple(path_ndivs) if path_ndivs else (QUICK_NDIV if quick else PATH_NDIV),
                 repeats=repeats if repeats is not None else (1 if quick else 5))
    points: list[Point] = []
    refs: list[dict] = []
    t_all = time.perf_counter()
    for key in scenes:
        scene = SCENES[key]
        log(f"scene {scene.title}")
        pts, rs = (_single_scene if scene.d_bar is not None else _path_scene)(scene, s, log)
        points += pts
        refs += rs
    su = []
    for key in scenes:
        core = [p for p in points if p.scene == key and p.method.startswith("collocation")]
        base = [p for p in points if p.scene == key and p.method == "shooting"]
        su += speedups(core, base)
    st = startup_times(max(s.repeats, 1)) if startup else {}
    files = _write_outputs(out, points, refs, su, st, scenes, figures)
    _log_results(points, su, st, scenes, log)
    log(f"wrote {', '.join(str(p) for p in files.values())}  ({time.perf_counter() - t_all:.0f} s)")
    return {"points": points, "speedups": su, "refs": refs, "startup": st, "files": files}


def _ref_path(scene: Scene, tol: float) -> Point:
    return coll_path(scene, tol, 1, sparse=True)  # one timed run: the median is its time


def profile_core(*, out: Path | str = "benchmarks/out/work_precision", tol: float = 1e-6, dense: bool = True,
                 top: int = 20, log: Callable[[str], None] = print) -> list[tuple]:
    """cProfile of the core's whole run of scene b; prints and returns the top functions by
    own time ``(function, calls, own s, cumulative s)`` and writes ``profile_b.txt``."""
    import cProfile
    import io
    import pstats

    from membrane_cli.core.continuation import run_indentation

    scene = SCENES["b"]
    m = scene.material()
    kw = dict(r0=scene.r0, rho=scene.rho, pressure=scene.pressure, tol=tol)
    if not dense:
        kw.update(dense=False, path_tol=max(tol, 1e-4))
    warnings.simplefilter("ignore", RuntimeWarning)
    pr = cProfile.Profile()
    t0 = time.perf_counter()
    pr.enable()
    res = run_indentation(m, **kw)
    pr.disable()
    wall = time.perf_counter() - t0
    buf = io.StringIO()
    stats = pstats.Stats(pr, stream=buf)
    stats.sort_stats("tottime").print_stats(top)
    stats.sort_stats("cumulative").print_stats(top)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "profile_b.txt").write_text(buf.getvalue())
    rows = []
    for (fn_file, line, name), (cc, nc, tt, ct, _) in stats.stats.items():
        rows.append((f"{Path(fn_file).name}:{line}({name})", nc, tt, ct))
    rows.sort(key=lambda r: -r[2])
    log(f"scene b, tol {tol:g}, dense={dense}: {res.stop.reason} at {res.stop.d_bar!r}, "
        f"{wall:.2f} s under cProfile, {res.timings.get('n_solves')} solves")
    log(f"{'function':60} {'calls':>8} {'own s':>8} {'cum s':>8}")
    for r in rows[:top]:
        log(f"{r[0][:60]:60} {r[1]:>8} {r[2]:>8.3f} {r[3]:>8.3f}")
    return rows[:top]


def main(argv=None) -> int:
    """``python benchmarks/work_precision.py [--quick] [--scenes a,b] [--repeats N] [--out DIR]``."""
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="CI-sized subset")
    ap.add_argument("--scenes", default=None, help="comma list of a,b,b_shank,c,d")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--out", default="benchmarks/out/work_precision")
    ap.add_argument("--tols", default=None, help="comma list of collocation tolerances")
    ap.add_argument("--ndivs", default=None, help="comma list of shooting n_div (single states)")
    ap.add_argument("--path-ndivs", default=None, help="comma list of shooting n_div (scene b)")
    ap.add_argument("--no-startup", action="store_true")
    ap.add_argument("--no-figure", action="store_true")
    ap.add_argument("--profile", action="store_true", help="only profile the core on scene b")
    a = ap.parse_args(argv)
    if a.profile:
        profile_core(out=a.out)
        return 0

    def floats(s):
        return [float(v) for v in s.split(",")] if s else None

    run(quick=a.quick, scenes=a.scenes.split(",") if a.scenes else None, repeats=a.repeats,
        out=a.out, tols=floats(a.tols), n_divs=[int(v) for v in floats(a.ndivs)] if a.ndivs else None,
        path_ndivs=[int(v) for v in floats(a.path_ndivs)] if a.path_ndivs else None,
        startup=not a.no_startup, figures=not a.no_figure)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
