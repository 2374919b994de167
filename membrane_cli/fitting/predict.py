"""The failure the fitted model predicts: its path followed past the data to its first stop.

The governing failure is the core's rule (:attr:`~membrane_cli.core.results.IndentResult.failure`,
as in ``membrane indent`` and the failure map), reported in the data's units under each E_p
formula, with warnings where the prediction contradicts the data (a failure before the last
measured point, which the membrane survived) or cannot be read plainly (a fold in d, a solver
failure before any criterion was met).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from membrane_cli import units

from .data import FitData
from .model import ForwardModel, monotone_rows
from .report import Estimate

#: path tolerance of the fitted model's path to its first stop (its events at the fit's tol)
PREDICT_PATH_TOL = 1e-2


@dataclass
class Prediction:
    """``FitResult.predicted_failure`` and ``prediction_stop``, the rows of the model's curve
    (the data path's, then the prediction path's beyond them) and the warnings."""

    failure: dict[str, dict[str, Any]]
    stop: dict[str, Any]
    rows: list
    warnings: list[str] = field(default_factory=list)


def follow_to_failure(model: ForwardModel, data: FitData, est: Estimate, tol: float) -> Prediction:
    """Follow the fitted model to its first terminal stop and read the failure it predicts.

    Events are located at the fit's ``tol``, the path between them at ``PREDICT_PATH_TOL`` (as
    the failure map): past wrinkling towards the support a path at tol 1e-4 took 44 s of CPU,
    at 1e-2 1.1 s, to the same stop (measured).
    """
    cur, values = est.curve, est.values
    full = model.run(values.get("J0"), values["r0"], until=None, dense=True,
                     path_tol=max(PREDICT_PATH_TOL, tol))
    top = float(cur.rows[-1]["d_bar"]) if cur.rows else 0.0
    rows = list(cur.rows) + [r for r in monotone_rows(full.rows) if float(r["d_bar"]) > top]
    predicted = predicted_failure(full, data, est.G, model.material)
    stop = {"reason": full.stop.reason, "d": data.d_out(2.0 * data.A * full.stop.d_bar),
            "message": full.stop.message}
    warnings = []
    if full.stop.reason == "solver_failure":
        warnings.append(
            f"the fitted model's path to its first stop ended in a solver failure at d = "
            f"{stop['d']:.4g} {data.length_unit} ({full.stop.message}); a failure "
            f"not met before it is unknown")
    return Prediction(predicted, stop, rows, warnings + _contradictions(predicted, data))


def _contradictions(predicted: Mapping[str, Mapping[str, Any]], data: FitData) -> list[str]:
    """Warnings on a predicted failure met on the way back past a fold in d, or before the
    data's last point."""
    warnings = []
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
    return warnings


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
