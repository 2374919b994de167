"""Report of a stress matrix CSV (:mod:`membrane_cli.devtools.stress`): counts by outcome, the
counts table per material and pressure mode (the README's), the worst diagnostics and where, and
every defect or solver stop with a reproducer."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from .stress import FLAGS, HARNESS_OUTCOMES, ISSUE7, matrix_cases

def number(x) -> float:
    """A CSV field as a float (NaN when empty or not a number)."""
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def read_summaries(path: Path) -> list[dict]:
    """The case rows of a stress_matrix.csv (none if it does not exist)."""
    import csv

    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def counts_table(summaries: list[dict]) -> str:
    """Markdown table of outcomes per material and pressure mode (the README's stress counts):
    one column per outcome met, then the cases with flagged rows and the total time."""
    from collections import Counter, defaultdict

    groups: dict = defaultdict(list)
    for s in summaries:
        groups[(s.get("material") or "varga", s["pressure"])].append(s)
    kinds = sorted({s["outcome"] for s in summaries})
    head = ["material", "pressure", "cases"] + kinds + ["flagged rows", "time s"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for (mat, pressure), group in sorted(groups.items()):
        c = Counter(s["outcome"] for s in group)
        flagged = sum(int(number(s.get("n_flagged_rows")) or 0) for s in group
                      if math.isfinite(number(s.get("n_flagged_rows"))))
        t = np.nansum([number(s.get("time_s")) for s in group])
        lines.append("| " + " | ".join([mat, pressure, str(len(group))] + [str(c.get(k, 0)) for k in kinds]
                                       + [str(flagged), f"{t:.0f}"]) + " |")
    return "\n".join(lines)


def report(summaries: list[dict], file=sys.stdout) -> None:
    """Counts by outcome, the worst diagnostics and where, every defect with a reproducer."""
    from collections import Counter

    pr = lambda *a: print(*a, file=file)  # noqa: E731
    n = len(summaries)
    pr(f"{n} cases")
    counts = Counter(s["outcome"] for s in summaries)
    pr("outcome counts:")
    for k, v in sorted(counts.items(), key=lambda kv: -kv[1]):
        pr(f"  {k:16s} {v}")
    by_tol = Counter((s["outcome"], number(s["tol"])) for s in summaries)
    pr("by tol: " + ", ".join(f"{k}@{t:g}={v}" for (k, t), v in sorted(by_tol.items())))
    times = [number(s["time_s"]) for s in summaries]
    if times:
        i = int(np.nanargmax(times))
        pr(f"time: total {np.nansum(times):.0f} s, median {np.nanmedian(times):.2f} s, "
           f"max {times[i]:.1f} s ({summaries[i]['id']})")
        # issue 7's matrix inside the widened one: its cases' time on their own
        ids = {c.id for c in matrix_cases(**ISSUE7)}
        sub = [t for s, t in zip(summaries, times) if s["id"] in ids]
        if sub:
            pr(f"  of it issue 7's matrix (stress.ISSUE7): {len(sub)} cases, {np.nansum(sub):.0f} s")
    pr("worst diagnostics (over every converged row of every case):")
    for key in ("max_first_integral_spread", "max_volume_error", "max_bc_residual", "max_rms_residual",
                "max_dEdd_rel_resolved", "max_dEdd_rel", "worst_dEdd_excess", "max_mesh_nodes"):
        vals = [(number(s.get(key)), s) for s in summaries if math.isfinite(number(s.get(key)))]
        nan = sum(1 for s in summaries if s.get(key) not in ("", None) and not math.isfinite(number(s.get(key))))
        if not vals:
            continue
        v, s = max(vals, key=lambda t: t[0])
        extra = f" (tol {s['tol']})"
        if key == "max_dEdd_rel":
            extra += f", allowed there {number(s['dEdd_rel_allowed_at_max']):.3g}"
        pr(f"  {key:28s} {v:.3g} at {s['id']}{extra}" + (f"; {nan} case(s) non-finite" if nan else ""))
    pr("flagged rows (row breaks a pass rule, see row_flags / work_check):")
    for f in FLAGS:
        col = f"n_flag_{f}"
        tot = sum(int(number(s.get(col)) or 0) for s in summaries if math.isfinite(number(s.get(col))))
        ncase = sum(1 for s in summaries if number(s.get(col)) > 0)
        pr(f"  {f:8s} {tot} rows in {ncase} cases")
    pr("outcomes per material and pressure mode:")
    pr(counts_table(summaries))
    bad = [s for s in summaries if s["outcome"] in HARNESS_OUTCOMES or s["outcome"] == "solver_failure"]
    if bad:
        pr("defects and solver stops (reproducer: J0, rho, r0, pressure, tol):")
    for s in bad:
        what = s.get("error") or s.get("message") or ""
        pr(f"  {s['outcome']:14s} {s.get('material') or 'varga'} J0={s['J0']} rho={s['rho']} r0={s['r0']} ({s['r0_label']}) "
           f"pressure={s['pressure']} tol={s['tol']} t={number(s['time_s']):.1f}s "
           f"{s.get('error_type') or ''} {what}"[:400])
