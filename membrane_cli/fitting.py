"""Fitting the membrane's modulus G, extensibility J0 and inflation r0 to a measured
force-indentation curve (``membrane fit``, issue 15).

Symbols (NOTES.md "Physical units", :mod:`membrane_cli.units`):

=======  ===================================================================================
A        inflated radius r0 R, measured (the data's ``--inflated-radius``)
a        indenter radius, measured (``--indenter-radius``)
G        membrane modulus, shear modulus times thickness (N/m), unknown
J0       Varga parameter (2.117), unknown
r0       inflation r0/R, unknown; so the reference radius R = A / r0 and rho = a / R = a r0 / A
d_bar    d / (2 r0 R) = d / (2 A): fixed by the data, whatever the unknowns
F_bar    F / (G r0 R) (4.13), so the model force is F = G A F_bar(d_bar; J0, r0, rho)
=======  ===================================================================================

The forward model
    For one parameter set (J0, r0) the core follows **one** continuation path from the inflated
    sphere to the data's largest d_bar (:func:`membrane_cli.core.continuation.run_indentation`),
    with exact states at up to ``KNOTS`` = 32 displacements on the way (``profiles_at``: the
    data's own d_bar when there are that few, else 32 spread evenly in sqrt(d_bar) over them;
    each a warm solve the path lands on directly), and F_bar at the data's d_bar is a cubic
    spline of F_bar / d_bar over sqrt(d_bar) through those states (:func:`interpolate`), so the
    cost does not grow with the number of points.  Measured against exact states at tol 1e-8
    (six cases, 25 to 100 points): within 6e-5 at tol 1e-4 (2.7e-5 to 6e-5 where the data are
    the knots; 7.6e-7 to 3e-6 at tol 1e-5); a path of 25 to 100 points costs 0.34 to 0.9 s of
    CPU at tol 1e-4.  (The path's own rows alone no longer suffice: since the core's dense
    tables put rows only where a figure's chords need them, a spline through them was off by
    up to 8.6e-5 at any tolerance; a monotone PCHIP cubic is second-order, 4e-5 to 1e-4 even on
    the old denser rows.)  G only scales the force (F = G A F_bar), so it costs no path.

Residual and parameters
    The relative force residual r_i = F_model(d_i) / F_i - 1 over the points with d > 0 (a
    point at d = 0 has F = 0 by definition and carries no information), minimised by
    ``scipy.optimize.least_squares`` (trust-region reflective, bounds).  G is projected out
    (variable projection: for given (J0, r0) the best G is closed-form), so the optimizer works
    on the path parameters c = 2/(J0 - 1) and ln(r0 - 1) only (see :func:`to_internal` for why
    c), with a forward-difference Jacobian, one path per column.  Paths move smoothly with the
    parameters (forward differences of steps 1e-6 to 1e-4 agree to 1e-5).

Start
    A grid of coarse paths (tol 1e-3) over J0 and r0 within the model's domain, G by
    projection at each; the optimizer starts from the best point.

Outside the model's domain
    (rho > min(J0 - 1, 1), r0^2 >= J0 where the inflated sphere already fails, r0 beyond the
    inflation-pressure maximum under constant pressure) the model force is taken as 0, i.e.
    r_i = -1: the trust region rejects such a step.  A data point beyond the path's first
    terminal stop (or beyond where the path turns back in d) is compared with the force
    extrapolated linearly from the last two states, so the residual stays continuous while the
    stop moves past it, and it is *reported* (``points["beyond_stop"]``, a warning).

Uncertainty
    95% confidence intervals from the Jacobian at the optimum in (ln G, c, ln(r0 - 1)):
    cov = s^2 (J^T J)^-1 with the residual variance s^2 = sum r^2 / (n - p), Student t quantile
    with n - p degrees of freedom, mapped back to the parameters (so the intervals are
    asymmetric and stay in the domain; an interval of c reaching 0 is one of J0 without an upper
    end).  A parameter is reported as not identified when its interval is wider than its value
    (for r0, wider than r0 - 1, the inflation strain: r0 itself is never small), when it is
    correlated with another above 0.99, or when it ends at a search bound.

Identifiability, measured
    G and J0 are nearly interchangeable in F(d): to first order in the strain the Varga tension
    is 2 G (J0 + 1)/(J0 - 1) times the strain, and J0 shows only at second order.  With all
    three free their correlation is above 0.97 (mostly 0.99+) and the 95% interval of G at 1%
    noise on 25 points is +-24% or wider in every case tried (``benchmarks/fit_speed.py
    --identifiability``: 12 cases, both pressure modes); with J0 fixed it is +-0.6% to +-12%
    (+-29% for a barely inflated J0 = 1.3 membrane at constant pressure).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any

import numpy as np

from . import units
from .errors import SolverError, SpecError

#: unknowns per material, in result order
PARAMETERS: dict[str, tuple[str, ...]] = {"varga": ("G", "J0", "r0"), "neo-hookean": ("G", "r0")}
#: E_p formulas a failure is predicted for (energy failure depends on it, local failure not)
FORMULAS = ("corrected", "thesis")
#: exact states per path at most (the data's d, or evenly spaced over them; module docstring)
KNOTS = 32
#: collocation tolerance of the fit's paths (see the module docstring for the measurement)
DEFAULT_TOL = 1e-4
#: path tolerance of the fitted model's path to its first stop (its events at the fit's tol)
PREDICT_PATH_TOL = 1e-2
#: tolerance of the start grid's paths, and the largest inflation it tries
GRID_TOL = 1e-3
GRID_R0_MAX = 2.0
#: forward-difference step in ln(J0 - 1) and ln(r0 - 1)
FD_STEP = 1e-3
#: search bounds: J0 - 1 in [a/A, J0_MAX - 1] (J0 - 1 >= rho, 2.232), r0 - 1 >= R0_MIN_STRAIN.
#: J0 = 100 is an areal stretch of 100 before local failure, beyond any membrane; data that push
#: the fit there do not identify J0 (it says so), and the core's path to failure grows long with
#: J0 (J0 = 1e4: 1600 states, 25 s, measured)
J0_MAX = 100.0
R0_MIN_STRAIN = 1e-4
#: relative decrease of the cost below which the optimizer stops: with noise sigma the cost is
#: n sigma^2 / 2, so 1e-6 of it moves the parameters by far less than 1% of their interval (the
#: last steps before an xtol stop were 7 rejected trials, a path each); noise-free data, whose
#: cost falls by orders per step, still stop on xtol
FTOL = 1e-6
#: trials in a row without progress, within the forward-difference step of the best point,
#: that end the search (see _Objective.residual)
STALL_TRIALS = 3
#: most residual evaluations of the optimizer (each a path; the Jacobian costs one per
#: free path parameter more)
MAX_NFEV = 30
#: correlation above which two parameters are reported as not separated by the data
CORRELATION_LIMIT = 0.99


# --------------------------------------------------------------------------------------------
# data
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FitData:
    """A validated force-indentation curve in SI (m, N) and the units to report it in."""

    d: np.ndarray  # indentation, m, shape (n,), >= 0, strictly increasing
    F: np.ndarray  # force, N, shape (n,)
    a: float  # indenter radius, m
    A: float  # inflated radius r0 R, m
    length_unit: str
    force_unit: str

    @property
    def d_bar(self) -> np.ndarray:
        return self.d / (2.0 * self.A)

    @property
    def fitted(self) -> np.ndarray:
        """Mask of the points that enter the residual (d > 0)."""
        return self.d > 0.0

    def d_out(self, d_si):
        return units.length_from_si(d_si, self.length_unit)

    def F_out(self, F_si):
        return units.force_from_si(F_si, self.force_unit)


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def prepare_data(d: Sequence[float], F: Sequence[float], *, length_unit: str | None,
                 force_unit: str | None, indenter_radius: float | None,
                 inflated_radius: float | None, n_unknowns: int = 3,
                 d_name: str = "d", F_name: str = "F") -> FitData:
    """Validate a curve given in ``length_unit`` / ``force_unit`` and convert it to SI.

    Raises :class:`SpecError` (one line: the quantity, the rule, the value and its row, rows
    counted from 1 as in the data file after its header) for: units missing or unknown, a
    missing, non-positive or non-finite radius, an indenter not smaller than the membrane,
    NaN or inf anywhere, negative or non-increasing indentation, an indentation of the whole
    diameter, a non-positive force where d > 0, and fewer points (with d > 0) than unknowns.
    """
    lu = units.length_unit(length_unit, "length_unit")
    fu = units.force_unit(force_unit, "force_unit")
    radii = {}
    for name, v in (("indenter_radius", indenter_radius), ("inflated_radius", inflated_radius)):
        if v is None:
            raise SpecError(f"'{name}' is required (in the length unit, {lu})")
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise SpecError(f"'{name}' must be a number: {v!r}") from None
        if not math.isfinite(v) or v <= 0.0:
            raise SpecError(f"'{name}' must be a finite number > 0: {v!r}")
        radii[name] = v
    a, A = radii["indenter_radius"], radii["inflated_radius"]
    if a >= A:
        raise SpecError(f"'indenter_radius' must be < 'inflated_radius' (the indenter must be "
                        f"smaller than the membrane): {_fmt(a)} >= {_fmt(A)} {lu}")
    d = np.asarray(d, dtype=float).ravel()
    F = np.asarray(F, dtype=float).ravel()
    if d.size != F.size:
        raise SpecError(f"'{d_name}' and '{F_name}' must have the same length: {d.size} != {F.size}")
    for name, v in ((d_name, d), (F_name, F)):
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.argmax(bad))
            raise SpecError(f"'{name}' must be a finite number: {float(v[i])!r} in row {i + 1}")
    if d.size and (d < 0).any():
        i = int(np.argmax(d < 0))
        raise SpecError(f"'{d_name}' (indentation) must be >= 0: {_fmt(d[i])} in row {i + 1}")
    if d.size > 1 and (np.diff(d) <= 0).any():
        i = int(np.argmax(np.diff(d) <= 0)) + 1
        raise SpecError(f"'{d_name}' (indentation) must be strictly increasing: {_fmt(d[i])} in "
                        f"row {i + 1} after {_fmt(d[i - 1])}")
    if d.size and d[-1] >= 2.0 * A:
        raise SpecError(f"'{d_name}' (indentation) must be < 2 x inflated_radius = {_fmt(2 * A)} "
                        f"{lu}: {_fmt(d[-1])} in row {d.size}")
    pos = d > 0
    if (F[pos] <= 0).any():
        i = int(np.flatnonzero(pos & (F <= 0))[0])
        raise SpecError(f"'{F_name}' (force) must be > 0 where the indentation is > 0 (the fit "
                        f"divides by it): {_fmt(F[i])} in row {i + 1}")
    n = int(pos.sum())
    if n < n_unknowns:
        raise SpecError(f"the data must have at least as many points with {d_name} > 0 as "
                        f"unknowns ({n_unknowns}): {n}")
    return FitData(d=units.length_to_si(d, lu), F=units.force_to_si(F, fu),
                   a=units.length_to_si(a, lu), A=units.length_to_si(A, lu),
                   length_unit=lu, force_unit=fu)


@dataclass(frozen=True)
class CurveFile:
    """The two columns of a force-indentation file, as read (the data's units)."""

    path: str
    d: np.ndarray
    F: np.ndarray
    columns: tuple[str, ...]


def read_curve(path, d_column: str = "d", F_column: str = "F") -> CurveFile:
    """Read the indentation and force columns of a CSV file (lines starting with ``#`` are
    comments; other columns are ignored).

    Raises :class:`SpecError` with one line for a missing or unreadable file, a missing column
    (naming the columns there are), and a cell that is not a number (its data row, from 1).
    Empty cells are read as NaN and rejected by :func:`prepare_data`.
    """
    import csv
    from pathlib import Path

    p = Path(path)
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    except FileNotFoundError:
        raise SpecError(f"'data' file not found: {str(p)!r}") from None
    except IsADirectoryError:
        raise SpecError(f"'data' must be a CSV file, not a folder: {str(p)!r}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"'data' file cannot be read: {str(p)!r}: {exc}") from None
    try:
        rows = list(csv.reader(lines))
    except csv.Error as exc:
        raise SpecError(f"'data' file is not valid CSV: {str(p)!r}: {exc}") from None
    if not rows:
        raise SpecError(f"'data' file has no header line: {str(p)!r}")
    header = [h.strip() for h in rows[0]]
    idx = {}
    for opt, name in (("d_column", d_column), ("F_column", F_column)):
        if name not in header:
            raise SpecError(f"'{opt}' must name a column of {p.name} (columns: "
                            f"{', '.join(header)}): {name!r}")
        idx[opt] = header.index(name)
    out = {"d_column": [], "F_column": []}
    for i, row in enumerate(rows[1:], 1):
        for opt, name in (("d_column", d_column), ("F_column", F_column)):
            j = idx[opt]
            cell = row[j].strip() if j < len(row) else ""
            if cell == "" or cell.lower() in ("nan", "na", "null"):
                out[opt].append(math.nan)
                continue
            try:
                out[opt].append(float(cell))
            except ValueError:
                raise SpecError(f"'{name}' must be a number: {cell!r} in row {i} of {p.name}") from None
    return CurveFile(str(p), np.array(out["d_column"], dtype=float),
                     np.array(out["F_column"], dtype=float), tuple(header))


def check_fix(fix: Mapping[str, float] | None, material: str, a_over_A: float) -> dict[str, float]:
    """Validate the fixed parameters (names of :data:`PARAMETERS`, values in the domain)."""
    names = PARAMETERS[material]
    out: dict[str, float] = {}
    for k, v in dict(fix or {}).items():
        if k not in names:
            raise SpecError(f"'fix' names a parameter of the {material} fit ({', '.join(names)}): {k!r}")
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise SpecError(f"'fix' {k} must be a number: {v!r}") from None
        if not math.isfinite(v):
            raise SpecError(f"'fix' {k} must be a finite number: {v!r}")
        if k == "G" and v <= 0:
            raise SpecError(f"'fix' G must be > 0 (N/m): {_fmt(v)}")
        if k in ("J0", "r0") and v <= 1:
            raise SpecError(f"'fix' {k} must be > 1: {_fmt(v)}")
        if k == "r0" and a_over_A * v > 1:
            raise SpecError(f"'fix' r0 must be <= inflated_radius / indenter_radius = "
                            f"{_fmt(1 / a_over_A)} (rho = a r0 / A <= 1): {_fmt(v)}")
        out[k] = v
    if len(out) >= len(names):
        raise SpecError(f"'fix' must leave at least one parameter free: {', '.join(out)}")
    return out


# --------------------------------------------------------------------------------------------
# forward model
# --------------------------------------------------------------------------------------------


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


def _monotone_rows(rows: Sequence[Mapping[str, Any]]) -> list:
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

    mono = _monotone_rows(rows)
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
        from .core.penetration import rho_max

        if rho > rho_max(J0):
            return f"rho = {rho:.6g} > min(J0 - 1, 1) for J0 = {J0:.6g}"
        if r0 * r0 >= J0:
            return f"r0^2 = {r0 * r0:.6g} >= J0 = {J0:.6g}: the inflated sphere already fails"
        if pressure == "constant":
            from .core.critical import pressure_maximum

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
        from .core.continuation import run_indentation
        from .core.materials import make_material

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
            cur = Curve(F, beyond, reach, res.stop, _monotone_rows(res.rows),
                        message=res.stop.message)
        if len(self._cache) > 256:  # (a fit takes 30 to 60 paths)
            self._cache.clear()
        self._cache[key] = cur
        return cur


# --------------------------------------------------------------------------------------------
# parameters
# --------------------------------------------------------------------------------------------


#: the fit's variable for each parameter (for the result's ``optimizer.variables``)
VARIABLES = {"G": "ln(G)", "J0": "c = 2/(J0 - 1)", "r0": "ln(r0 - 1)"}


def to_internal(name: str, value: float) -> float:
    """The fit's variable: ln G, c = 2 / (J0 - 1), ln(r0 - 1).

    c because the Varga energy is affine in it: w = G [2(lam + mu) - 4 - 2 ln J +
    c (J - 1 - ln J)] (2.117 with J0 = 1 + 2/c), so the model is close to linear in c and
    Gauss-Newton steps along the G-J0 valley land (in ln(J0 - 1) the optimizer crawled along it:
    22 residual evaluations instead of 7, measured).  c -> 0 is J0 -> infinity, a finite limit
    of the material, so an interval of c reaching 0 is one of J0 without an upper end.
    """
    if name == "G":
        return math.log(value)
    if name == "J0":
        return 2.0 / (value - 1.0)
    return math.log(value - 1.0)


def from_internal(name: str, z: float) -> float:
    if name == "J0":
        return 1.0 + 2.0 / z if z > 0 else math.inf
    if not math.isfinite(z) or abs(z) > 700.0:  # exp overflows: an unbounded interval
        return (math.inf if z > 0 else (0.0 if name == "G" else 1.0))
    return math.exp(z) if name == "G" else 1.0 + math.exp(z)


def interval(name: str, z: float, half: float) -> list[float]:
    """The parameter interval of the fit-variable interval z +- half (J0 decreases with c)."""
    a, b = from_internal(name, z - half), from_internal(name, z + half)
    return [min(a, b), max(a, b)]


def fd_scale(name: str, z: float) -> float:
    """Size of the fit variable the forward difference is relative to."""
    return max(abs(z), 1e-2) if name == "J0" else 1.0


@dataclass
class FitResult:
    """What a fit produced; :meth:`as_dict` is the issue's JSON (without run_dir and status)."""

    material: str
    pressure: str
    length_unit: str
    force_unit: str
    parameters: dict[str, dict[str, Any]]
    correlation: dict[str, dict[str, float]]
    rms_relative_residual: float
    predicted_failure: dict[str, dict[str, Any]]
    warnings: list[str]
    points: dict[str, np.ndarray]  # d, F, F_model, residual, beyond_stop, fitted (data units)
    curve: dict[str, np.ndarray]  # d, F of the fitted model along its path (data units)
    stop: dict[str, Any]  # where the model's path over the data range ended
    timings: dict[str, float] = field(default_factory=dict)
    optimizer: dict[str, Any] = field(default_factory=dict)
    #: where the fitted model's path to its first terminal stop ended (the predicted failure's
    #: path): ``{"reason", "d", "message"}``; empty without a prediction
    prediction_stop: dict[str, Any] = field(default_factory=dict)

    def value(self, name: str) -> float:
        return float(self.parameters[name]["value"])

    def ci95(self, name: str) -> tuple[float, float]:
        lo, hi = self.parameters[name]["ci95"]
        return float(lo), float(hi)

    def as_dict(self) -> dict[str, Any]:
        return {
            "material": self.material, "pressure": self.pressure,
            "length_unit": self.length_unit, "force_unit": self.force_unit,
            "parameters": self.parameters, "correlation": self.correlation,
            "rms_relative_residual": self.rms_relative_residual,
            "predicted_failure": self.predicted_failure, "warnings": list(self.warnings),
            "n_points": int(self.points["d"].size),
            "n_beyond_stop": int(np.sum(self.points["beyond_stop"])),
            "model_stop": self.stop, "prediction_stop": self.prediction_stop,
            "timings": self.timings, "optimizer": self.optimizer,
        }


class _Stalled(Exception):
    """Raised by :meth:`_Objective.residual` to end a search that no longer makes progress."""


class _Objective:
    """The relative force misfit as a function of the path parameters z (ln(J0 - 1),
    ln(r0 - 1), whichever are free), with G projected out.

    G only scales the model force, so for given (J0, r0) the best G is closed-form (variable
    projection, Golub and Pereyra): with q_i = A F_bar_i / F_i, G* = sum q / sum q^2.  The
    optimizer then works on the projected residual r(z) = G*(z) q(z) - 1, which removes the
    long curved valley G ~ J0^0.2 (the fit of all three at once took 100 paths noise-free,
    this one 23; measured).
    """

    def __init__(self, model: ForwardModel, data: FitData, path_free: Sequence[str],
                 fixed: Mapping[str, float], upper: np.ndarray):
        self.model, self.data = model, data
        self.path_free, self.fixed = tuple(path_free), dict(fixed)
        self.mask = data.fitted
        # q_i = A F_bar_i / F_i: the model force per unit G over the measured force
        self.scale = data.A / np.where(self.mask, data.F, 1.0)
        self.upper = upper
        self.best: tuple[float, np.ndarray] | None = None  # (cost, z) of the optimizer's best trial
        self.stalled = 0
        self.n_jac = 0

    def values(self, z) -> dict[str, float]:
        v = dict(self.fixed)
        for name, zi in zip(self.path_free, z):
            v[name] = from_internal(name, float(zi))
        return v

    def curve(self, z, tol=None) -> Curve:
        v = self.values(z)
        return self.model(v.get("J0"), v["r0"], tol)

    def q(self, cur: Curve) -> np.ndarray:
        return (cur.F_bar * self.scale)[self.mask]

    def G_of(self, q) -> float:
        """G: fixed, or the best G for this curve (variable projection)."""
        if "G" in self.fixed:
            return self.fixed["G"]
        s = float(np.dot(q, q))
        return float(np.sum(q) / s) if s > 0 else math.nan

    def _residual(self, z) -> np.ndarray:
        q = self.q(self.curve(z))
        G = self.G_of(q)
        return (G * q - 1.0) if math.isfinite(G) else -np.ones_like(q)

    def residual(self, z) -> np.ndarray:
        """The optimizer's residual; raises :class:`_Stalled` after ``STALL_TRIALS`` trials in a
        row that lower the best cost by less than 1e-9 of it, all closer to the best point than
        the forward-difference step.  There the Jacobian (error ~ the step) no longer resolves
        the cost, and the trust region would only keep shrinking, a path per trial (10 such
        trials ended a constant-pressure fit before, measured)."""
        z = np.asarray(z, dtype=float)
        r = self._residual(z)
        cost = 0.5 * float(np.dot(r, r))
        if self.best is None or cost < self.best[0] * (1 - 1e-9):
            self.best, self.stalled = (cost, z.copy()), 0
        else:
            near = np.all(np.abs(z - self.best[1]) <= FD_STEP * np.array(
                [fd_scale(n, v) for n, v in zip(self.path_free, self.best[1])]))
            self.stalled = self.stalled + 1 if near else 0
            if self.stalled >= STALL_TRIALS:
                raise _Stalled()
        return r

    def _step(self, z, k) -> float:
        h = FD_STEP * fd_scale(self.path_free[k], z[k])
        return h if z[k] + h <= self.upper[k] else -h

    def jacobian(self, z) -> np.ndarray:
        """Forward differences of the projected residual (each column one path)."""
        self.n_jac += 1
        z = np.asarray(z, dtype=float)
        r = self._residual(z)
        J = np.empty((r.size, len(self.path_free)))
        for k in range(len(self.path_free)):
            h = self._step(z, k)
            zp = z.copy()
            zp[k] += h
            J[:, k] = (self._residual(zp) - r) / h
        return J

    def full_jacobian(self, z, free: Sequence[str]) -> np.ndarray:
        """Jacobian of r = G q(z) - 1 in (ln G, z) at G = G*(z), the free parameters in the
        order of ``free``: the one the confidence intervals need.  The paths are the ones
        :meth:`jacobian` followed at the same z (cached)."""
        z = np.asarray(z, dtype=float)
        q = self.q(self.curve(z))
        G = self.G_of(q)
        J = np.empty((q.size, len(free)))
        for c, name in enumerate(free):
            if name == "G":
                J[:, c] = G * q  # dr/d(ln G) = F_model / F
                continue
            k = self.path_free.index(name)
            h = self._step(z, k)
            zp = z.copy()
            zp[k] += h
            J[:, c] = G * (self.q(self.curve(zp)) - q) / h
        return J


def _t975(dof: int) -> float:
    from scipy.stats import t

    return float(t.ppf(0.975, dof)) if dof > 0 else math.nan


def _covariance(J: np.ndarray) -> np.ndarray:
    """(J^T J)^-1 by SVD; directions with singular values below 1e-10 of the largest get an
    infinite variance (the data do not determine them)."""
    U, s, Vt = np.linalg.svd(J, full_matrices=False)
    p = Vt.shape[1]
    if s.size == 0 or s[0] == 0:
        return np.full((p, p), math.inf)
    inv = np.where(s > 1e-10 * s[0], 1.0 / np.where(s > 0, s, 1.0) ** 2, math.inf)
    V = Vt.T
    with np.errstate(invalid="ignore"):
        cov = (V * inv) @ V.T
        # an infinite direction with a zero component leaves that entry finite (0 * inf -> nan)
        for k in np.flatnonzero(~np.isfinite(inv)):
            big = np.abs(V[:, k]) > 1e-8
            cov[np.ix_(big, big)] = math.inf
        cov[np.isnan(cov)] = 0.0
    return cov


def _grid_start(obj: _Objective, lower: np.ndarray, upper: np.ndarray, on_progress) -> np.ndarray:
    """A start from a grid of coarse paths (tol ``GRID_TOL``, about half a fit path's cost), G
    at each by variable projection: J0 in {3, 10, 30} (or the fixed J0) times r0 at 0.2, 0.5
    and 0.85 of its range up to ``GRID_R0_MAX`` (or the fixed r0).  Returns the start z."""
    free = obj.path_free
    model = obj.model
    varga = model.material == "varga"

    def r0_top(J0):
        # largest r0 the core can follow for this J0 (model_domain's rules), and rho <= 1
        top = 1.0 / model.a_over_A
        if varga:
            top = min(top, math.sqrt(J0))
            if model.pressure == "constant":
                from .core.critical import pressure_maximum

                top = min(top, pressure_maximum(J0)[0])
        return top

    tried: list[tuple[float, float | None, float, float]] = []  # (cost, J0, r0, G)

    def score(J0, r0):
        cur = model(J0, r0, GRID_TOL)
        q = obj.q(cur)
        G = obj.G_of(q)
        cost = math.inf
        if cur.defined and math.isfinite(G) and G > 0:
            cost = float(np.sum((G * q - 1.0) ** 2))
        tried.append((cost, J0, r0, G))
        if on_progress:
            on_progress(f"start: J0 = {J0}, r0 = {r0:.5g}: sum of squares {cost:.4g}")
        return cost

    J0s = [obj.fixed["J0"]] if "J0" in obj.fixed else ([3.0, 10.0, 30.0] if varga else [None])
    for J0 in J0s:
        if "r0" in obj.fixed:
            r0s = [obj.fixed["r0"]]
        else:
            # an inflation beyond r0 = 2 (stretch 100%) is possible, but no place to start
            top = min(r0_top(J0 if varga else math.inf), GRID_R0_MAX)
            r0s = [1.0 + (top - 1.0) * f for f in (0.2, 0.5, 0.85)]
        for r0 in r0s:
            if J0 is None or model_domain(model.material, model.pressure, J0, r0,
                                          model.a_over_A * r0) == "":
                score(J0, r0)
    if "r0" in obj.fixed and "J0" in free:
        r0 = obj.fixed["r0"]
        for J0 in (1.5 * r0 * r0, 100.0):
            if not model_domain(model.material, model.pressure, J0, r0, model.a_over_A * r0):
                score(J0, r0)
    best = min(tried, key=lambda t: t[0]) if tried else (math.inf, None, None, None)
    cost, J0, r0, _ = best
    if not math.isfinite(cost):
        raise SolverError("no start point of the fit lets the model reach the data (every "
                        "trial is outside the model's domain or fails to solve)")
    vals = {"J0": J0, "r0": r0}
    z = np.zeros(len(free))
    for k, n in enumerate(free):
        z[k] = min(max(to_internal(n, vals[n]), lower[k] + 1e-9), upper[k] - 1e-9)
    return z


def fit(data: FitData, *, material: str = "varga", pressure: str = "volume",
        fix: Mapping[str, float] | None = None, tol: float = DEFAULT_TOL,
        start: Mapping[str, float] | None = None, predict: bool = True,
        on_progress: Callable[[str], None] | None = None) -> FitResult:
    """Fit G (and J0, r0, unless fixed) to a validated curve (:func:`prepare_data`).

    Parameters
    ----------
    data : FitData
    material : {"varga", "neo-hookean"}
    pressure : {"volume", "constant"}
    fix : mapping, optional
        Parameters held at the given value (``{"J0": 15}``).
    tol : float
        Collocation tolerance of the model's paths.
    start : mapping, optional
        Start values of the free parameters (skips the start grid).
    predict : bool
        Follow the fitted model to its first terminal stop and report the predicted failure.

    Returns
    -------
    FitResult
    """
    from scipy.optimize import least_squares

    t_start = time.perf_counter()
    cpu_start = time.process_time()
    if material not in PARAMETERS:
        raise SpecError(f"'material' must be one of {', '.join(PARAMETERS)}: {material!r}")
    if pressure not in ("volume", "constant"):
        raise SpecError(f"'pressure' must be one of volume, constant: {pressure!r}")
    a_over_A = data.a / data.A
    fixed = check_fix(fix, material, a_over_A)
    names = PARAMETERS[material]
    free = [n for n in names if n not in fixed]
    n_fit = int(data.fitted.sum())
    if n_fit < len(free):
        raise SpecError(f"the data must have at least as many points with d > 0 as unknowns "
                        f"({len(free)}): {n_fit}")
    model = ForwardModel(data.d_bar, a_over_A, material=material, pressure=pressure, tol=tol)
    path_free = [n for n in free if n != "G"]
    lower, upper = [], []
    for n in path_free:
        if n == "J0":  # J0 - 1 >= rho = a r0 / A > a / A, and J0 > r0^2
            bottom = a_over_A
            if "r0" in fixed:
                bottom = max(a_over_A * fixed["r0"], fixed["r0"] ** 2 - 1.0) * (1 + 1e-6)
            # in c = 2 / (J0 - 1): J0 <= J0_MAX and J0 - 1 >= bottom
            lower.append(2.0 / (J0_MAX - 1.0)), upper.append(2.0 / bottom)
        else:  # r0: rho = a r0 / A <= min(J0 - 1, 1), r0^2 < J0, below the pressure maximum
            top = 1.0 / a_over_A
            if "J0" in fixed:
                J0f = fixed["J0"]
                top = min(top, math.sqrt(J0f), (J0f - 1.0) / a_over_A)
                if pressure == "constant":
                    from .core.critical import pressure_maximum

                    top = min(top, pressure_maximum(J0f)[0])
                top = 1.0 + (top - 1.0) * (1 - 1e-6)
            lower.append(math.log(R0_MIN_STRAIN)), upper.append(math.log(top - 1.0))
    lower, upper = np.array(lower), np.array(upper)
    obj = _Objective(model, data, path_free, fixed, upper)
    warnings: list[str] = []

    t0 = time.perf_counter()
    sol = None
    if not path_free:
        z = np.zeros(0)
    else:
        if start:
            z0 = np.array([to_internal(n, float(start[n])) for n in path_free])
        else:
            z0 = _grid_start(obj, lower, upper, on_progress)
        n_paths_grid = model.n_paths
        if on_progress:
            on_progress("start: " + ", ".join(f"{n} = {from_internal(n, v):.6g}"
                                              for n, v in zip(path_free, z0)))
        z0 = np.minimum(np.maximum(z0, lower + 1e-9), upper - 1e-9)
        t_grid = time.perf_counter() - t0
        n_res = [0]

        def fun(zz):
            n_res[0] += 1
            return obj.residual(zz)

        try:
            sol = least_squares(fun, z0, jac=obj.jacobian, bounds=(lower, upper), method="trf",
                                x_scale=1.0, xtol=1e-8, ftol=FTOL, gtol=1e-8, max_nfev=MAX_NFEV)
        except _Stalled:
            sol = SimpleNamespace(
                x=obj.best[1], status=2, success=True, nfev=n_res[0], njev=None,
                message=f"no decrease of the cost in {STALL_TRIALS} trials closer to the best "
                        f"point than the forward-difference step: converged to its resolution")
        z = sol.x
    if sol is None:
        t_grid, n_paths_grid = 0.0, 0
    t_opt = time.perf_counter() - t0 - t_grid
    values = obj.values(z)
    cur = obj.curve(z)
    q = obj.q(cur)
    G = obj.G_of(q)
    values["G"] = G
    r = G * q - 1.0
    J = obj.full_jacobian(z, free)
    zfull = np.array([to_internal(n, values[n]) for n in free])
    n, p = r.size, len(free)
    dof = n - p
    s2 = float(np.dot(r, r) / dof) if dof > 0 else math.nan
    cov = s2 * _covariance(J) if dof > 0 else np.full((p, p), math.nan)
    sd = np.sqrt(np.abs(np.diag(cov)))
    tq = _t975(dof)
    if dof <= 0:
        warnings.append(f"{n} fitted points for {p} unknowns: no residual variance, so no "
                        f"confidence intervals")

    parameters: dict[str, dict[str, Any]] = {}
    for name in names:
        unit = units.MODULUS_UNIT if name == "G" else ""
        if name in fixed:
            parameters[name] = {"value": fixed[name], "ci95": [fixed[name], fixed[name]],
                                "unit": unit, "fixed": True}
            continue
        k = free.index(name)
        lo, hi = interval(name, zfull[k], tq * sd[k]) if math.isfinite(tq) else (math.nan, math.nan)
        parameters[name] = {"value": values[name], "ci95": [lo, hi], "unit": unit, "fixed": False}
    R = data.A / values["r0"]
    r0_lo, r0_hi = parameters["r0"]["ci95"]
    parameters["R"] = {"value": data.d_out(R), "unit": data.length_unit,
                       "ci95": [data.d_out(data.A / r0_hi) if r0_hi else math.nan,
                                data.d_out(data.A / r0_lo) if r0_lo else math.nan]}
    parameters["rho"] = {"value": a_over_A * values["r0"], "unit": ""}

    # correlation of the parameters: that of the fit variables, to first order, up to the sign
    # of each map's slope (c = 2/(J0 - 1) decreases with J0; the logarithms increase)
    corr: dict[str, dict[str, float]] = {}
    sign = np.array([-1.0 if n == "J0" else 1.0 for n in free])
    with np.errstate(invalid="ignore", divide="ignore"):
        C = cov / np.outer(sd, sd) * np.outer(sign, sign)
    for i, a in enumerate(free):
        corr[a] = {}
        for j, b in enumerate(free):
            c = 1.0 if i == j else float(C[i, j])
            corr[a][b] = c if math.isfinite(c) else math.nan

    # identifiability
    for k, name in enumerate(free):
        lo, hi = parameters[name]["ci95"]
        v = values[name]
        ref, what = (v - 1.0, "r0 - 1 (the inflation strain)") if name == "r0" else (v, "its value")
        kp = path_free.index(name) if name in path_free else None
        if kp is not None and (z[kp] <= lower[kp] + 1e-6 or z[kp] >= upper[kp] - 1e-6):
            warnings.append(f"{name} is not identified by the data: the fit ended at the bound "
                            f"{name} = {v:.6g} of its search range")
        elif math.isfinite(tq) and not (hi - lo <= ref):
            warnings.append(f"{name} is not identified by the data: its 95% interval "
                            f"[{lo:.4g}, {hi:.4g}] is wider than {what}")
    for i in range(p):
        for j in range(i + 1, p):
            c = corr[free[i]][free[j]]
            if math.isfinite(c) and abs(c) > CORRELATION_LIMIT:
                warnings.append(f"{free[i]} and {free[j]} are not separated by the data: their "
                                f"correlation is {c:.4f} (|c| > {CORRELATION_LIMIT})")
    if sol is not None and not sol.success:
        warnings.append(f"the optimizer stopped without converging: {sol.message}")

    # points, beyond the model's reach
    fitted = data.fitted
    F_model = G * data.A * cur.F_bar
    resid = np.full(data.d.size, math.nan)
    resid[fitted] = r
    beyond = cur.beyond & fitted
    stop = cur.stop
    stop_info = {"reason": stop.reason if stop else "outside_domain",
                 "d": data.d_out(2.0 * data.A * stop.d_bar) if stop else math.nan,
                 "message": cur.message}
    if beyond.any():
        d_b = data.d_out(data.d[beyond])
        warnings.append(
            f"{int(beyond.sum())} data point(s) (d = {d_b.min():.4g} to {d_b.max():.4g} "
            f"{data.length_unit}) lie beyond the fitted model's reach (its path ends with "
            f"'{stop_info['reason']}' at d = {data.d_out(2 * data.A * cur.reach):.4g} "
            f"{data.length_unit}); their residuals compare with the force extrapolated "
            f"linearly from there")
    n_zero = int((~fitted).sum())
    if n_zero:
        warnings.append(f"{n_zero} point(s) at d = 0 carry no information (F = 0 there by "
                        f"definition) and are not fitted")
    points = {"d": data.d_out(data.d), "F": data.F_out(data.F), "F_model": data.F_out(F_model),
              "residual": resid, "beyond_stop": beyond, "fitted": fitted}

    # predicted failure: the fitted model followed to its first terminal stop
    t0 = time.perf_counter()
    predicted: dict[str, dict[str, Any]] = {}
    prediction_stop: dict[str, Any] = {}
    curve_rows = cur.rows
    if predict and material == "varga":  # (the neo-Hookean material has no failure criterion:
        # its path to a stop, often the support, would only cost time)
        # events located at the fit's tol, the path between them at PREDICT_PATH_TOL (as the
        # failure map): past wrinkling towards the support a path at tol 1e-4 took 44 s of CPU,
        # at 1e-2 1.1 s, to the same stop (measured); the curve keeps the data path's rows
        full = model.run(values.get("J0"), values["r0"], until=None, dense=True,
                         path_tol=max(PREDICT_PATH_TOL, tol))
        top = float(cur.rows[-1]["d_bar"]) if cur.rows else 0.0
        curve_rows = list(cur.rows) + [r for r in _monotone_rows(full.rows)
                                       if float(r["d_bar"]) > top]
        predicted = predicted_failure(full, data, G, material)
        prediction_stop = {"reason": full.stop.reason,
                           "d": data.d_out(2.0 * data.A * full.stop.d_bar),
                           "message": full.stop.message}
        if full.stop.reason == "solver_failure":
            warnings.append(
                f"the fitted model's path to its first stop ended in a solver failure at d = "
                f"{prediction_stop['d']:.4g} {data.length_unit} ({full.stop.message}); a failure "
                f"not met before it is unknown")
        d_last = float(data.d[-1])
        lu = data.length_unit
        for formula, pf in predicted.items():
            if pf["d"] is None:
                continue
            d_fail = units.length_to_si(pf["d"], lu)
            d_reach = units.length_to_si(pf["d_reach"], lu)
            if d_reach > d_fail * (1 + 1e-6) + 1e-30:
                # the path turned back in d before failing: the fold is the largest indentation
                warnings.append(
                    f"the fitted model's path turns back in d at d = {pf['d_reach']:.4g} {lu} (no "
                    f"state at a larger d on this branch) and meets {pf['mode']} failure "
                    f"({formula} E_p) on the way back, at d = {pf['d']:.4g} {lu}")
            elif d_fail < d_last * (1 - 1e-9):
                warnings.append(
                    f"the fitted model predicts {pf['mode']} failure ({formula} E_p) at d = "
                    f"{pf['d']:.4g} {lu}"
                    + (" (already before indentation)" if pf["before_indentation"] else "")
                    + f", before the data's last point d = {data.d_out(d_last):.4g} {lu}, which "
                    f"the membrane survived")
    t_pred = time.perf_counter() - t0
    curve = {"d": data.d_out(2.0 * data.A * np.array([float(x["d_bar"]) for x in curve_rows])),
             "F": data.F_out(G * data.A * np.array([float(x["F_bar"]) for x in curve_rows]))}
    n_opt = model.n_paths - n_paths_grid
    timings = {"total_s": time.perf_counter() - t_start,
               "cpu_s": time.process_time() - cpu_start, "start_s": t_grid,
               "optimize_s": t_opt, "predict_s": t_pred, "n_paths": model.n_paths,
               "n_paths_start": n_paths_grid,
               "path_s_mean": model.path_time / max(model.n_paths, 1)}
    optimizer = {"status": int(sol.status) if sol else 0,
                 "message": str(sol.message) if sol else "G in closed form (J0 and r0 fixed)",
                 "nfev": int(sol.nfev) if sol else 0, "njev": obj.n_jac,
                 "n_paths": n_opt, "cost": float(np.dot(r, r) / 2), "tol": tol,
                 "fd_step": FD_STEP, "variables": [VARIABLES[n] for n in free]}
    rms = float(np.sqrt(np.mean(r * r))) if r.size else math.nan
    return FitResult(material=material, pressure=pressure, length_unit=data.length_unit,
                     force_unit=data.force_unit, parameters=parameters, correlation=corr,
                     rms_relative_residual=rms, predicted_failure=predicted, warnings=warnings,
                     points=points, curve=curve, stop=stop_info, timings=timings,
                     prediction_stop=prediction_stop,
                     optimizer=optimizer)


def _reach_before(rows: Sequence[Mapping[str, Any]], tag: str) -> float:
    """Largest d_bar of the path up to the first row whose event names ``tag`` (all rows if none)."""
    top = 0.0
    for r in rows:
        top = max(top, float(r["d_bar"]))
        if tag and tag in str(r.get("event") or "").split(";"):
            break
    return top


def predicted_failure(result, data: FitData, G: float, material: str) -> dict[str, dict[str, Any]]:
    """Failure of the fitted model under each E_p formula, in the data's units.

    The core's governing failure (:attr:`IndentResult.failure`, the rule of ``membrane indent``
    and the failure map): the first of local failure (formula-independent) and energy failure
    under that formula, ``mode`` ``local`` or ``energy``; ``none`` when the path ends (wrinkling,
    contact loss, bottoming out) before either, ``unknown`` after a solver failure; ``d`` and
    ``F`` None then, and ``stop`` says where the path ended.  ``d_reach`` is the largest
    indentation of the path before the failure: larger than ``d`` when the path turns back in d
    (a fold, past which this branch has no state at a larger d) and fails on the way back.
    """
    if material != "varga":
        return {}
    out = {}
    stop = result.stop
    for formula, gov in result.failure.items():
        mode, d_bar = gov["mode"], gov["d_bar"]
        ev, tag = None, ""
        if mode == "local":
            ev, tag = next(e for e in result.events if e.kind == "local_failure"), "local_failure"
        elif mode == "energy":
            ev = next(e for e in result.events if e.kind == "energy_failure" and e.formula == formula)
            tag = f"energy_failure:{formula}"
        reach = _reach_before(result.rows, tag)
        rec: dict[str, Any] = {"mode": mode, "d": None, "F": None, "d_bar": d_bar, "F_bar": None,
                               "before_indentation": bool(ev is not None and ev.before_indentation),
                               "d_reach": data.d_out(2.0 * data.A * reach), "stop": stop.reason}
        if ev is not None:
            F_bar = float(ev.row.get("F_bar", math.nan)) if ev.row else math.nan
            rec.update(d=data.d_out(2.0 * data.A * d_bar), F=data.F_out(G * data.A * F_bar),
                       F_bar=F_bar)
        else:
            rec["message"] = (f"no failure criterion is met before the path ends with "
                              f"'{stop.reason}' at d/(2 r0) = {stop.d_bar:.6g}: {stop.message}")
        out[formula] = rec
    return out


def synthetic_curve(d_bar: Sequence[float], *, J0: float | None, r0: float, rho: float,
                    material: str = "varga", pressure: str = "volume",
                    tol: float = 1e-8) -> np.ndarray:
    """F_bar of the core at exactly the given d_bar (one path, an exact state at each point
    via ``profiles_at``, independent of the fit's interpolation): for synthetic test data.
    Raises ValueError if the path stops before the last point."""
    from .core.continuation import run_indentation
    from .core.materials import make_material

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
