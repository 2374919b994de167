"""``membrane fit DATA.csv``: G, J0 and r0 from a measured force-indentation curve (issue 15).

The numbers come from :func:`membrane_cli.fitting.fit`; this job writes them into the run folder
(the data's units throughout, G in N/m, pressures in Pa):

=========================  =================================================================
``tables/data.csv``        the two columns as read (``d``, ``F``)
``tables/fit_points.csv``  ``d``, ``F``, ``F_model``, ``residual`` (F_model / F - 1),
                           ``beyond_stop`` (past the fitted model's reach), ``fitted`` (d > 0)
``tables/fit_curve.csv``   ``d``, ``F`` of the fitted model along its path to its first
                           terminal stop
``tables/fit_parameters.csv``  ``name``, ``value``, ``ci95_lo``, ``ci95_hi``, ``unit``, ``fixed``
``tables/fit_correlation.csv`` the correlation matrix of the free parameters
``tables/fit_failure.csv``     the predicted failure per E_p formula
``figures/fit.png``        the fitted curve over the data, relative residuals below
=========================  =================================================================

Exit code 3 (the tables are kept) when the optimizer stopped before converging or the fitted
model's path ended in a solver failure; otherwise 0, with the identifiability warnings on stderr
and in the JSON.
"""

from __future__ import annotations

import math
from typing import Any

from membrane_cli import api, tables
from membrane_cli.rundir import RunFolder
from membrane_cli.runner import EXIT_OK, EXIT_SOLVER, UI
from membrane_cli.specs import FitSpec, fmt

PARAMETER_COLUMNS = ("name", "value", "ci95_lo", "ci95_hi", "unit", "fixed")
POINT_COLUMNS = ("d", "F", "F_model", "residual", "beyond_stop", "fitted")
FAILURE_COLUMNS = ("formula", "mode", "d", "F", "d_bar", "d_reach", "before_indentation", "stop")


def result_json(res, spec: FitSpec) -> dict[str, Any]:
    """The issue's JSON object of a fit (without ``run_dir`` and ``status``)."""
    params = {}
    for name, p in res.parameters.items():
        entry = {"value": p["value"], "unit": p.get("unit", "")}
        if "ci95" in p:
            entry["ci95"] = list(p["ci95"])
        if "fixed" in p:
            entry["fixed"] = p["fixed"]
        params[name] = entry
    return {
        "data": spec.data, "length_unit": res.length_unit, "force_unit": res.force_unit,
        "material": res.material, "pressure": res.pressure,
        "parameters": params,
        "rms_relative_residual": res.rms_relative_residual,
        "correlation": res.correlation,
        "predicted_failure": res.predicted_failure,
        "warnings": list(res.warnings),
        "n_points": int(res.points["d"].size),
        "beyond_stop": [float(d) for d, b in zip(res.points["d"], res.points["beyond_stop"]) if b],
        "model_stop": res.stop,
        "prediction_stop": res.prediction_stop,
        "optimizer": res.optimizer,
        "timings": res.timings,
    }


def fit_job(spec: FitSpec, run: RunFolder, ui: UI, payload: dict):
    from membrane_cli import fitting

    curve, data = api.fit_data(spec)
    lu, fu = data.length_unit, data.force_unit
    data_path = tables.write_table(run.tables / "data.csv", {"d": list(curve.d), "F": list(curve.F)})
    free = [n for n in fitting.PARAMETERS[spec.material] if n not in spec.fix]
    ui.info(f"fitting {', '.join(free)} ({spec.material}, {spec.pressure} pressure) to "
            f"{int(data.fitted.sum())} points of {curve.path}")
    res = fitting.fit(data, material=spec.material, pressure=spec.pressure, fix=spec.fix,
                      tol=spec.tol, on_progress=ui.debug)

    # tables: the source of truth of the figure and of `membrane reproduce`
    paths = [data_path]
    pts = res.points
    paths.append(tables.write_table(run.tables / "fit_points.csv", {
        "d": list(pts["d"]), "F": list(pts["F"]), "F_model": list(pts["F_model"]),
        "residual": list(pts["residual"]), "beyond_stop": [bool(b) for b in pts["beyond_stop"]],
        "fitted": [bool(b) for b in pts["fitted"]]}, POINT_COLUMNS))
    paths.append(tables.write_table(run.tables / "fit_curve.csv",
                                    {"d": list(res.curve["d"]), "F": list(res.curve["F"])}))
    prow = []
    for name, p in res.parameters.items():
        lo, hi = p.get("ci95", (math.nan, math.nan))
        prow.append({"name": name, "value": p["value"], "ci95_lo": lo, "ci95_hi": hi,
                     "unit": p.get("unit", ""), "fixed": p.get("fixed", False)})
    paths.append(tables.write_table(run.tables / "fit_parameters.csv", prow, PARAMETER_COLUMNS))
    names = list(res.correlation)
    paths.append(tables.write_table(
        run.tables / "fit_correlation.csv",
        [{"parameter": a, **{b: res.correlation[a][b] for b in names}} for a in names],
        ["parameter", *names]))
    if res.predicted_failure:
        paths.append(tables.write_table(
            run.tables / "fit_failure.csv",
            [{"formula": f, **{k: v.get(k) for k in FAILURE_COLUMNS if k != "formula"}}
             for f, v in res.predicted_failure.items()], FAILURE_COLUMNS))
    run.manifest["tables"] = [run.relative(p) for p in paths]

    out = result_json(res, spec)
    out["tables"] = {p.stem: str(p.resolve()) for p in paths}
    payload.update(out)
    run.manifest["fit"] = {k: out[k] for k in ("parameters", "rms_relative_residual", "correlation",
                                               "predicted_failure", "warnings", "beyond_stop",
                                               "model_stop", "prediction_stop", "optimizer",
                                               "timings")}
    run.write_manifest()
    for w in res.warnings:
        ui.warn(w)
    code = EXIT_OK
    if res.optimizer.get("status") == 0 and res.optimizer.get("nfev"):
        ui.warn(f"the optimizer stopped after {res.optimizer['nfev']} evaluations without "
                f"converging: {res.optimizer['message']}")
        code = EXIT_SOLVER
    # a solver failure on the model's path over the data (its points past it are reported as
    # beyond the stop) or on the way to the predicted failure (warned by the fit): exit 3
    if res.stop.get("reason") == "solver_failure":
        ui.warn(f"the fitted model's path over the data ended in a solver failure at d = "
                f"{fmt(res.stop.get('d'))} {lu}: {res.stop.get('message')}")
        code = EXIT_SOLVER
    if res.prediction_stop.get("reason") == "solver_failure":
        code = EXIT_SOLVER
    t = res.timings
    ui.info(f"fit done in {t['total_s']:.1f} s ({t['n_paths']} paths): rms relative residual "
            f"{res.rms_relative_residual:.3g}")
    if spec.figures:
        from membrane_cli.figures.fit import fit_figure

        written = fit_figure(run.path, spec)
        ui.debug(f"figures: {', '.join(p.name for p in written)}")
    return code, (lambda: _summary(spec, out, lu, fu))


def _ci(v) -> str:
    lo, hi = v
    return f"[{fmt(lo, '.4g')}, {fmt(hi, '.4g') if hi != math.inf else 'inf'}]"


def _summary(spec: FitSpec, out: dict, lu: str, fu: str):
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    t = Table(title=f"membrane fit ({spec.material}, {spec.pressure} pressure)")
    for col in ("parameter", "value", "95% CI", "unit"):
        t.add_column(col, no_wrap=True)
    for name, p in out["parameters"].items():
        if "ci95" not in p:
            t.add_row(name, fmt(p["value"], ".6g"), "", p["unit"])
            continue
        ci = "fixed" if p.get("fixed") else _ci(p["ci95"])
        t.add_row(name, fmt(p["value"], ".6g"), ci, p["unit"])
    lines = [Text(f"rms relative residual {out['rms_relative_residual']:.3g} over "
                  f"{out['n_points']} points")]
    for formula, pf in out["predicted_failure"].items():
        if pf["d"] is None:
            lines.append(Text(f"predicted failure ({formula} E_p): {pf['mode']} "
                              f"(the path ends with {pf['stop']})"))
        else:
            lines.append(Text(f"predicted failure ({formula} E_p): {pf['mode']} at d = "
                              f"{pf['d']:.4g} {lu}, F = {pf['F']:.4g} {fu}"
                              + (" (before indentation)" if pf["before_indentation"] else "")))
    return Group(t, *lines)
