"""``membrane failure-map`` figures (Figs. 4.17-4.20), drawn from ``tables/failure_map.csv`` (and the
curve method's ``tables/failure_map_changes.csv``) only.

Per J0: the displacement at failure d/(2 r0) against the inflation r0/R under the spec's E_p
formula, one curve per rho/R, a marker per case by mode (local X, energy o); a case that ended
without failure is a hollow marker at its stop (indenter at the support D, wrinkling s, shank
contact ^, solver failure x).  A curve is never joined across a change of mode: where the mode
changes between two cases whose located local and energy failures are both known, the crossing
of d_local and d_energy is located (linearly between them) and both branches end there
(hollow diamond), or, where the curve method located the change on its event curves (changes
table), at that point (filled diamond, also for changes to and from a case without failure); where the failure reaches d = 0 the curve ends at the critical inflation of
:mod:`membrane_cli.core.critical` (closed form, |), when the mode there is the curve's.  Lines
between cases are straight (the footnote says so).  Then ``failure_map_formulas``: the
governing failure under the corrected (solid) and printed (dashed) E_p, one panel per J0.
"""

from __future__ import annotations

import math
from pathlib import Path

from membrane_cli.commands.failure_cases import CHANGES_TABLE, TABLE, governing
from membrane_cli.figures.style import MARKS, context, footnote, legend, parameters, pyplot, save
from membrane_cli.specs import FailureMapSpec

#: thesis figure number of each J0 of 4.18
THESIS_FIGURES = {5.0: "4_17", 10.0: "4_18", 15.0: "4_19", 2.0: "4_20"}
MODE_MARKERS = {"local": "X", "energy": "o"}
#: a stop without failure: its marker and words are the path figures' (style.MARKS)
STOP_MARKERS = {k: m for k, (m, _) in MARKS.items()}
STOP_WORDS = {k: w for k, (_, w) in MARKS.items()}
FORMULA_WORDS = {"corrected": r"corrected $E_p$ (integral 2.212)", "thesis": r"printed $E_p$ (2.227)"}
ENERGY_COLUMN = {"corrected": "d_energy_bar", "thesis": "d_energy_thesis_bar"}


def _v(x) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def branches(g, formula: str, J0: float, rho: float, changes: dict | None = None):
    """Pieces of one curve (rows of one J0 and rho sorted by r0) under ``formula``: a list of
    ``(r0 list, d list, mode)`` that never joins two cases of different modes, plus the located
    points ``[(r0, d, kind)]``: where the mode changes (the crossing of d_local and d_energy,
    interpolated linearly between the two cases) and where d reaches 0 (the critical inflation
    of core/critical.py, closed form).  ``changes``: ``{(r0_before, r0_after): (r0, d)}``, the mode
    changes the curve method located (tables/failure_map_changes.csv), used instead of the
    linear crossing; their kind is ``"curve"``."""
    from membrane_cli.core.critical import critical_inflation

    rows = []
    for r in g.itertuples(index=False):
        dl, de = _v(r.d_local_bar), _v(getattr(r, ENERGY_COLUMN[formula]))
        d, mode = governing(dl, de, r.stop_reason)
        rows.append((float(r.r0), d, mode, dl, de))
    crit = critical_inflation(J0, rho, formula=formula)
    r_crit, crit_mode = float(crit["r0_crit"]), str(crit["mode"])
    pieces, located = [], []
    cur = None
    for i, (r0, d, mode, dl, de) in enumerate(rows):
        # a change to or from a case without failure that the curves located (bottoming out ->
        # local failure where the local curve reaches d/(2 r0) = 1): the branch ends or starts
        # there instead of at the last case with a failure
        edge = (changes or {}).get((rows[i - 1][0], r0)) if i else None
        if mode not in ("local", "energy"):
            if cur is not None and edge is not None:
                cur[0].append(edge[0])
                cur[1].append(edge[1])
                located.append((edge[0], edge[1], "curve"))
            cur = None
            continue
        if cur is None and edge is not None and rows[i - 1][2] not in ("local", "energy"):
            cur = ([edge[0]], [edge[1]], mode)
            pieces.append(cur)
            located.append((edge[0], edge[1], "curve"))
        prev = rows[i - 1] if i and cur is not None and rows[i - 1][2] in ("local", "energy") else None
        if prev is not None and prev[2] != mode:
            # the mode changes between two cases: where d_local = d_energy, linearly
            pr0, _, pmode, pdl, pde = prev
            found = (changes or {}).get((pr0, r0))
            if found is not None:  # located on the curves
                rc, dc = found
                cur[0].append(rc)
                cur[1].append(dc)
                located.append((rc, dc, "curve"))
                cur = ([rc], [dc], mode)
                pieces.append(cur)
            elif None not in (pdl, pde, dl, de) and (pdl - pde) * (dl - de) <= 0 and (pdl - pde) != (dl - de):
                t = (pdl - pde) / ((pdl - pde) - (dl - de))
                rc, dc = pr0 + t * (r0 - pr0), pdl + t * (dl - pdl)
                cur[0].append(rc)
                cur[1].append(dc)
                located.append((rc, dc, "mode"))
                cur = ([rc], [dc], mode)
                pieces.append(cur)
            else:
                cur = None
        if (prev is not None and cur is not None and prev[1] and prev[1] > 0 and d == 0 and prev[0] < r_crit <= r0
                and prev[2] == mode == crit_mode):
            cur[0].append(r_crit)
            cur[1].append(0.0)
            located.append((r_crit, 0.0, "zero"))
        if cur is None or cur[2] != mode:
            cur = ([], [], mode)
            pieces.append(cur)
        cur[0].append(r0)
        cur[1].append(d)
    # the grid ends below the critical inflation: the curve still reaches d = 0 there
    if cur is not None and rows and cur[1][-1] and cur[1][-1] > 0 and len(rows) > 1:
        step = max(b[0] - a[0] for a, b in zip(rows, rows[1:]))
        if 0 < r_crit - rows[-1][0] <= 1.5 * step:
            if cur[2] == crit_mode:  # the same mode all the way down: join
                cur[0].append(r_crit)
                cur[1].append(0.0)
            located.append((r_crit, 0.0, "zero"))
    return pieces, located, rows


def map_axes(ax, gJ, formula: str, J0: float, *, markers: bool = True, ls: str = "-", label: bool = True,
             colors: dict | None = None, changes: dict | None = None) -> set:
    """One J0's curves (one per rho) of the governing failure under ``formula`` into ``ax``; the
    kinds of marker drawn, for the legend."""
    seen = set()
    for k, (rho, g) in enumerate(gJ.groupby("rho", sort=True)):
        color = (colors or {}).get(rho, f"C{k % 10}")
        g = g.sort_values("r0")
        pieces, located, rows = branches(g, formula, J0, rho, (changes or {}).get((J0, float(rho))))
        first = True
        for r0s, ds, mode in pieces:
            ax.plot(r0s, ds, ls, color=color, lw=1.5, label=(rf"$\rho/R = {rho:g}$" if first and label else None))
            first = False
        if first and label:  # no failure anywhere on this curve: still in the legend
            ax.plot([], [], ls, color=color, lw=1.5, label=rf"$\rho/R = {rho:g}$")
        if not markers:
            continue
        for r0, d, mode, _, _ in rows:
            if mode in MODE_MARKERS:
                ax.plot([r0], [d], MODE_MARKERS[mode], color=color, ms=6, mec="0.15", mew=0.5, ls="none",
                        clip_on=False, zorder=5)
                seen.add(("mode", mode))
        for r in g.itertuples(index=False):
            d, mode = governing(_v(r.d_local_bar), _v(getattr(r, ENERGY_COLUMN[formula])), r.stop_reason)
            if mode in ("none", "unknown"):
                ax.plot([r.r0], [min(float(r.stop_d_bar), 1.0)], STOP_MARKERS.get(r.stop_reason, "*"), mfc="none",
                        mec=color, ms=7, ls="none", clip_on=False, zorder=5)
                seen.add(("stop", r.stop_reason))
        for rc, dc, kind in located:
            ax.plot([rc], [dc], "|" if kind == "zero" else "d", color=color, mec=color,
                    mfc=color if kind == "curve" else "white", ms=12 if kind == "zero" else 7, mew=1.4, ls="none",
                    clip_on=False, zorder=6)
            seen.add(("located", kind))
    return seen


def legend_entries(ax, seen: set) -> None:
    """Legend proxies of the markers drawn (grey), after the curves' entries."""
    for kind, name in sorted(seen):
        if kind == "mode":
            ax.plot([], [], MODE_MARKERS[name], color="0.3", mec="0.15", mew=0.5, ls="none", label=f"{name} failure")
    for kind, name in sorted(seen):
        if kind == "stop":
            ax.plot([], [], STOP_MARKERS.get(name, "*"), mfc="none", mec="0.3", ls="none",
                    label=f"no failure: {STOP_WORDS.get(name, name)}")
    if ("located", "curve") in seen:
        ax.plot([], [], "d", color="0.15", ls="none", label="mode changes (located on the event curves)")
    if ("located", "mode") in seen:
        ax.plot([], [], "d", color="0.15", mfc="white", ls="none", label="mode changes (between cases, linear)")
    if ("located", "zero") in seen:
        ax.plot([], [], "|", color="0.15", ms=10, ls="none", label=r"$d = 0$ at the critical inflation (closed form)")


def _located_changes(path: Path, formula: str) -> dict:
    """``{(J0, rho): {(r0_before, r0_after): (r0, d)}}`` of the located mode changes under ``formula``."""
    from membrane_cli.tables import read_table

    out: dict = {}
    if not path.is_file():
        return out
    ch = read_table(path)
    for r in ch.itertuples(index=False):
        if r.status == "located" and r.formula == formula and not str(r.change).startswith("critical"):
            out.setdefault((float(r.J0), float(r.rho)), {})[(float(r.r0_before), float(r.r0_after))] = (
                float(r.r0), float(r.d_bar))
    return out


def map_figures(run_dir: Path, spec: FailureMapSpec) -> list[Path]:
    """One figure per J0 (Figs. 4.17-4.20) under the spec's formula, and the two formulas compared."""
    with context(**spec.figure_options()):
        return _map_figures(Path(run_dir), spec.energy_formula, spec.format)


def _map_figures(run_dir: Path, formula: str, fmt: str) -> list[Path]:
    from matplotlib.lines import Line2D

    from membrane_cli.tables import read_table

    plt = pyplot()
    df = read_table(run_dir / "tables" / TABLE)
    changes = _located_changes(run_dir / "tables" / CHANGES_TABLE, formula)
    written = []
    for J0, gJ in df.groupby("J0", sort=True):
        fig, ax = plt.subplots()
        seen = map_axes(ax, gJ, formula, float(J0), changes=changes)
        legend_entries(ax, seen)
        ax.set_xlabel(r"inflation $r_0/R$")
        ax.set_ylabel(r"indenter displacement at failure $d/(2r_0)$")
        ax.set_ylim(0.0, 1.0)
        # pad: the markers of cases at the support (d/(2 r0) = 1) stand half above the axes
        ax.set_title(parameters(J0=J0, pressure="volume") + ", " + FORMULA_WORDS[formula], fontsize="medium", pad=10)
        legend(ax, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        number = THESIS_FIGURES.get(float(J0))
        stem = f"fig{number}_failure_map_J{J0:g}" if number else f"failure_map_J{J0:g}"
        footnote(ax, "straight lines between the computed cases")
        written.append(save(fig, run_dir / "figures" / f"{stem}.{fmt}"))
    J0s = sorted(df["J0"].unique())
    if not J0s:
        return written
    w, h = plt.rcParams["figure.figsize"]
    fig, axes = plt.subplots(1, len(J0s), figsize=(0.8 * w * len(J0s) + 2.0, h), squeeze=False, sharey=True)
    seen: set = set()
    located = {f: _located_changes(run_dir / "tables" / CHANGES_TABLE, f) for f in ("corrected", "thesis")}
    for i, (ax, J0) in enumerate(zip(axes[0], J0s)):
        gJ = df[df["J0"] == J0]
        # the mode markers on both formulas' curves: a few cases per curve read as a continuous
        # line without them, and a case without failure under one formula is its stop marker
        seen |= map_axes(ax, gJ, "corrected", float(J0), ls="-", label=i == 0, changes=located["corrected"])
        seen |= map_axes(ax, gJ, "thesis", float(J0), ls="--", label=False, changes=located["thesis"])
        ax.set_title(rf"$J_0 = {J0:g}$", fontsize="medium")
        ax.set_xlabel(r"inflation $r_0/R$")
        ax.set_ylim(0.0, 1.0)
    axes[0][0].set_ylabel(r"indenter displacement at failure $d/(2r_0)$")
    last = axes[0][-1]
    h_, l_ = axes[0][0].get_legend_handles_labels()
    h_ += [Line2D([], [], color="0.3", ls="-"), Line2D([], [], color="0.3", ls="--")]
    l_ += [FORMULA_WORDS["corrected"], FORMULA_WORDS["thesis"]]
    proxies = fig.add_axes((0, 0, 0, 0))  # the markers' legend entries, drawn nowhere
    proxies.set_visible(False)
    legend_entries(proxies, seen)
    more = proxies.get_legend_handles_labels()
    h_, l_ = h_ + more[0], l_ + more[1]
    legend(last, h_, l_, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.suptitle("governing failure under each penetration energy, volume-controlled", fontsize="medium")
    written.append(save(fig, run_dir / "figures" / f"failure_map_formulas.{fmt}"))
    return written
