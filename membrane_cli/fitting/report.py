"""The fit's report: the result object, the uncertainty at the optimum, the warnings on it.

Uncertainty
    95% confidence intervals from the Jacobian at the optimum in (ln G, c, ln(r0 - 1)):
    cov = s^2 (J^T J)^-1 with the residual variance s^2 = sum r^2 / (n - p), Student t quantile
    with n - p degrees of freedom, mapped back to the parameters (so the intervals are
    asymmetric and stay in the domain; an interval of c reaching 0 is one of J0 without an upper
    end).  A parameter is reported as not identified when its interval is wider than its value
    (for r0, wider than r0 - 1, the inflation strain: r0 itself is never small), when it is
    correlated with another above ``CORRELATION_LIMIT``, or when it ends at a search bound.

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
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from membrane_cli import units

from .data import PARAMETERS, FitData
from .model import Curve
from .search import Objective, interval, to_internal

#: correlation above which two parameters are reported as not separated by the data
CORRELATION_LIMIT = 0.99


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

    def __repr__(self) -> str:
        """One line a notebook can read: each fitted parameter with its 95 % interval (fixed
        ones marked), the residual, the points, the predicted failure per E_p formula (the
        dataclass's own repr printed every point and curve array: 6,000 characters)."""
        parts = []
        for name in ("G", "J0", "r0"):
            p = self.parameters.get(name)
            if not p:
                continue
            unit = f" {p['unit']}" if p.get("unit") else ""
            if p.get("fixed"):
                parts.append(f"{name} = {p['value']:.6g}{unit} (fixed)")
            else:
                lo, hi = p["ci95"]
                parts.append(f"{name} = {p['value']:.6g}{unit} [{lo:.4g}, {hi:.4g}]")
        fails = []
        for formula, f in (self.predicted_failure or {}).items():
            if f and f.get("mode") and f.get("before_indentation"):
                fails.append(f"{formula}: {f['mode']} already at inflation")
            elif f and f.get("mode"):
                fails.append(f"{formula}: {f['mode']} at d = {f.get('d', float('nan')):.4g} {self.length_unit}")
        n = int(np.asarray(self.points.get("d", ())).size)
        out = (f"FitResult({self.material}, {self.pressure}; " + ", ".join(parts)
               + f"; rms {self.rms_relative_residual:.3g} over {n} points")
        if fails:
            out += "; failure " + ", ".join(fails)
        if self.warnings:
            out += f"; {len(self.warnings)} warning(s)"
        return out + ")"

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


@dataclass
class Estimate:
    """The fitted model at the optimum and what the data say about its parameters."""

    values: dict[str, float]  # every parameter at the optimum (G included)
    curve: Curve  # the model at the data's d_bar
    G: float
    r: np.ndarray  # relative force residuals of the fitted points
    parameters: dict[str, dict[str, Any]]  # FitResult.parameters
    correlation: dict[str, dict[str, float]]
    tq: float  # Student t quantile (NaN without residual degrees of freedom)
    warnings: list[str] = field(default_factory=list)


def estimate(obj: Objective, z: np.ndarray, free: Sequence[str]) -> Estimate:
    """Values, 95% intervals and correlations at the optimum ``z`` (module docstring)."""
    values = obj.values(z)
    cur = obj.curve(z)
    q = obj.q(cur)
    G = obj.G_of(q)
    values["G"] = G
    r = G * q - 1.0
    J = obj.full_jacobian(z, free)
    if not np.all(np.isfinite(J)) or not np.all(np.isfinite(r)):
        # the model's forces at the data's displacements are undefined (no path reaches them):
        # no estimate can be reported, and an SVD of it would not converge
        from membrane_cli.errors import SolverError

        raise SolverError(f"the model's force at the data's indentations is undefined at the optimum "
                          f"({', '.join(f'{k} = {v:.6g}' for k, v in values.items())}): "
                          f"{cur.message or 'no path reached them'}")
    zfull = np.array([to_internal(n, values[n]) for n in free])
    n, p = r.size, len(free)
    dof = n - p
    s2 = float(np.dot(r, r) / dof) if dof > 0 else math.nan
    cov = s2 * _covariance(J) if dof > 0 else np.full((p, p), math.nan)
    sd = np.sqrt(np.abs(np.diag(cov)))
    tq = _t975(dof)
    warnings = []
    if dof <= 0:
        warnings.append(f"{n} fitted points for {p} unknowns: no residual variance, so no "
                        f"confidence intervals")
    parameters = _parameter_table(obj, free, values, zfull, tq * sd, tq)
    return Estimate(values, cur, G, r, parameters, _correlation(cov, sd, free), tq, warnings)


def _parameter_table(obj: Objective, free: Sequence[str], values: Mapping[str, float],
                     zfull: np.ndarray, half: np.ndarray, tq: float) -> dict[str, dict[str, Any]]:
    """``FitResult.parameters``: each parameter's value, 95% interval (fit-variable interval
    zfull +- half mapped back), unit and whether it was fixed; then R = A / r0 and rho."""
    data, fixed = obj.data, obj.fixed
    parameters: dict[str, dict[str, Any]] = {}
    for name in PARAMETERS[obj.model.material]:
        unit = units.MODULUS_UNIT if name == "G" else ""
        if name in fixed:
            parameters[name] = {"value": fixed[name], "ci95": [fixed[name], fixed[name]],
                                "unit": unit, "fixed": True}
            continue
        k = free.index(name)
        lo, hi = interval(name, zfull[k], half[k]) if math.isfinite(tq) else (math.nan, math.nan)
        parameters[name] = {"value": values[name], "ci95": [lo, hi], "unit": unit, "fixed": False}
    R = data.A / values["r0"]
    r0_lo, r0_hi = parameters["r0"]["ci95"]
    parameters["R"] = {"value": data.d_out(R), "unit": data.length_unit,
                       "ci95": [data.d_out(data.A / r0_hi) if r0_hi else math.nan,
                                data.d_out(data.A / r0_lo) if r0_lo else math.nan]}
    parameters["rho"] = {"value": obj.model.a_over_A * values["r0"], "unit": ""}
    return parameters


def _correlation(cov: np.ndarray, sd: np.ndarray, free: Sequence[str]) -> dict[str, dict[str, float]]:
    """Correlation of the parameters: that of the fit variables, to first order, up to the sign
    of each map's slope (c = 2/(J0 - 1) decreases with J0; the logarithms increase)."""
    corr: dict[str, dict[str, float]] = {}
    sign = np.array([-1.0 if n == "J0" else 1.0 for n in free])
    with np.errstate(invalid="ignore", divide="ignore"):
        C = cov / np.outer(sd, sd) * np.outer(sign, sign)
    for i, a in enumerate(free):
        corr[a] = {}
        for j, b in enumerate(free):
            c = 1.0 if i == j else float(C[i, j])
            corr[a][b] = c if math.isfinite(c) else math.nan
    return corr


def identifiability_warnings(est: Estimate, free: Sequence[str], path_free: Sequence[str],
                             z: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> list[str]:
    """A parameter at a search bound, with an interval wider than its value (r0: than r0 - 1),
    or correlated with another above ``CORRELATION_LIMIT``: one warning each."""
    warnings = []
    for name in free:
        lo, hi = est.parameters[name]["ci95"]
        v = est.values[name]
        ref, what = (v - 1.0, "r0 - 1 (the inflation strain)") if name == "r0" else (v, "its value")
        kp = path_free.index(name) if name in path_free else None
        if kp is not None and (z[kp] <= lower[kp] + 1e-6 or z[kp] >= upper[kp] - 1e-6):
            warnings.append(f"{name} is not identified by the data: the fit ended at the bound "
                            f"{name} = {v:.6g} of its search range")
        elif math.isfinite(est.tq) and not (hi - lo <= ref):
            warnings.append(f"{name} is not identified by the data: its 95% interval "
                            f"[{lo:.4g}, {hi:.4g}] is wider than {what}")
    for i in range(len(free)):
        for j in range(i + 1, len(free)):
            c = est.correlation[free[i]][free[j]]
            if math.isfinite(c) and abs(c) > CORRELATION_LIMIT:
                warnings.append(f"{free[i]} and {free[j]} are not separated by the data: their "
                                f"correlation is {c:.4f} (|c| > {CORRELATION_LIMIT})")
    return warnings


def data_points(data: FitData, est: Estimate) -> tuple[dict, dict, list[str]]:
    """``(points, stop, warnings)``: the data with the fitted model's force and residual (data
    units), where the model's path over the data range ended, and warnings on points beyond
    its reach and on points at d = 0."""
    cur, fitted = est.curve, data.fitted
    F_model = est.G * data.A * cur.F_bar
    resid = np.full(data.d.size, math.nan)
    resid[fitted] = est.r
    beyond = cur.beyond & fitted
    stop = cur.stop
    stop_info = {"reason": stop.reason if stop else "outside_domain",
                 "d": data.d_out(2.0 * data.A * stop.d_bar) if stop else math.nan,
                 "message": cur.message}
    warnings = []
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
    return points, stop_info, warnings


def model_curve(data: FitData, rows: Sequence[Mapping[str, Any]], G: float) -> dict[str, np.ndarray]:
    """``FitResult.curve``: d and F of the fitted model along its path's rows (data units)."""
    return {"d": data.d_out(2.0 * data.A * np.array([float(x["d_bar"]) for x in rows])),
            "F": data.F_out(G * data.A * np.array([float(x["F_bar"]) for x in rows]))}
