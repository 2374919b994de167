"""What a case's result means: the governing failure in words, and one summary row per case.

The failure rule itself is the core's (:func:`membrane_cli.core.results.governing_failure`: the
first of local failure, max J = J0, and energy failure, E = E_p, under each E_p formula; local
wins a tie); this module only reads it and says it:

* :func:`failure_sentence`: one plain sentence per case, the chosen formula first, e.g.
  ``corrected E_p: energy failure at d/(2 r0) = 0 (the inflated membrane already stores
  6.63325 E_p); printed E_p: local failure at d/(2 r0) = 0.664031``;
* :func:`summary_row`: the row of ``tables/summary.csv`` (:data:`SUMMARY_COLUMNS`) from a case
  record of ``membrane indent``, and :func:`map_summary_rows` the same rows from a failure map's
  table, so ``membrane collect`` puts both kinds of run in one table;
* :func:`text_table`: a table in plain text, aligned columns under a title (``membrane
  indent``'s summary, printed without importing rich);
* :func:`num` and :func:`clean_d_bar`: every number of a summary printed one way (6 significant
  digits) and displacements clipped to their physical range [0, 1] (solver noise such as
  ``1.000000000000002`` is not a displacement past the support).

Nothing here imports numpy, pandas or the core's solver: the CLI's summaries stay cheap.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

#: columns of ``tables/summary.csv``, one row per case (stable output contract); a failure's
#: ``mode`` is ``local``, ``energy``, ``none`` (no failure before the stop) or ``unknown`` (a solver
#: failure came first), its ``d_fail_*_bar`` empty unless local or energy
SUMMARY_COLUMNS: tuple[str, ...] = (
    "case", "J0", "rho", "r0", "pressure", "material",
    "stop_reason", "stop_d_bar",
    "mode_corrected", "d_fail_corrected_bar",  # under the corrected E_p (integral 2.212)
    "mode_thesis", "d_fail_thesis_bar",  # under the printed E_p (closed form 2.227)
)

#: the two E_p formulas in words, as the README names them
FORMULA_NAMES = {"corrected": "corrected E_p", "thesis": "printed E_p"}

#: a displacement this close outside [0, 1] is rounding, not physics
_D_SLACK = 1e-9


def num(x: Any) -> str:
    """A number as every summary prints it (:func:`membrane_cli.specs.values.fmt`: 6 significant
    digits, ``-`` if missing)."""
    from membrane_cli.specs.values import fmt

    return fmt(x)


def clean_d_bar(x: Any) -> float | None:
    """d/(2 r0) clipped to [0, 1] when it lies outside by rounding only (else unchanged)."""
    if x is None:
        return None
    v = float(x)
    if not math.isfinite(v):
        return None
    if -_D_SLACK < v < 0.0:
        return 0.0
    if 1.0 < v < 1.0 + _D_SLACK:
        return 1.0
    return v


def clean_failure(failure: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """``{formula: {"mode", "d_bar"}}`` with the displacements clipped (:func:`clean_d_bar`)."""
    return {f: {"mode": v["mode"], "d_bar": clean_d_bar(v.get("d_bar"))} for f, v in failure.items()}


def _one(formula: str, failure: Mapping[str, Any], stop: Mapping[str, Any], E0_over_Ep: float | None) -> str:
    name = FORMULA_NAMES.get(formula, formula)
    mode, d = failure["mode"], clean_d_bar(failure.get("d_bar"))
    stop_at = f"{stop.get('reason')} at d/(2 r0) = {num(clean_d_bar(stop.get('d_bar')))}"
    if mode == "energy":
        text = f"{name}: energy failure at d/(2 r0) = {num(d)}"
        if d == 0.0 and E0_over_Ep is not None and math.isfinite(E0_over_Ep):
            text += f" (the inflated membrane already stores {num(E0_over_Ep)} E_p)"
        return text
    if mode == "local":
        text = f"{name}: local failure at d/(2 r0) = {num(d)}"
        if d == 0.0:
            text += " (the inflated membrane already reaches J = J0)"
        return text
    if mode == "unknown":
        return f"{name}: not known, the solver failed first ({stop_at})"
    return f"{name}: no failure before the run ended ({stop_at})"


def failure_sentence(failure: Mapping[str, Mapping[str, Any]], stop: Mapping[str, Any], *,
                     energy_formula: str = "corrected", material: str = "varga",
                     E0_over_Ep: Mapping[str, float | None] | None = None) -> str:
    """The governing failure of one case under each E_p formula, in one sentence.

    ``failure`` is :attr:`IndentResult.failure`, ``stop`` has ``reason`` and ``d_bar``;
    ``E0_over_Ep`` the inflated sphere's E/E_p per formula (said when energy failure is at
    d = 0).  The chosen ``energy_formula`` comes first.
    """
    if material != "varga":
        return (f"no failure criterion for the {material} material (it has no J0 and no E_p); "
                f"the run ended at {stop.get('reason')}, d/(2 r0) = {num(clean_d_bar(stop.get('d_bar')))}")
    E0 = dict(E0_over_Ep or {})
    order = [energy_formula] + [f for f in failure if f != energy_formula]
    return "; ".join(_one(f, failure[f], stop, E0.get(f)) for f in order if f in failure)


def summary_row(case: Mapping[str, Any]) -> dict[str, Any]:
    """The ``tables/summary.csv`` row of one ``membrane indent`` case record (its JSON object)."""
    stop = case.get("stop") or {}
    failure = case.get("failure") or {}
    row = {
        "case": case["id"], "J0": case.get("J0"), "rho": case.get("rho"), "r0": case.get("r0"),
        "pressure": case.get("pressure"), "material": case.get("material"),
        "stop_reason": stop.get("reason"), "stop_d_bar": clean_d_bar(stop.get("d_bar")),
    }
    for f in ("corrected", "thesis"):
        v = failure.get(f) or {}
        row[f"mode_{f}"] = v.get("mode")
        row[f"d_fail_{f}_bar"] = clean_d_bar(v.get("d_bar"))
    return row


def _float(x: Any) -> float | None:
    if x is None or x == "":
        return None
    v = float(x)
    return v if math.isfinite(v) else None


def map_failure(row: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The governing failure under each formula of one failure-map row (the core's rule, from
    the row's located failures ``d_local_bar``, ``d_energy_bar``, ``d_energy_thesis_bar``)."""
    from membrane_cli.core.results import ENERGY_FORMULAS, Event, Stop, governing_failure

    events = []
    if _float(row.get("d_local_bar")) is not None:
        events.append(Event("local_failure", _float(row["d_local_bar"])))
    for formula, col in (("corrected", "d_energy_bar"), ("thesis", "d_energy_thesis_bar")):
        if _float(row.get(col)) is not None:
            events.append(Event("energy_failure", _float(row[col]), formula))
    stop = Stop(str(row.get("stop_reason") or ""), _float(row.get("stop_d_bar")) or 0.0)
    return {f: governing_failure(events, stop, f) for f in ENERGY_FORMULAS}


def map_summary_rows(rows: Iterable[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Summary rows (:data:`SUMMARY_COLUMNS`) of a failure map's table rows (volume-controlled,
    Varga: the map's only cases)."""
    from membrane_cli.specs import case_name

    out = []
    for r in rows:
        J0, rho, r0 = _float(r["J0"]), _float(r["rho"]), _float(r["r0"])
        case = {"id": case_name(J0, rho, r0), "J0": J0, "rho": rho, "r0": r0, "pressure": "volume",
                "material": "varga", "stop": {"reason": r.get("stop_reason"), "d_bar": _float(r.get("stop_d_bar"))},
                "failure": map_failure(r)}
        out.append(summary_row(case))
    return out


def text_table(title: str, columns: Sequence[str], rows: Iterable[Sequence[str]],
               right: Iterable[str] = ()) -> str:
    """``title``, then the columns aligned, two spaces apart, under their names and a rule;
    the columns named in ``right`` right-aligned (numbers), the others left-aligned."""
    rows = [list(map(str, r)) for r in rows]
    right = set(right)
    widths = [max([len(c)] + [len(r[i]) for r in rows]) for i, c in enumerate(columns)]

    def line(cells):
        return "  ".join(c.rjust(w) if name in right else c.ljust(w)
                         for c, w, name in zip(cells, widths, columns)).rstrip()

    return "\n".join([title, line(columns), "  ".join("-" * w for w in widths), *map(line, rows)])
