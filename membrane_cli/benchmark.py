"""Work-precision study: the collocation core against the thesis's RK4 shooting baseline (issue 6).

Run it as ``membrane benchmark`` or ``python benchmarks/work_precision.py`` (the same function,
:func:`run`); ``--quick`` is a CI-sized subset.  It writes under ``benchmarks/out/work_precision/``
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

Speed-up at matched error: for each baseline point (time t_s, error e_s) the core's time at the
same error, t_c(e_s), interpolated log-log on the core's work-precision front (its Pareto
points), and t_s / t_c(e_s); where the core's loosest setting is already more accurate than e_s,
its cheapest time stands in (the speed-up is then a lower bound, marked ">=").
"""

from __future__ import annotations

import csv
import math
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

COLL_TOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10)
SHOOT_NDIV = (250, 500, 1000, 2000, 5000, 10000, 20000)
#: the baseline's whole runs (scene b_shank) cost ~0.2 s per state at n_div = 1000; finer ladders
#: are left out of the default (``--path-ndiv`` adds them)
PATH_NDIV = (250, 500, 1000, 2000, 5000)
#: dense whole runs (every step reported at tol) below this tol are left out: scene b_shank dense
#: took 29 s at 1e-8 and 68 s at 1e-9 per run, and the sparse runs measure the same stops
DENSE_MIN_TOL = 1e-8
QUICK_TOLS = (1e-4, 1e-6)
QUICK_NDIV = (250, 1000)
QUANTITIES = ("F_bar", "p_bar", "phi_c1_bar", "E_over_AG")
ERR_NAMES = {"F_bar": "err_F", "p_bar": "err_p", "phi_c1_bar": "err_phi_c1", "E_over_AG": "err_E"}
CSV_COLUMNS = ("scene", "method", "setting", "value", "median_s", "min_s", "runs", "stop",
               "d_stop", "err_d_stop", "err_F", "err_p", "err_phi_c1", "err_E", "err",
               "n_solves", "status")


@dataclass(frozen=True)
class Scene:
    key: str
    J0: float
    rho: float
    r0: float
    pressure: str
    d_bar: float | None  # None: a whole run
    title: str
    first_d_bar: float = 1e-4
    stop_at_shank: bool = False

    def material(self):
        from membrane_cli.core.materials import Varga

        return Varga(self.J0)


SCENES = {
    "a": Scene("a", 15.0, 0.5, 1.5, "volume", 0.3, "(a) J0=15, rho=0.5, r0=1.5, d/(2r0)=0.3"),
    "b": Scene("b", 15.0, 0.5, 1.5, "volume", None,
               "(b) J0=15, rho=0.5, r0=1.5, first contact to local failure (core only)"),
    "b_shank": Scene("b_shank", 15.0, 0.5, 1.5, "volume", None,
                     "(b') J0=15, rho=0.5, r0=1.5, first contact to shank contact",
                     stop_at_shank=True),
    "c": Scene("c", 10.0, 0.1, 1.5, "constant", 0.2, "(c) permeable J0=10, rho=0.1, r0=1.5, d/(2r0)=0.2"),
    "d": Scene("d", 5.0, 0.01, 1.2, "volume", 0.04, "(d) J0=5, rho=0.01, r0=1.2, d/(2r0)=0.04",
               first_d_bar=1e-5),
}
#: how far below the scene's displacement the timed solve starts
NEAR = 0.01


@dataclass
class Point:
    """One (scene, method, setting) measurement."""

    scene: str
    method: str  # collocation | collocation-sparse | shooting
    setting: str  # "tol" | "n_div"
    value: float
    times: list[float] = field(default_factory=list)
    row: dict | None = None
    stop: str = ""
    d_stop: float = math.nan
    n_solves: int = 0
    status: str = "ok"
    errors: dict = field(default_factory=dict)
    near_row: dict | None = None  # single states: the converged state the timed solve starts from

    @property
    def median(self) -> float:
        return statistics.median(self.times) if self.times else math.nan

    @property
    def err(self) -> float:
        vals = [v for v in self.errors.values() if np.isfinite(v)]
        return max(vals) if vals else math.nan

    def csv_row(self) -> dict:
        out = {"scene": self.scene, "method": self.method, "setting": self.setting,
               "value": f"{self.value:g}", "median_s": self.median,
               "min_s": min(self.times) if self.times else math.nan, "runs": len(self.times),
               "stop": self.stop, "d_stop": self.d_stop, "err": self.err,
               "n_solves": self.n_solves, "status": self.status}
        out["err_d_stop"] = self.errors.get("d_stop", math.nan)
        for q, name in ERR_NAMES.items():
            out[name] = self.errors.get(q, math.nan)
        return out


def _timed(fn: Callable[[], object], repeats: int, warmup: bool = True):
    """(times, last result) of ``repeats`` calls, after one untimed call when ``warmup``."""
    out = fn() if warmup else None
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def _rel(a: float, b: float) -> float:
    if not (np.isfinite(a) and np.isfinite(b)):
        return math.nan
    return abs(a - b) / abs(b) if b != 0 else abs(a - b)


def _errors(row: dict, ref: dict) -> dict:
    return {q: _rel(float(row[q]), float(ref[q])) for q in QUANTITIES}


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
        pt.times, res = _timed(lambda: P.solve("d", scene.d_bar, *guess), repeats)
    except Exception as exc:  # a failed setting is a data point, not the end of the study
        pt.status = f"failed: {type(exc).__name__}: {exc}"[:200]
        return pt
    pt.row = res.row
    pt.near_row = near.row
    pt.n_solves = 1
    return pt


def _x_of(row: dict, pressure: str) -> np.ndarray:
    """Shooting unknowns (phi_c1, phi_c2, lam0, lampi[, p]) of a table row."""
    x = [row["phi_c1_bar"] * math.pi, row["phi_c2_bar"] * math.pi, row["lambda_0"], row["lambda_pi"]]
    if pressure == "volume":
        x.append(row["p"])
    return np.array(x)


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
        pt.times, st = _timed(lambda: shooting_state(m, d_bar=scene.d_bar, guess=near, **kw),
                              repeats)
    except Exception as exc:
        pt.status = f"failed: {type(exc).__name__}: {exc}"[:200]
        return pt
    pt.row = st.row()
    pt.n_solves = 1
    return pt


def single_reference(scene: Scene, tight: Point, log) -> tuple[dict, list[dict]]:
    """Reference row: the DOP853 shooting of :mod:`membrane_cli.baselines.dop853` (rtol 1e-12, Newton to max |R| <=
    1e-11), started from the tightest collocation state with its unknowns perturbed by 1e-6 so
    that Newton has to converge on its own; confirmation rows: that collocation state and the
    baseline at its finest n_div against the reference."""
    from membrane_cli.baselines.dop853 import ivp_state
    from membrane_cli.baselines.shooting import shooting_state

    m = scene.material()
    kw = dict(r0=scene.r0, rho=scene.rho, d_bar=scene.d_bar, pressure=scene.pressure)
    x0 = _x_of(tight.row, scene.pressure)
    iv = ivp_state(m, guess=x0 * (1.0 + 1e-6), **kw)
    ref = iv.row()
    confirm = [{"scene": scene.key, "check": f"collocation tol {tight.value:g}",
                **_errors(tight.row, ref)}]
    n = SHOOT_NDIV[-1]
    try:
        st = shooting_state(m, n_div=n, guess=x0, **kw)
        confirm.append({"scene": scene.key, "check": f"shooting n_div {n}", **_errors(st.row(), ref)})
    except Exception as exc:
        confirm.append({"scene": scene.key, "check": f"shooting n_div {n} failed: {exc}"[:120]})
    for c in confirm:
        log(f"  reference (DOP853) {scene.key} vs {c['check']}: "
            + ", ".join(f"{q} {c[q]:.1e}" for q in QUANTITIES if q in c))
    return ref, confirm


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
    pt.times, res = _timed(lambda: run_indentation(m, **kw), repeats, warmup=False)
    _take_stop(pt, res)
    return pt


def shoot_path(scene: Scene, n_div: int, repeats: int) -> Point:
    from membrane_cli.baselines.shooting_path import run_indentation_shooting

    pt = Point(scene.key, "shooting", "n_div", n_div)
    m = scene.material()
    pt.times, res = _timed(lambda: run_indentation_shooting(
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


def ivp_locate_shank(scene: Scene, d_lo: float, d_hi: float, x_lo, x_hi, log) -> float:
    """Shank contact (tau_c1 = -pi/2) located by the secant method with DOP853 shooting states."""
    from membrane_cli.baselines.dop853 import ivp_profile, ivp_state

    m = scene.material()

    def g(d, x):
        st = ivp_state(m, r0=scene.r0, rho=scene.rho, d_bar=d, pressure=scene.pressure, guess=x)
        prof = ivp_profile(m, st, n=3)
        tau_c1 = prof["tau"][prof["region"] == 1][-1]
        return tau_c1 + math.pi / 2.0, st.x

    ga, xa = g(d_lo, x_lo)
    gb, xb = g(d_hi, x_hi)
    a, b = d_lo, d_hi
    for _ in range(30):
        if gb == ga:
            break
        c = b - gb * (b - a) / (gb - ga)
        xc = xb + (c - b) / (b - a) * (xb - xa)
        gc, xc = g(c, xc)
        a, ga, xa, b, gb, xb = b, gb, xb, c, gc, xc
        if abs(gc) < 1e-13 or abs(b - a) < 1e-14:
            break
    return b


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
# speed-up, table, CSV, figure
# ------------------------------------------------------------------------------------------


def _front(points: list[Point]) -> list[tuple[float, float]]:
    """Pareto front (error descending, time ascending) of the finite points."""
    pts = sorted((p.err, p.median) for p in points
                 if p.status == "ok" and np.isfinite(p.err) and np.isfinite(p.median))
    front = []
    best_t = math.inf
    for e, t in pts:  # ascending error: keep a point if it is cheaper than every more accurate one
        if t < best_t:
            front.append((e, t))
            best_t = t
    return front  # ascending error, descending time


def time_at_error(points: list[Point], e: float) -> tuple[float, bool]:
    """(time, exact) of the core's front at error e; exact False: a bound (cheapest point)."""
    front = _front(points)
    if not front:
        return math.nan, False
    errs = [max(f[0], 1e-300) for f in front]
    times = [f[1] for f in front]
    if e >= errs[-1]:
        return times[-1], e == errs[-1]  # coarser than the core's loosest: its cheapest time
    if e <= errs[0]:
        return math.nan, False  # more accurate than the core ever was
    le = math.log(e)
    for (e0, t0), (e1, t1) in zip(zip(errs, times), zip(errs[1:], times[1:])):
        if e0 <= e <= e1:
            w = (le - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp((1 - w) * math.log(t0) + w * math.log(t1)), True
    return math.nan, False


def speedups(core: list[Point], base: list[Point]) -> list[dict]:
    out = []
    for b in base:
        if b.status != "ok" or not np.isfinite(b.err):
            continue
        t_c, exact = time_at_error(core, b.err)
        out.append({"scene": b.scene, "n_div": int(b.value), "err": b.err, "t_shoot": b.median,
                    "t_core": t_c, "speedup": b.median / t_c if t_c else math.nan,
                    "bound": not exact})
    return out


def _fmt(x, spec=".2e") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


def format_table(points: list[Point]) -> str:
    head = (f"{'scene':8} {'method':19} {'setting':>12} {'median s':>9} {'runs':>4} "
            f"{'err F':>8} {'err p':>8} {'err phi1':>8} {'err E':>8} {'err d':>8}  stop/status")
    lines = [head, "-" * len(head)]
    for p in points:
        setting = f"{p.setting}={p.value:g}"
        note = p.stop or ""
        if p.status != "ok":
            note = p.status[:60]
        lines.append(
            f"{p.scene:8} {p.method:19} {setting:>12} {_fmt(p.median, '.4f'):>9} {len(p.times):>4} "
            + " ".join(f"{_fmt(p.errors.get(q)):>8}" for q in QUANTITIES)
            + f" {_fmt(p.errors.get('d_stop')):>8}  {note}")
    return "\n".join(lines)


def write_csv(path: Path, rows: list[dict], columns) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in columns})


def figure(path: Path, points: list[Point], scenes: list[str], floors: dict | None = None) -> Path:
    """Log-log work-precision panels, one per scene; ``floors[scene]``: errors below it are at
    the reference's own accuracy (shaded)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(scenes)
    cols = min(n, 3)
    rows = int(math.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.8 * rows), squeeze=False)
    style = {"collocation": ("C0", "o"), "collocation-sparse": ("C2", "s"), "shooting": ("C3", "^")}
    for ax, key in zip(axes.flat, scenes):
        for method, (color, marker) in style.items():
            pts = [p for p in points if p.scene == key and p.method == method and p.status == "ok"
                   and np.isfinite(p.err) and p.err > 0]
            if not pts:
                continue
            ax.loglog([p.err for p in pts], [p.median for p in pts], marker=marker, color=color,
                      label=method)
            for p in pts:
                ax.annotate(f"{p.value:g}", (p.err, p.median), fontsize=6, xytext=(2, 2),
                            textcoords="offset points")
        floor = (floors or {}).get(key)
        if floor:
            ax.axvspan(ax.get_xlim()[0], floor, color="0.85", zorder=0,
                       label="below the reference's accuracy")
        ax.set_title(SCENES[key].title, fontsize=8)
        ax.set_xlabel("max relative error (F, p, phi_c1, E; d_stop)")
        ax.set_ylabel("median wall time [s]")
        ax.grid(True, which="both", alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


# ------------------------------------------------------------------------------------------
# the study
# ------------------------------------------------------------------------------------------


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
    repeats = repeats if repeats is not None else (1 if quick else 5)
    tols = tuple(tols) if tols else (QUICK_TOLS if quick else COLL_TOLS)
    n_divs = tuple(n_divs) if n_divs else (QUICK_NDIV if quick else SHOOT_NDIV)
    path_ndivs = tuple(path_ndivs) if path_ndivs else (QUICK_NDIV if quick else PATH_NDIV)
    points: list[Point] = []
    refs: list[dict] = []
    t_all = time.perf_counter()
    for key in scenes:
        scene = SCENES[key]
        log(f"scene {scene.title}")
        if scene.d_bar is not None:
            for tol in tols:
                p = coll_single(scene, tol, repeats)
                points.append(p)
                log(f"  collocation tol={tol:g}: {_fmt(p.median, '.4f')} s {p.status}")
            done = [p for p in points if p.scene == key and p.row is not None]
            if not done:
                log(f"  scene {key}: no collocation state, skipped")
                continue
            tight = min(done, key=lambda p: p.value)
            ref, confirm = single_reference(scene, tight, log)
            refs += confirm
            x_near = _x_of(tight.near_row, scene.pressure)
            for n in n_divs:
                p = shoot_single(scene, n, repeats, x_near)
                points.append(p)
                log(f"  shooting n_div={n}: {_fmt(p.median, '.4f')} s {p.status}")
            for p in points:
                if p.scene == key and p.row is not None:
                    p.errors = _errors(p.row, ref)
        else:
            # the tightest tol whose run ends in a located stop (scene b at 1e-10 exceeds
            # max_nodes while locating the shank contact: a solver_failure is no reference)
            for ref_tol in sorted({*tols, 1e-10, 1e-9, 1e-8}):
                ref_pt = _ref_path(scene, ref_tol)
                log(f"  reference candidate tol {ref_tol:g}: {ref_pt.stop} at d/(2 r0) = "
                    f"{ref_pt.d_stop!r} ({ref_pt.median:.1f} s)")
                if ref_pt.stop != "solver_failure":
                    break
            refs.append({"scene": key, "check": f"reference: collocation-sparse tol {ref_tol:g}",
                         "stop": ref_pt.stop, "d_stop": ref_pt.d_stop})
            these = []
            for tol in tols:
                for sparse in (False, True):
                    if not sparse and tol < DENSE_MIN_TOL:
                        continue
                    p = coll_path(scene, tol, repeats, sparse)
                    these.append(p)
                    log(f"  {p.method} tol={tol:g}: {_fmt(p.median, '.3f')} s, {p.stop} at {p.d_stop!r}")
            if key == "b_shank":
                for n in path_ndivs:
                    p = shoot_path(scene, n, repeats)
                    these.append(p)
                    log(f"  shooting n_div={n}: {_fmt(p.median, '.3f')} s, {p.stop} at {p.d_stop!r}")
                refs += _confirm_shank(scene, ref_pt, these, log)
            for p in these:
                if p.method == "collocation-sparse" and p.value == ref_tol:
                    p.status = "reference"  # its errors are zero by construction, not measured
                elif p.row is not None and p.stop == ref_pt.stop:
                    p.errors = _errors(p.row, ref_pt.row)
                    p.errors["d_stop"] = abs(p.d_stop - ref_pt.d_stop)
                elif p.status == "ok":
                    p.status = f"stop {p.stop} differs from the reference's {ref_pt.stop}"
            points += these
    su = []
    for key in scenes:
        core = [p for p in points if p.scene == key and p.method.startswith("collocation")]
        base = [p for p in points if p.scene == key and p.method == "shooting"]
        su += speedups(core, base)
    st = {}
    if startup:
        st = startup_times(repeats if repeats >= 1 else 1)
    files = {}
    write_csv(out / "work_precision.csv", [p.csv_row() for p in points], CSV_COLUMNS)
    files["csv"] = out / "work_precision.csv"
    write_csv(out / "work_precision_refs.csv", refs,
              ("scene", "check", "stop", "d_stop", *QUANTITIES))
    write_csv(out / "work_precision_speedup.csv", su,
              ("scene", "n_div", "err", "t_shoot", "t_core", "speedup", "bound"))
    if st:
        write_csv(out / "startup.csv", [{"command": k, "median_s": statistics.median(v),
                                         "runs": len(v)} for k, v in st.items()],
                  ("command", "median_s", "runs"))
    if figures:
        files["figure"] = figure(out / "work_precision.png", points, list(scenes),
                                 _floors(refs, points))
    log("")
    log(format_table(points))
    if su:
        log("")
        log("speed-up of the core over the baseline at matched error:")
        for s in su:
            mark = ">=" if s["bound"] else "  "
            log(f"  {s['scene']:8} n_div={s['n_div']:<6} err {s['err']:.1e}: shooting "
                f"{s['t_shoot']:.4f} s, core {_fmt(s['t_core'], '.4f')} s, speed-up {mark}"
                f"{_fmt(s['speedup'], '.1f')}")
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
    log(f"wrote {', '.join(str(p) for p in files.values())}  ({time.perf_counter() - t_all:.0f} s)")
    return {"points": points, "speedups": su, "refs": refs, "startup": st, "files": files}


def _floors(refs: list[dict], points: list[Point]) -> dict:
    """Per scene, the largest disagreement between the reference and the tightest collocation
    state (single states), i.e. the error level the study cannot resolve."""
    out = {}
    for r in refs:
        if str(r.get("check", "")).startswith("collocation tol"):
            vals = [r[q] for q in QUANTITIES if isinstance(r.get(q), float) and r[q] > 0]
            if vals:
                out[r["scene"]] = max(vals)
    return out


def _ref_path(scene: Scene, tol: float) -> Point:
    return coll_path(scene, tol, 1, sparse=True)  # one timed run: the median is its time


def _confirm_shank(scene: Scene, ref: Point, pts: list[Point], log) -> list[dict]:
    """The shank-contact displacement by DOP853 secant from the finest baseline run's bracket."""
    from membrane_cli.baselines.shooting_path import run_indentation_shooting

    base = [p for p in pts if p.method == "shooting" and p.stop == "shank_contact"]
    if not base:
        return [{"scene": scene.key, "check": "ivp: no baseline run reached shank contact"}]
    n = int(max(p.value for p in base))
    res = run_indentation_shooting(scene.material(), r0=scene.r0, rho=scene.rho,
                                   pressure=scene.pressure, n_div=n)
    rows = [r for r in res.rows if r.get("continuation") == "shooting"]
    hi = rows[-1]
    lo = max((r for r in rows if r["d_bar"] < hi["d_bar"] - 1e-4), key=lambda r: r["d_bar"])
    try:
        d = ivp_locate_shank(scene, lo["d_bar"], hi["d_bar"], _x_of(lo, scene.pressure),
                             _x_of(hi, scene.pressure), log)
    except Exception as exc:
        return [{"scene": scene.key, "check": f"ivp shank location failed: {exc}"[:120]}]
    log(f"  shank contact by DOP853 secant: {d!r} (reference {ref.d_stop!r}, "
        f"difference {abs(d - ref.d_stop):.1e})")
    return [{"scene": scene.key, "check": "ivp DOP853 secant on tau_c1 = -pi/2",
             "stop": "shank_contact", "d_stop": d}]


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
