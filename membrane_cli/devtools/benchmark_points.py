"""The work-precision study's scenes and settings, its measurements and what is made of them.

:mod:`.benchmark` runs the study; :mod:`.benchmark_refs` computes the references.  A
:class:`Scene` is a case and what it asks for (a state or a whole run); a :class:`Point` is one (scene, method, setting) measurement: its wall times, its row and its
errors against the scene's reference.  From the points: the speed-up of the core over the
baseline at matched error (:func:`speedups`), the printed table, the CSV files and the
log-log figure.

Speed-up at matched error: for each baseline point (time t_s, error e_s) the core's time at the
same error, t_c(e_s), interpolated log-log on the core's work-precision front (its Pareto
points), and t_s / t_c(e_s); where the core's loosest setting is already more accurate than e_s,
its cheapest time stands in (the speed-up is then a lower bound, marked ">=").
"""

from __future__ import annotations

import csv
import math
import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from membrane_cli.specs.values import fmt

QUANTITIES = ("F_bar", "p_bar", "phi_c1_bar", "E_over_AG")
ERR_NAMES = {"F_bar": "err_F", "p_bar": "err_p", "phi_c1_bar": "err_phi_c1", "E_over_AG": "err_E"}
CSV_COLUMNS = ("scene", "method", "setting", "value", "median_s", "min_s", "runs", "stop",
               "d_stop", "err_d_stop", "err_F", "err_p", "err_phi_c1", "err_E", "err",
               "n_solves", "status")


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


@dataclass(frozen=True)
class Scene:
    """One scene of the study: a case and the state (``d_bar``) or whole run it asks for."""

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


def timed(fn: Callable[[], object], repeats: int, warmup: bool = True):
    """(times, last result) of ``repeats`` calls, after one untimed call when ``warmup``."""
    out = fn() if warmup else None
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return times, out


def rel(a: float, b: float) -> float:
    """|a - b| / |b| (absolute where b = 0); NaN unless both are finite."""
    if not (np.isfinite(a) and np.isfinite(b)):
        return math.nan
    return abs(a - b) / abs(b) if b != 0 else abs(a - b)


def errors(row: dict, ref: dict) -> dict:
    """Relative error of each of :data:`QUANTITIES` of ``row`` against ``ref``."""
    return {q: rel(float(row[q]), float(ref[q])) for q in QUANTITIES}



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
            f"{p.scene:8} {p.method:19} {setting:>12} {fmt(p.median, '.4f'):>9} {len(p.times):>4} "
            + " ".join(f"{fmt(p.errors.get(q), '.2e'):>8}" for q in QUANTITIES)
            + f" {fmt(p.errors.get('d_stop'), '.2e'):>8}  {note}")
    return "\n".join(lines)


def write_csv(path: Path, rows: list[dict], columns) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in columns})


def figure(path: Path, points: list[Point], scenes: list[str], titles: dict[str, str],
           floors: dict | None = None) -> Path:
    """Log-log work-precision panels, one per scene (``titles[scene]``); ``floors[scene]``: errors
    below it are at the reference's own accuracy (shaded)."""
    from membrane_cli.figures.style import pyplot

    plt = pyplot()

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
        ax.set_title(titles[key], fontsize=8)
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



def floors(refs: list[dict], points: list[Point]) -> dict:
    """Per scene, the largest disagreement between the reference and the tightest collocation
    state (single states), i.e. the error level the study cannot resolve."""
    out = {}
    for r in refs:
        if str(r.get("check", "")).startswith("collocation tol"):
            vals = [r[q] for q in QUANTITIES if isinstance(r.get(q), float) and r[q] > 0]
            if vals:
                out[r["scene"]] = max(vals)
    return out
