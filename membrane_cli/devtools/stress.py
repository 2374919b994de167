"""Stress matrix of issues 7 and 16: every corner of the parameter space through ``run_indentation``.

The matrix is every admissible combination of

==========  ==================================================================================
J0          1.01, 1.05, 1.5, 2, 5, 15, 50, 200, 1000 (Varga), and the neo-Hookean material
rho/R       0.001, 0.01, 0.05, 0.2, 0.5, 0.9, min(J0 - 1, 1), kept where <= min(J0 - 1, 1) (2.232;
            1 for the neo-Hookean material)
r0/R        1.001, 1.01, 1.1, 1.5, the inflation-pressure maximum ("pmax"), 2, 3 (all > 1;
            r0 >= sqrt(J0) is local failure of the inflated sphere, a stop at d = 0, and is kept;
            under constant pressure r0 past pmax is ``unstable_sphere``, also a stop at d = 0)
pressure    volume (V = V0), constant (p = p0)
tol         1e-3, 1e-6, 1e-8
==========  ==================================================================================

Issue 7's matrix is the subset J0 1.05-200, rho 0.01-0.9 and top, r0 1.01-3 (:data:`ISSUE7`).

Each case runs in its own forked process (:func:`membrane_cli.parallel.run_isolated`), at most
``workers`` at a time, with a wall-time cap: a case over the cap is killed and recorded as
``timeout``; an exception is a defect and is recorded as ``exception`` with its type, message and
traceback; a process that dies without answering is ``crash``.  Otherwise the row is the core's
stop reason.

Per case: stop reason, stop d/(2 r0), message, rows, time, the worst diagnostics over its rows
(first-integral spread, volume error, boundary residual) and the dE/dd check between neighbouring
states (:func:`work_check`).  Every converged row is checked against the pass rules of
:func:`row_flags`; a failing row is *flagged* (counted per case, listed in the rows table), never
dropped.

The script ``benchmarks/stress_matrix.py`` runs the whole matrix (or a selection) and writes
``stress_matrix.csv`` (:data:`CASE_COLUMNS`) and ``stress_rows.csv`` (:data:`ROW_COLUMNS`);
``tests/test_stress.py`` runs its corners.  Both import the rules from here, so they are one.
"""

from __future__ import annotations

import itertools
import math
import time
import traceback
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from membrane_cli.specs.values import clean

J0_VALUES = (1.01, 1.05, 1.5, 2.0, 5.0, 15.0, 50.0, 200.0, 1000.0)
RHO_VALUES = (0.001, 0.01, 0.05, 0.2, 0.5, 0.9)  # and min(J0 - 1, 1)
R0_VALUES = (1.001, 1.01, 1.1, 1.5, "pmax", 2.0, 3.0)
PRESSURES = ("volume", "constant")
TOLS = (1e-3, 1e-6, 1e-8)
#: the materials: Varga at each J0, and the neo-Hookean (no J0: no local or energy failure)
MATERIALS = ("varga", "neo-hookean")
NEO = "neo-hookean"
#: issue 7's matrix (before issue 16 widened it), as keyword arguments of :func:`matrix_cases`
ISSUE7 = dict(J0s=(1.05, 1.5, 2.0, 5.0, 15.0, 50.0, 200.0), rhos=None, r0s=(1.01, 1.1, 1.5, "pmax", 2.0, 3.0),
              materials=("varga",), rho_list=(0.01, 0.05, 0.2, 0.5, 0.9))

#: the outcomes this harness adds to the core's stop reasons (core.results.STOP_REASONS), each a defect
HARNESS_OUTCOMES = ("exception", "timeout", "crash")

# --- pass rules for a converged row (see row_flags) ---------------------------------------------
#: bc_residual and volume_error are boundary conditions solved with bc_tol = tol: <= tol * slack
BC_SLACK = 1.01
#: first_integral_spread is relative to the size of the integral's terms (max pi p u^2, core since
#: 1390465; before, relative to F); collocation at tol leaves those terms O(tol) wrong
SPREAD_K = 10.0
#: a segment's dE/dd residual may be up to DEDD_SAFETY * (trapezoid estimate) + noise
DEDD_SAFETY = 3.0
#: per-row error of E, V (relative) and of W, in units of tol, for the noise of the dE/dd check;
#: the J15/rho0.5/r1.5 cases show |E(tol) - E(1e-8)| <= 0.015 tol |E|, so 1 leaves a wide margin
NOISE_K = 1.0
#: a segment's check "resolves" the work balance when its noise is below this fraction of |W|
RESOLVED = 0.1



@dataclass(frozen=True)
class Case:
    J0: float  # NaN for the neo-Hookean material
    rho: float
    r0: float
    r0_label: str  # "pmax" for the inflation-pressure maximum, else the number
    pressure: str
    tol: float
    material: str = "varga"

    @property
    def id(self) -> str:
        mat = "neo" if self.material == NEO else f"J{self.J0:g}"
        return f"{mat}_rho{self.rho:g}_r{self.r0_label}_{self.pressure}_tol{self.tol:g}"

    @property
    def prefailed(self) -> bool:
        """r0 >= sqrt(J0): the inflated sphere already meets local failure (a stop at d = 0)."""
        return self.material != NEO and self.r0 * self.r0 >= self.J0

    def make_material(self):
        from membrane_cli.core.materials import make_material

        return make_material(self.material, None if self.material == NEO else self.J0)

    def params(self) -> dict:
        return dict(J0=self.J0, rho=self.rho, r0=self.r0, r0_label=self.r0_label,
                    pressure=self.pressure, tol=self.tol, material=self.material)


def matrix_cases(J0s=J0_VALUES, rhos=None, r0s=R0_VALUES, pressures=PRESSURES, tols=TOLS,
                 materials=MATERIALS, rho_list=RHO_VALUES) -> list[Case]:
    """Every admissible case, J0 slowest (the neo-Hookean material last), tol fastest (so a J0's
    cheap tolerances come first).  ``rhos`` None: ``rho_list`` and min(J0 - 1, 1)."""
    from membrane_cli.core.materials import NeoHookean, Varga
    from membrane_cli.core.penetration import in_domain, rho_max
    from membrane_cli.core.sphere import inflation_pressure_maximum

    out = []
    mats = [("varga", J0) for J0 in J0s if "varga" in materials]
    mats += [(NEO, math.nan)] if NEO in materials else []
    for name, J0 in mats:
        neo = name == NEO
        top = 1.0 if neo else float(rho_max(J0))
        cand = list(rho_list if rhos is None else rhos) + ([top] if rhos is None else [])
        seen_rho: list[float] = []
        for rho in cand:
            rho = clean(rho)
            if (rho > 1.0 if neo else not in_domain(rho, J0)) or rho in seen_rho:
                continue
            seen_rho.append(rho)
        r_pmax = inflation_pressure_maximum(NeoHookean() if neo else Varga(J0))
        r_list = []
        for r in r0s:
            if r == "pmax":
                r_list.append((float(r_pmax), "pmax"))
            elif r > 1.0:
                r_list.append((float(r), f"{r:g}"))
        for rho, (r0, label), pressure, tol in itertools.product(seen_rho, r_list, pressures, tols):
            out.append(Case(float(J0), rho, r0, label, pressure, float(tol), name))
    return out



# --------------------------------------------------------------------------------------------
# checks
# --------------------------------------------------------------------------------------------


def row_flags(row: dict, case: Case) -> list[str]:
    """Names of the pass rules a converged row breaks (empty: it passes).

    * ``bc``      bc_residual > tol (solve_bvp's bc_tol is tol)
    * ``volume``  volume_error > tol (V = V0 is a boundary condition), volume mode only
    * ``spread``  first-integral spread (relative to its terms) beyond SPREAD_K * tol (or not finite)
    * ``nan``     a diagnostic or output is not finite
    """
    if row.get("continuation") == "exact":
        return []  # the inflated sphere is exact
    flags = []
    # each row at the tolerance it was solved at (a run repeated at a looser path tolerance,
    # continuation.LOOSER_PATH_TOL, has rows at that one)
    tol = max(case.tol, row.get("tol") or case.tol)
    bc = row.get("bc_residual", math.nan)
    if not math.isfinite(bc) or bc > BC_SLACK * tol:
        flags.append("bc")
    vol = row.get("volume_error", math.nan)
    if case.pressure == "volume" and (not math.isfinite(vol) or vol > BC_SLACK * tol):
        flags.append("volume")
    spread = row.get("first_integral_spread", math.nan)
    if not math.isfinite(spread) or spread > SPREAD_K * tol:
        flags.append("spread")
    for key in ("d_bar", "F_bar", "E_over_AG", "V_over_V0", "p", "lambda_0_bar"):
        if not math.isfinite(row.get(key, math.nan)):
            flags.append("nan")
            break
    return flags


#: a row's d/(2 r0) may fall below the largest before it by this times tol before the path counts
#: as going back: a state's positions are ~1e-3 tol R off (events.GAP_SLACK), and the first state
#: of the four-region model, 1e-4 of a step past a shank contact located under lam(0) control
#: (where d barely moves), came out 1.7e-6 below the contact at tol 1e-3 (main case)
BACKWARD_SLACK = 1e-2


def path_flags(rows: list[dict], tol: float) -> list[list[str]]:
    """Per row, the path rules it breaks: ``negative_d`` (d < 0) and ``backward`` (d below the
    largest d before it, beyond BACKWARD_SLACK tol).  Every fold in d ends a run
    (``limit_point``), so the table of a case is monotone in d, hence in arclength, from the
    sphere to the stop."""
    out = []
    top = None
    for r in rows:
        d = r.get("d_bar", math.nan)
        fl = []
        if d < 0.0:
            fl.append("negative_d")
        if top is not None and d < top - BACKWARD_SLACK * tol:
            fl.append("backward")
        top = d if top is None else max(top, d)
        out.append(fl)
    return out


def _quadratic_derivs(s3, f3, s_mid):
    """First derivative at s_mid and second derivative of the quadratic through three points."""
    c = np.polyfit(np.asarray(s3) - s_mid, np.asarray(f3), 2)
    return float(c[1]), float(2.0 * c[0])


def work_check(rows: list[dict], case: Case) -> list[dict]:
    """The dE/dd residual of each segment between neighbouring states (path order).

    In consistent units (R = G = 1): E = 4 pi E_over_AG, d = 2 r0 d_bar, F = r0 F_bar,
    V = V_over_V0 * 4 pi r0^3 / 3 and p0 = p / p_bar.  The work balance over a segment is

        E_{k+1} - E_k = int F dd  (+ p0 (V_{k+1} - V_k) at constant pressure)

    and the check replaces the integral by the trapezoid rule, W = (F_k + F_{k+1}) / 2 (d_{k+1} - d_k).
    Along a path parametrised by s (arclength in (d_bar, lambda_0_bar), as the continuation steps,
    so folds in d are no problem) the trapezoid rule for int F dd over a segment of length h errs by

        (F_ss d_s - F_s d_ss) h^3 / 12 + O(h^4)

    (Taylor expansion of both; with d = s it is the familiar -F'' h^3 / 12).  The derivatives come
    from the quadratics through each neighbouring triple of states; the larger estimate is kept.
    Each row's E, V, F carry an error of about the solve tolerance, so the residual may also be
    ``noise = NOISE_K tol (|E_k| + |E_{k+1}| + p0 (V_k + V_{k+1}) + |W| + p_k V_k + p_{k+1} V_{k+1})``
    (E, V from quadrature of the collocation solution; F from its end values; p V is the size of
    E's terms, tension x area, which near r0 = 1 is far above |E|).  A segment is flagged when

        |residual| > DEDD_SAFETY * |trapezoid estimate| + noise.

    Near first contact W is far below the noise at loose tolerances: such a segment cannot fail,
    so ``resolved`` (noise < RESOLVED |W|) says which segments actually test the balance.

    Returns one dict per segment: k (index of the second row), rel (|residual| / scale), allowed
    (the allowance / scale), trap, noise, resolved, flagged; scale is the largest of |W|,
    |p0 dV| and |dE|.
    """
    n = len(rows)
    if n < 2:
        return []
    r0, tol = case.r0, case.tol
    E = np.array([4.0 * math.pi * r["E_over_AG"] for r in rows])
    d = np.array([2.0 * r0 * r["d_bar"] for r in rows])
    F = np.array([r0 * r["F_bar"] for r in rows])
    V = np.array([r["V_over_V0"] * 4.0 * math.pi * r0**3 / 3.0 for r in rows])
    lam = np.array([r["lambda_0_bar"] for r in rows])
    P = np.array([r.get("p", 0.0) for r in rows])  # p R / G of each state
    p0 = 0.0
    if case.pressure == "constant":
        pb = rows[0]["p_bar"]
        p0 = rows[0]["p"] / pb if pb else 0.0
    ds = np.hypot(np.diff(d / (2.0 * r0)), np.diff(lam))
    s = np.concatenate([[0.0], np.cumsum(ds)])
    out = []
    for k in range(1, n):
        h = s[k] - s[k - 1]
        if not h > 0.0:  # a repeated state (an event recorded at an existing row)
            continue
        W = 0.5 * (F[k] + F[k - 1]) * (d[k] - d[k - 1])
        dE = E[k] - E[k - 1]
        target = W + p0 * (V[k] - V[k - 1])
        resid = dE - target
        s_mid = 0.5 * (s[k] + s[k - 1])
        trap = 0.0
        # the two triples of states nearest the segment: the one either side of it, and at the
        # path's ends the one inside it and the next one in (the last segment of J0 15, rho 1,
        # r0 1.1, constant, tol 1e-8, up to slack_meridian: F's second difference fell twentyfold
        # over the last triple, whose quadratic alone allowed a third of the residual that the
        # triple before it accounts for)
        for lo in ((k - 2, k - 1) if 1 < k < n - 1 else (k - 3, k - 2) if k > 1 else (k - 1, k)):
            idx = [lo, lo + 1, lo + 2]
            if idx[0] < 0 or idx[-1] >= n or len(set(s[idx])) < 3:
                continue
            F_s, F_ss = _quadratic_derivs(s[idx], F[idx], s_mid)
            d_s, d_ss = _quadratic_derivs(s[idx], d[idx], s_mid)
            trap = max(trap, abs(F_ss * d_s - F_s * d_ss) * h**3 / 12.0)
        # E's error is tol times the size of its terms, tension x area ~ p V (a sphere:
        # p V = 2/3 T A), not tol |E|: near r0 = 1 E ~ strain^2 but its error ~ tol strain
        # (J0 1.05, rho 0.001, r0 1.001 at tol 1e-3: residuals 1.5 |W| where tol |E| allowed 1)
        noise = NOISE_K * tol * (abs(E[k]) + abs(E[k - 1]) + p0 * (V[k] + V[k - 1]) + abs(W)
                                 + abs(P[k]) * V[k] + abs(P[k - 1]) * V[k - 1])
        allowed = DEDD_SAFETY * trap + noise
        # relative to the size of the balance's terms: at constant pressure F dd and p0 dV nearly
        # cancel where E turns, and |dE| alone would make any residual look huge there
        scale = max(abs(W), abs(p0 * (V[k] - V[k - 1])), abs(dE), 1e-300)
        finite = math.isfinite(resid) and math.isfinite(allowed)
        out.append(dict(k=k, rel=abs(resid) / scale if finite else math.inf,
                        allowed=allowed / scale if finite else math.nan, trap=trap, noise=noise,
                        resolved=noise < RESOLVED * abs(W),
                        flagged=(not finite) or abs(resid) > allowed))
    return out


# --------------------------------------------------------------------------------------------
# one case (in a child process)
# --------------------------------------------------------------------------------------------

#: the rules a row can break (:func:`row_flags`, :func:`path_flags`, :func:`work_check`)
FLAGS = ("bc", "volume", "spread", "nan", "dEdd", "negative_d", "backward")

#: columns of stress_matrix.csv
CASE_COLUMNS = (
    "id", "material", "J0", "rho", "r0", "r0_label", "pressure", "tol", "prefailed",
    "outcome", "stop_reason", "stop_d_bar", "message", "n_rows", "time_s", "n_solves",
    "max_first_integral_spread", "max_volume_error", "max_bc_residual", "max_rms_residual",
    "max_mesh_nodes", "n_segments", "n_segments_resolved", "max_dEdd_rel_resolved",
    "max_dEdd_rel", "dEdd_rel_allowed_at_max", "worst_dEdd_excess",
    "n_flag_bc", "n_flag_volume", "n_flag_spread", "n_flag_nan", "n_flag_dEdd", "n_flag_negative_d",
    "n_flag_backward", "n_flagged_rows",
    "events", "n_warnings", "first_warning", "error_type", "error", "traceback",
)

#: columns of stress_rows.csv
ROW_COLUMNS = ("id", "k", "d_bar", "lambda_0_bar", "F_bar", "E_over_AG", "V_over_V0", "event",
               "continuation", "first_integral_spread", "volume_error", "bc_residual", "rms_residual",
               "mesh_nodes", "dEdd_rel", "dEdd_allowed", "flags")


def analyse(case: Case, result) -> tuple[dict, list[dict]]:
    """Case summary and per-row records (with flags) of a finished :class:`IndentResult`."""
    rows = result.rows
    conv = [r for r in rows if r.get("continuation") != "exact"]

    def worst(key):
        vals = [r.get(key, math.nan) for r in conv]
        if not vals:
            return 0.0
        if any(not math.isfinite(v) for v in vals):
            return math.nan
        return float(max(vals))

    flags = [row_flags(r, case) + f for r, f in zip(rows, path_flags(rows, case.tol))]
    seg = {w["k"]: w for w in work_check(rows, case)}
    recs = []
    for k, (r, fl) in enumerate(zip(rows, flags)):
        w = seg.get(k)
        fl = list(fl) + (["dEdd"] if w is not None and w["flagged"] else [])
        recs.append({
            "id": case.id, "k": k, **{c: r.get(c) for c in ROW_COLUMNS[2:14]},
            "dEdd_rel": None if w is None else w["rel"],
            "dEdd_allowed": None if w is None else w["allowed"],
            "flags": ";".join(fl),
        })
    counts = {f: sum(f in rec["flags"].split(";") for rec in recs) for f in FLAGS}
    segs = list(seg.values())
    if segs:
        wmax = max(segs, key=lambda w: w["rel"])
        excess = max(w["rel"] / w["allowed"] if w["allowed"] and w["allowed"] > 0 else math.inf for w in segs)
        dmax, dallow = wmax["rel"], wmax["allowed"]
    else:
        dmax = dallow = excess = 0.0
    resolved = [w["rel"] for w in segs if w["resolved"]]
    summary = {
        "outcome": result.stop.reason,
        "stop_reason": result.stop.reason,
        "stop_d_bar": result.stop.d_bar,
        "message": result.stop.message,
        "n_rows": len(rows),
        "n_solves": result.timings.get("n_solves"),
        "max_first_integral_spread": worst("first_integral_spread"),
        "max_volume_error": worst("volume_error"),
        "max_bc_residual": worst("bc_residual"),
        "max_rms_residual": worst("rms_residual"),
        "max_mesh_nodes": int(max((r.get("mesh_nodes") or 0) for r in rows)) if rows else 0,
        "n_segments": len(segs),
        "n_segments_resolved": len(resolved),
        "max_dEdd_rel_resolved": max(resolved) if resolved else 0.0,
        "max_dEdd_rel": dmax,
        "dEdd_rel_allowed_at_max": dallow,
        "worst_dEdd_excess": excess,
        **{f"n_flag_{f}": n for f, n in counts.items()},
        "n_flagged_rows": sum(bool(rec["flags"]) for rec in recs),
        "events": ";".join(f"{e.kind}{':' + e.formula if e.formula else ''}@{e.d_bar:.6g}"
                           for e in result.events),
    }
    return summary, recs


def run_case(case: Case, **kw) -> tuple[dict, list[dict]]:
    """Run one case in this process; exceptions become an ``exception`` outcome (a defect)."""
    from membrane_cli.core.continuation import run_indentation

    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = run_indentation(case.make_material(), r0=case.r0, rho=case.rho, pressure=case.pressure,
                                     tol=case.tol, **kw)
            summary, recs = analyse(case, result)
        except Exception as exc:  # noqa: BLE001 - an exception is a defect: record it whole
            summary = {"outcome": "exception", "error_type": type(exc).__name__,
                       "error": " ".join(str(exc).split()), "traceback": traceback.format_exc()}
            recs = []
    distinct = []
    for w in caught:
        text = f"{w.category.__name__}: {w.message} ({Path(w.filename).name}:{w.lineno})"
        if text not in distinct:
            distinct.append(text)
    summary.update(time_s=time.perf_counter() - t0, n_warnings=len(caught),
                   first_warning=distinct[0] if distinct else "")
    return summary, recs



# --------------------------------------------------------------------------------------------
# the pool
# --------------------------------------------------------------------------------------------

#: imported before forking: every child runs the same code (and starts at once) even if the
#: files change on disk while the matrix runs
PRELOAD = ("membrane_cli.core.continuation", "membrane_cli.core.materials")


def _outcome_summary(outcome: str, value, seconds: float, timeout: float) -> tuple[dict, list[dict]]:
    """(summary, row records) of a case from what its process gave back."""
    from membrane_cli.parallel import DIED, DONE, RAISED

    if outcome == DONE:
        return value
    if outcome == RAISED:  # run_case records the core's exceptions; this is the harness failing
        return {"outcome": "crash", **value}, []
    if outcome == DIED:  # died without a word (killed, segfault, out of memory)
        return {"outcome": "crash", "error_type": "ProcessDied", "error": f"worker exit code {value}",
                "time_s": seconds}, []
    return {"outcome": "timeout", "time_s": seconds, "error": f"over the wall-time cap of {timeout:g} s"}, []


def run_pool(cases: list[Case], *, workers: int = 2, timeout: float = 600.0, on_done=None, kw=None):
    """Run ``cases`` in forked children, ``workers`` at a time, each capped at ``timeout`` s.

    ``on_done(case, summary, recs)`` is called as each case finishes (in completion order).
    Returns ``{case.id: summary}``.
    """
    from membrane_cli.parallel import run_isolated

    kw = kw or {}
    results = {}

    def finish(case, outcome, value, seconds):
        summary, recs = _outcome_summary(outcome, value, seconds, timeout)
        summary = {**case.params(), "id": case.id, "prefailed": case.prefailed, **summary}
        results[case.id] = summary
        if on_done is not None:
            on_done(case, summary, recs)

    run_isolated(cases, lambda case: run_case(case, **kw), workers=workers, timeout=timeout, on_done=finish,
                 preload=PRELOAD)
    return results
