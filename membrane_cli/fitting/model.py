"""The fit's forward model: the core's force F_bar at the data's d_bar for one (J0, r0).

For one parameter set (J0, r0) the core follows **one** continuation path from the inflated
sphere to the data's largest d_bar (:func:`membrane_cli.core.continuation.run_indentation`),
with exact states at up to ``KNOTS`` = 32 displacements on the way (``profiles_at``: the data's
own d_bar when there are that few, else 32 spread evenly in sqrt(d_bar) over them; each a warm
solve the path lands on directly), and F_bar at the data's d_bar is a cubic spline of
F_bar / d_bar over sqrt(d_bar) through those states (:func:`interpolate`), so the cost does not
grow with the number of points.  Measured against exact states at tol 1e-8 (six cases, 25 to
100 points): within 6e-5 at tol 1e-4 (2.7e-5 to 6e-5 where the data are the knots; 7.6e-7 to
3e-6 at tol 1e-5); a path of 25 to 100 points costs 0.34 to 0.9 s of CPU at tol 1e-4.  (The
path's own rows alone no longer suffice: since the core's dense tables put rows only where a
figure's chords need them, a spline through them was off by up to 8.6e-5 at any tolerance; a
monotone PCHIP cubic is second-order, 4e-5 to 1e-4 even on the old denser rows.)  G only scales
the force (F = G A F_bar), so it costs no path.

Outside the model's domain (rho > min(J0 - 1, 1), r0^2 >= J0 where the inflated sphere already
fails, r0 beyond the inflation-pressure maximum under constant pressure) the model force is
taken as 0 (:func:`model_domain`), so the relative residual is -1 and the trust region rejects
such a step.  A data point beyond the path's first terminal stop (or beyond where the path turns
back in d) is compared with the force extrapolated linearly from the last two states, so the
residual stays continuous while the stop moves past it; the report says so.

The core is imported inside the functions, so that importing the package (``membrane --help``)
stays cheap.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: exact states per path at most (the data's d, or evenly spaced over them; module docstring)
KNOTS = 32
#: collocation tolerance of the fit's paths (see the module docstring for the measurement)
DEFAULT_TOL = 1e-4


@dataclass
class Curve:
    """The model at the data's d_bar for one (J0, r0)."""

    F_bar: np.ndarray  # at every data point (extrapolated beyond the reach)
    beyond: np.ndarray  # bool: data point beyond the model's reach
    reach: float  # largest d_bar of the path's monotone part
    stop: Any  # the core's Stop (None outside the domain)
    rows: list  # the path's rows (monotone part)
    defined: bool = True
    message: str = ""


def monotone_rows(rows: Sequence[Mapping[str, Any]]) -> list:
    """Rows in path order while d_bar increases (drops repeats at located events and whatever
    follows a turn of the path back in d)."""
    out = []
    for r in rows:
        d = float(r["d_bar"])
        if out and d <= float(out[-1]["d_bar"]) * (1 + 1e-12) + 1e-15:
            if d < float(out[-1]["d_bar"]) - 1e-9:
                break  # the path turned back in d (lam(0) control past a fold)
            continue
        out.append(r)
    return out


def interpolate(rows: Sequence[Mapping[str, Any]], d_bar: np.ndarray):
    """F_bar at ``d_bar`` from the path's rows.  Returns ``(F_bar, beyond, reach)``.

    Inside the reach: a cubic spline of F_bar / d_bar over sqrt(d_bar) through the rows solved
    exactly where asked or located (those with an ``event``: the knots of ``profiles_at``, the
    end, located events), which takes the F ~ d / ln(1/d) bend at first contact out of the
    interpolated function.  The other path rows are left out: they sit where the step control
    put them, at times a hair from a knot, and a spline through two nearby rows with their own
    tolerance-sized errors wiggles (2.6e-3 off where the knots alone are within 5e-5, measured).
    Beyond the reach: the straight line through the last two rows (continuous while the stop
    moves past a point)."""
    from scipy.interpolate import CubicSpline

    mono = monotone_rows(rows)
    x = np.array([float(r["d_bar"]) for r in mono])
    y = np.array([float(r["F_bar"]) for r in mono])
    reach = float(x[-1]) if x.size else 0.0
    beyond = d_bar > reach * (1 + 1e-12)
    F = np.zeros_like(d_bar, dtype=float)
    if x.size < 2:
        return F, np.ones_like(beyond), reach
    inside = ~beyond
    exact = np.array([bool(r.get("event")) and float(r["d_bar"]) > 0 for r in mono])
    if exact.sum() >= 4:
        xs, ys = np.sqrt(x[exact]), y[exact] / x[exact]
        q = d_bar[inside]
        F[inside] = CubicSpline(xs, ys)(np.sqrt(q)) * q
        # below the first knot (only when it is not a data point): the path's own rows
        low = inside & (d_bar < x[exact][0])
        if low.any():
            F[low] = np.interp(d_bar[low], x, y)
    elif x.size >= 4:
        F[inside] = CubicSpline(x, y)(d_bar[inside])
    else:
        F[inside] = np.interp(d_bar[inside], x, y)
    slope = (y[-1] - y[-2]) / (x[-1] - x[-2])
    F[beyond] = y[-1] + slope * (d_bar[beyond] - x[-1])
    return F, beyond, reach


def model_domain(material: str, pressure: str, J0: float | None, r0: float, rho: float) -> str:
    """Empty if the core can follow (J0, r0, rho) from the inflated sphere, else why not."""
    if material == "varga":
        from membrane_cli.core.penetration import rho_max

        if rho > rho_max(J0):
            return f"rho = {rho:.6g} > min(J0 - 1, 1) for J0 = {J0:.6g}"
        if r0 * r0 >= J0:
            return f"r0^2 = {r0 * r0:.6g} >= J0 = {J0:.6g}: the inflated sphere already fails"
        if pressure == "constant":
            from membrane_cli.core.critical import pressure_maximum

            r_max = pressure_maximum(J0)[0]
            if r0 >= r_max:
                return (f"r0 = {r0:.6g} >= {r_max:.6g}, the inflation-pressure maximum for "
                        f"J0 = {J0:.6g}: unstable at constant pressure")
    elif rho > 1.0:
        return f"rho = {rho:.6g} > 1"
    return ""


class ForwardModel:
    """F_bar at fixed data d_bar as a function of (J0, r0): one path per parameter set, cached.

    Parameters
    ----------
    d_bar : ndarray, shape (n,)
        The data's d / (2 A).
    a_over_A : float
        Indenter radius / inflated radius (so rho = a_over_A r0).
    material, pressure : str
    tol : float
        Collocation tolerance of the paths.
    """

    def __init__(self, d_bar: np.ndarray, a_over_A: float, *, material: str = "varga",
                 pressure: str = "volume", tol: float = DEFAULT_TOL):
        self.d_bar = np.asarray(d_bar, dtype=float)
        self.a_over_A = float(a_over_A)
        self.material, self.pressure, self.tol = material, pressure, tol
        pos = self.d_bar[self.d_bar > 0]
        self.first_d_bar = min(1e-3, 0.5 * float(pos.min())) if pos.size else 1e-3
        self.until = float(self.d_bar.max())
        # exact states on the path at these d_bar (``profiles_at``, each landed on directly):
        # the data's own d when there are few, else KNOTS evenly spaced over the data's range,
        # so the cost does not grow with the number of points
        inner = np.unique(pos[pos < self.until])
        if inner.size > KNOTS:
            # evenly in sqrt(d_bar), the interpolation's variable (see :func:`interpolate`)
            inner = np.linspace(math.sqrt(float(pos.min())), math.sqrt(self.until), KNOTS + 1)[:-1] ** 2
        self.knots = tuple(float(x) for x in inner)
        self.n_paths = 0
        self.path_time = 0.0
        self._cache: dict[tuple, Curve] = {}

    def run(self, J0: float | None, r0: float, *, until: float | None | str = "data",
            tol: float | None = None, dense: bool = True, path_tol: float | None = None):
        """The core's IndentResult for (J0, r0) (``until="data"``: to the data's largest d)."""
        from membrane_cli.core.continuation import run_indentation
        from membrane_cli.core.materials import make_material

        t0 = time.perf_counter()
        try:
            return run_indentation(
                make_material(self.material, J0), r0=float(r0), rho=self.a_over_A * float(r0),
                pressure=self.pressure, until=self.until if until == "data" else until,
                tol=self.tol if tol is None else tol, dense=dense, first_d_bar=self.first_d_bar,
                path_tol=path_tol, profiles_at=self.knots if until == "data" else ())
        finally:
            self.n_paths += 1
            self.path_time += time.perf_counter() - t0

    def __call__(self, J0: float | None, r0: float, tol: float | None = None) -> Curve:
        key = (J0, r0, tol)
        if key in self._cache:
            return self._cache[key]
        rho = self.a_over_A * r0
        why = model_domain(self.material, self.pressure, J0, r0, rho)
        if why:
            n = self.d_bar.size
            cur = Curve(np.zeros(n), np.ones(n, bool), 0.0, None, [], defined=False, message=why)
        else:
            res = self.run(J0, r0, tol=tol)
            F, beyond, reach = interpolate(res.rows, self.d_bar)
            cur = Curve(F, beyond, reach, res.stop, monotone_rows(res.rows),
                        message=res.stop.message)
        if len(self._cache) > 256:  # (a fit takes 30 to 60 paths)
            self._cache.clear()
        self._cache[key] = cur
        return cur


def synthetic_curve(d_bar: Sequence[float], *, J0: float | None, r0: float, rho: float,
                    material: str = "varga", pressure: str = "volume",
                    tol: float = 1e-8) -> np.ndarray:
    """F_bar of the core at exactly the given d_bar (one path, an exact state at each point
    via ``profiles_at``, independent of the fit's interpolation): for synthetic test data.
    Raises ValueError if the path stops before the last point."""
    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import make_material

    d_bar = np.asarray(d_bar, dtype=float)
    inner = [float(x) for x in d_bar[:-1] if x > 0]
    res = run_indentation(make_material(material, J0), r0=r0, rho=rho, pressure=pressure,
                          until=float(d_bar[-1]), profiles_at=inner, tol=tol, dense=False,
                          path_tol=1e-3)
    if res.stop.reason != "end_reached":
        raise ValueError(f"the path stops with {res.stop.reason!r} at d_bar = "
                         f"{res.stop.d_bar:.6g}, before the last point {d_bar[-1]:.6g}")
    rows = [r for r in res.rows if "profile" in str(r["event"]) or r["event"] == "end_reached"]
    rd = np.array([float(r["d_bar"]) for r in rows])
    out = np.zeros(d_bar.size)
    for i, x in enumerate(d_bar):
        if x > 0:
            # in lam(0) control a profile is located by root finding: d_bar to ~1e-12
            j = int(np.argmin(np.abs(rd - x)))
            if abs(rd[j] - x) > 1e-9 * max(x, 1e-3):
                raise ValueError(f"no state of the path at d_bar = {x:.9g}")
            out[i] = float(rows[j]["F_bar"])
    return out
