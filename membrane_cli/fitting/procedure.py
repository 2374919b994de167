"""The fit as one procedure: validate, search, estimate, predict, report (:func:`fit`)."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping

import numpy as np

from membrane_cli.errors import SpecError

from .data import PARAMETERS, FitData, check_fix
from .model import DEFAULT_TOL, ForwardModel
from .predict import Prediction, follow_to_failure
from .report import FitResult, data_points, estimate, identifiability_warnings, model_curve
from .search import FD_STEP, VARIABLES, Objective, minimise, search_bounds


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
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    if material not in PARAMETERS:
        raise SpecError(f"'material' must be one of {', '.join(PARAMETERS)}: {material!r}")
    if pressure not in ("volume", "constant"):
        raise SpecError(f"'pressure' must be one of volume, constant: {pressure!r}")
    a_over_A = data.a / data.A
    fixed = check_fix(fix, material, a_over_A, pressure)
    free = [n for n in PARAMETERS[material] if n not in fixed]
    n_fit = int(data.fitted.sum())
    if n_fit < len(free):
        raise SpecError(f"the data must have at least as many points with d > 0 as unknowns "
                        f"({len(free)}): {n_fit}")
    model = ForwardModel(data.d_bar, a_over_A, material=material, pressure=pressure, tol=tol)
    path_free = [n for n in free if n != "G"]
    lower, upper = search_bounds(path_free, fixed, a_over_A, pressure)
    obj = Objective(model, data, path_free, fixed, upper)
    found = minimise(obj, lower, upper, start, on_progress)
    sol = found.sol

    est = estimate(obj, found.z, free)
    warnings = est.warnings + identifiability_warnings(est, free, path_free, found.z, lower, upper)
    if sol is not None and not sol.success:
        warnings.append(f"the optimizer stopped without converging: {sol.message}")
    points, stop_info, more = data_points(data, est)
    warnings += more

    t0 = time.perf_counter()
    pred = Prediction({}, {}, est.curve.rows)
    if predict and material == "varga":  # (the neo-Hookean material has no failure criterion:
        # its path to a stop, often the support, would only cost time)
        pred = follow_to_failure(model, data, est, tol)
    warnings += pred.warnings
    t_pred = time.perf_counter() - t0

    r = est.r
    timings = {"total_s": time.perf_counter() - t_start,
               "cpu_s": time.process_time() - cpu_start, "start_s": found.start_s,
               "optimize_s": found.optimize_s, "predict_s": t_pred, "n_paths": model.n_paths,
               "n_paths_start": found.n_paths_start,
               "path_s_mean": model.path_time / max(model.n_paths, 1)}
    optimizer = {"status": int(sol.status) if sol else 0,
                 "message": str(sol.message) if sol else "G in closed form (J0 and r0 fixed)",
                 "nfev": int(sol.nfev) if sol else 0, "njev": obj.n_jac,
                 "n_paths": model.n_paths - found.n_paths_start, "cost": float(np.dot(r, r) / 2),
                 "tol": tol, "fd_step": FD_STEP, "variables": [VARIABLES[n] for n in free]}
    rms = float(np.sqrt(np.mean(r * r))) if r.size else math.nan
    return FitResult(material=material, pressure=pressure, length_unit=data.length_unit,
                     force_unit=data.force_unit, parameters=est.parameters,
                     correlation=est.correlation, rms_relative_residual=rms,
                     predicted_failure=pred.failure, warnings=warnings, points=points,
                     curve=model_curve(data, pred.rows, est.G), stop=stop_info, timings=timings,
                     prediction_stop=pred.stop, optimizer=optimizer)
