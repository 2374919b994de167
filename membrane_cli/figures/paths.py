"""Quantities along the indentation path against d/(2 r0): the thesis's Figs. 4.2-4.15.

:func:`draw_quantity` draws one quantity of one or more cases into a given Axes; the CLI's run
folder figures (:func:`path_figures`) and :meth:`membrane_cli.results.IndentResult.plot` both
use it, so a notebook gets the CLI's figure.  What a reader finds on every figure:

* the axis labels say the scaling in words and symbols (``indenter force F/(G r0)``, contact
  areas in % of the membrane's area 4 pi R^2);
* the constant parameters in the title, the varying ones in the legend (as ratios rho/R, r0/R);
* failure thresholds (E = E_p, J = J0) drawn and labelled;
* event markers under the chosen E_p formula only (the other formula's energy failure is not
  drawn), never clipped at d = 0, and events closer than a marker's width (shank contact and
  local failure 3e-5 apart) drawn as one marker carrying both names;
* curves drawn through the computed states by monotone cubic (PCHIP) interpolation in the
  path's arclength (no overshoot, folds in d kept), which the footnote says;
* a log axis where a quantity's values span a decade or more (E/E_p over several cases).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from membrane_cli.figures.style import (
    HOLLOW,
    LINE_STYLES,
    MARKS,
    claim,
    footnote,
    legend,
    parameters,
    pyplot,
    save,
    set_title,
    threshold,
)

X_LABEL = r"indenter displacement $d/(2r_0)$"


@dataclass(frozen=True)
class Quantity:
    """One path figure: its column, file stem (thesis figure number), label and threshold."""

    column: str
    stem: str
    label: str
    threshold: tuple[float, str] | None = None
    log_ok: bool = False  # positive and unbounded: a log axis when it spans LOG_SPAN or more
    pressures: tuple[str, ...] = ("volume", "constant")  # the runs that need it


ENERGY = "{energy}"  # placeholder column: E_over_Ep or E_over_Ep_thesis by the chosen formula

QUANTITIES: tuple[Quantity, ...] = (
    Quantity("phi_c1_bar", "fig4_02_phi_c1", r"edge of the contact with the indenter $\phi_{c_1}/\pi$"),
    Quantity("area_c1_pct", "fig4_03_area_c1",
             "reference area on the indenter\n" r"$100\,A_{c_1}/(4\pi R^2)$ (% of the undeformed membrane)"),
    Quantity("phi_c2_bar", "fig4_04_phi_c2", r"edge of the contact with the support $\phi_{c_2}/\pi$"),
    Quantity("area_c2_pct", "fig4_05_area_c2",
             "reference area on the support\n" r"$100\,A_{c_2}/(4\pi R^2)$ (% of the undeformed membrane)"),
    Quantity("lambda_0_bar", "fig4_06_lambda_0", r"stretch at the indenter's pole $\lambda(0)/r_0$"),
    Quantity("lambda_pi_bar", "fig4_07_lambda_pi", r"stretch at the support's pole $\lambda(\pi)/r_0$"),
    # under constant pressure p/p0 = 1 throughout: the volume figure (4.13) says what changes
    Quantity("p_bar", "fig4_08_pressure", r"pressure $p/p_0$", log_ok=True, pressures=("volume",)),
    Quantity("F_bar", "fig4_09_force", r"indenter force $F/(G r_0)$"),
    Quantity("u_c2_over_rho", "fig4_10_u_c2", r"radius of the support contact $u(\phi_{c_2})/\rho$"),
    Quantity("V_over_V0", "fig4_13_volume_ratio", r"enclosed volume $V/V_0$", log_ok=True,
             pressures=("constant",)),
    Quantity(ENERGY, "fig4_11_energy_ratio", r"stored energy $E/E_p$",
             threshold=(1.0, r"energy failure, $E = E_p$"), log_ok=True),
    Quantity("J_max_over_J0", "fig4_12_dilation_ratio", r"largest areal dilation $\max\,J/J_0$",
             threshold=(1.0, r"local failure, $J = J_0$")),
)

#: the thesis's figure numbers under constant pressure (4.13-4.15 repeat 4.11, 4.12 there)
CONSTANT_STEMS = {"fig4_11_energy_ratio": "fig4_14_energy_ratio",
                  "fig4_12_dilation_ratio": "fig4_15_dilation_ratio"}

#: E_p formula in words, for the energy figure's label
FORMULA_WORDS = {"corrected": r"(corrected $E_p$, integral 2.212)", "thesis": r"(printed $E_p$, 2.227)"}

#: marker and name of each event kind the path figures mark (style.MARKS; the requested end
#: is not an event)
EVENTS: dict[str, tuple[str, str]] = {k: v for k, v in MARKS.items() if k != "end_reached"}
#: a log axis for a quantity whose largest value is this many times its smallest (E/E_p of
#: several cases spans 7 to 216 and more; J/J0 is bounded by 1 and stays linear)
LOG_SPAN = 20.0
#: events closer than this fraction of both axes' spans are one marker
MERGE_FRACTION = 0.02

#: legend entries of merged markers (marker in a ring), per Axes, for :func:`finish_legend`
_MERGED: "weakref.WeakKeyDictionary[Any, list]" = weakref.WeakKeyDictionary()


def quantities(pressure: str) -> list[Quantity]:
    """The path figures a run with this pressure mode needs, with its figure numbers."""
    out = []
    for q in QUANTITIES:
        if pressure not in q.pressures:
            continue
        if pressure == "constant" and q.stem in CONSTANT_STEMS:
            q = Quantity(q.column, CONSTANT_STEMS[q.stem], q.label, q.threshold, q.log_ok, q.pressures)
        out.append(q)
    return out


def energy_column(energy_formula: str) -> str:
    return "E_over_Ep" if energy_formula == "corrected" else "E_over_Ep_thesis"


@dataclass
class CaseCurve:
    """One case's rows and its parameters.  ``frame`` holds the case table's columns: a
    DataFrame (:meth:`membrane_cli.results.IndentResult.plot`) or numpy columns
    (:func:`membrane_cli.tables.read_columns`: the run's figures, whose workers then never
    import pandas); the figures read it through :func:`values`, :func:`n_rows`, :func:`last_row`.
    """

    label: str
    frame: Any
    pressure: str = "volume"
    material: str = "varga"
    J0: float | None = None
    rho: float | None = None
    r0: float | None = None
    stop_reason: str | None = None
    color: str | None = None
    extra: dict = field(default_factory=dict)


def values(frame, name: str):
    """Column ``name`` of a case's rows as a float array."""
    import numpy as np

    return np.asarray(frame[name], dtype=float)


def has_values(curve: "CaseCurve", column: str) -> bool:
    """Whether a case has any value of ``column`` to draw."""
    import numpy as np

    return column in curve.frame and not np.isnan(values(curve.frame, column)).all()


def n_rows(frame) -> int:
    """The number of rows of a DataFrame or of numpy columns."""
    if isinstance(frame, Mapping):
        return len(next(iter(frame.values()), ()))
    return len(frame)


def last_row(frame) -> dict | None:
    """The last row as {column: value}, None without rows."""
    n = n_rows(frame)
    if not n:
        return None
    if isinstance(frame, Mapping):
        return {k: (v[n - 1].item() if hasattr(v[n - 1], "item") else v[n - 1]) for k, v in frame.items()}
    return frame.iloc[-1].to_dict()


# --- smooth curves through computed states ------------------------------------------------------
def _arclength(d, l):
    """Cumulative arclength of the path in (d/(2 r0), lam(0)/r0), the continuation's own
    coordinates: increasing along the path even where d folds back."""
    import numpy as np

    ds = np.hypot(np.diff(d), np.diff(l))
    return np.concatenate([[0.0], np.cumsum(ds)])


def smooth(d, y, l=None, n: int = 400):
    """(d, y) densely along the path by PCHIP through the computed states, parametrised by
    arclength in (d, ``l``) (``l``: lam(0)/r0; None: d alone).  States closer than 1e-12 in
    arclength are merged (an event and the state just past it).  scipy's PchipInterpolator's
    values, without importing scipy into a figure worker (:mod:`membrane_cli.core.cubic`)."""
    import numpy as np

    from membrane_cli.core.cubic import pchip

    d, y = np.asarray(d, float), np.asarray(y, float)
    ok = np.isfinite(d) & np.isfinite(y)
    if l is not None:
        l = np.asarray(l, float)
        ok &= np.isfinite(l)
    d, y = d[ok], y[ok]
    if d.size < 3:
        return d, y
    s = _arclength(d, l[ok] if l is not None else d)
    keep = np.concatenate([[True], np.diff(s) > 1e-12])
    s, d, y = s[keep], d[keep], y[keep]
    if s.size < 3:
        return d, y
    t = np.union1d(np.linspace(s[0], s[-1], n), s)
    return pchip(s, d)(t), pchip(s, y)(t)


# --- events --------------------------------------------------------------------------------------
def _event_list(df, energy_formula: str) -> list[tuple[int, str]]:
    """(row index, kind) of the events of a case table to mark, in path order: energy failure
    only under the chosen formula; profiles and the requested end are not events.  A failure
    at the inflated sphere (d = 0, its threshold exceeded before any indentation) is
    ``*_at_inflation``, marked apart from a crossing."""
    out = []
    if "event" not in df:
        return out
    d = values(df, "d_bar")
    for i, cell in enumerate(list(df["event"])):
        if not isinstance(cell, str) or not cell:
            continue
        for item in cell.split(";"):
            kind, _, formula = item.strip().partition(":")
            if kind not in EVENTS:
                continue
            if kind == "energy_failure" and formula and formula != energy_formula:
                continue
            if kind in ("local_failure", "energy_failure") and d[i] == 0.0:
                kind = kind.replace("_failure", "_at_inflation")
            out.append((i, kind))
    return out


def _clusters(points: list[tuple[float, float, str]], xspan: float, yspan: float, ylog: bool):
    """Group events (x, y, kind) of one case that would overlap on the figure."""
    groups: list[list[tuple[float, float, str]]] = []

    def close(a, b):
        ya, yb = (math.log10(a[1]), math.log10(b[1])) if ylog and a[1] > 0 and b[1] > 0 else (a[1], b[1])
        return abs(a[0] - b[0]) <= MERGE_FRACTION * xspan and abs(ya - yb) <= MERGE_FRACTION * yspan

    for p in points:
        for g in groups:
            if any(close(p, q) for q in g):
                g.append(p)
                break
        else:
            groups.append([p])
    return groups


def _span(values, log: bool) -> float:
    import numpy as np

    v = np.asarray([x for x in values if x is not None and np.isfinite(x) and (x > 0 or not log)], float)
    if v.size == 0:
        return 1.0
    if log:
        v = np.log10(v)
    s = float(v.max() - v.min())
    return s if s > 0 else max(abs(float(v.max())), 1.0)


def draw_quantity(ax, curves: Sequence[CaseCurve], column: str, *, energy_formula: str = "corrected",
                  events: bool = True, line_kw: Mapping[str, Any] | None = None, smooth_curves: bool = True,
                  quantity: Quantity | None = None) -> bool:
    """Draw ``column`` of every case against d/(2 r0) into ``ax``: curves, thresholds, events.

    ``column`` may be ``"{energy}"`` or ``"E_over_Ep"``: the ratio under ``energy_formula``.
    Returns False (and draws nothing) when no case has a value of it (E/E_p of the neo-Hookean
    material).
    """
    import matplotlib
    import numpy as np

    if column in (ENERGY, "E_over_Ep", "E_over_Ep_thesis"):
        q = next(q for q in QUANTITIES if q.column == ENERGY)
        column = energy_column(energy_formula)
    else:
        q = quantity or next((q for q in QUANTITIES if q.column == column), Quantity(column, column, column))
    have = [c for c in curves if has_values(c, column)]
    if not have:
        return False
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]  # no pyplot: a notebook's backend stays
    all_y = np.concatenate([values(c.frame, column) for c in have])
    all_d = np.concatenate([values(c.frame, "d_bar") for c in have])
    pos = all_y[np.isfinite(all_y)]
    ylog = bool(q.log_ok and pos.size and pos.min() > 0 and pos.max() / pos.min() >= LOG_SPAN)
    xspan = _span(all_d, False)
    yspan = _span(list(all_y) + ([q.threshold[0]] if q.threshold else []), ylog)
    seen: dict[tuple[str, ...], None] = {}
    for k, c in enumerate(curves):
        if c not in have:
            continue
        color = c.color or colors[k % len(colors)]
        df = c.frame
        d, y = values(df, "d_bar"), values(df, column)
        l = values(df, "lambda_0_bar") if "lambda_0_bar" in df else None
        xs, ys = smooth(d, y, l) if smooth_curves else (d, y)
        label = c.label or None
        if label and d.size and float(np.nanmax(d)) == 0.0:
            label += " (fails at inflation)"  # its one state is at d = 0: no line to see
        ls = LINE_STYLES[k % len(LINE_STYLES)] if len(curves) > 1 else "-"
        ax.plot(xs, ys, ls=ls, color=color, lw=1.6, label=label, **dict(line_kw or {}))
        if not events:
            continue
        pts = [(float(d[i]), float(y[i]), kind) for i, kind in _event_list(df, energy_formula)
               if np.isfinite(y[i])]
        marked = {p[2].replace("_at_inflation", "_failure") for p in pts}
        if c.stop_reason in EVENTS and c.stop_reason not in marked and len(d) and np.isfinite(y[-1]):
            # a stop its table does not name as an event (a solver failure): marked at the end
            pts.append((float(d[-1]), float(y[-1]), c.stop_reason))
        for group in _clusters(pts, xspan, yspan, ylog):
            kinds = tuple(sorted({p[2] for p in group}, key=list(EVENTS).index))
            x0, y0, _ = next(p for p in group if p[2] == kinds[0])
            _marker(ax, x0, y0, kinds, color)
            seen[kinds] = None
    if q.threshold is not None:
        threshold(ax, q.threshold[0], q.threshold[1])
    if ylog:
        ax.set_yscale("log")
    for kinds in seen:
        _marker(ax, None, None, kinds, "0.3", label=merged_words(kinds))
    label = q.label
    if column.startswith("E_over_Ep"):
        label += f"\n{FORMULA_WORDS[energy_formula]}"
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(label)
    ax.set_xlim(left=0.0)
    return True


def merged_words(kinds: Sequence[str]) -> str:
    """The legend words of a marker of several kinds: ``local failure + wrinkling``; failures
    already at inflation said once (``local + energy failure already at inflation``)."""
    at = [k for k in kinds if k.endswith("_at_inflation")]
    words = [EVENTS[k][1] for k in kinds if k not in at]
    if len(at) == 1:
        words.insert(0, EVENTS[at[0]][1])
    elif at:
        words.insert(0, " + ".join(k.split("_")[0] for k in at) + " failure already at inflation")
    return " + ".join(words)


def _marker(ax, x, y, kinds: tuple[str, ...], color, label: str | None = None) -> None:
    """An event marker (one kind), or one marker of several kinds: the first kind's marker inside
    the second kind's outline (local failure in a circle: with energy failure; in a triangle:
    with shank contact).  Drawn over the axes' frame (``clip_on=False``) so a marker at d = 0 is
    whole."""
    marker = EVENTS[kinds[0]][0]
    hollow = kinds[0] in HOLLOW
    xs, ys = ([] if x is None else [x]), ([] if y is None else [y])
    kw = dict(ls="none", clip_on=False, zorder=5)
    h = ax.plot(xs, ys, marker, ms=7, mfc="none" if hollow else color, mec="0.15" if not hollow else color,
                mew=0.6 if not hollow else 1.4, color=color, **kw)[0]
    if len(kinds) > 1:
        ring = ax.plot(xs, ys, EVENTS[kinds[1]][0], ms=14, mfc="none", mec=color, mew=1.0, **kw)[0]
        if label is not None:
            h.set_label(None)
            ring.set_label(None)
            _MERGED.setdefault(ax, []).append(((h, ring), label))
            return
    if label is not None:
        h.set_label(label)


def finish_legend(ax, **kw):
    """The legend with merged-event entries (marker in a ring) drawn as one handle."""
    from matplotlib.legend_handler import HandlerTuple

    handles, labels = ax.get_legend_handles_labels()
    for hs, text in _MERGED.get(ax, []):
        handles.append(hs)
        labels.append(text)
    return legend(ax, handles, labels, handler_map={tuple: HandlerTuple(ndivide=1)}, **kw)


# --- run-folder figures --------------------------------------------------------------------------
def vary(curves: Sequence[CaseCurve]) -> list[str]:
    """Which of J0, rho, r0 differ between the cases."""
    return [k for k in ("J0", "rho", "r0") if len({getattr(c, k) for c in curves}) > 1]


def title(curves: Sequence[CaseCurve]) -> str:
    """The parameters every case shares, for the figure's title."""
    v = vary(curves)
    c0 = curves[0]
    kw = {k: (None if k in v else getattr(c0, k)) for k in ("J0", "rho", "r0")}
    pressures = {c.pressure for c in curves}
    return parameters(**kw, pressure=c0.pressure if len(pressures) == 1 else None, material=c0.material)


def path_figures(curves: Sequence[CaseCurve], figures_dir: Path, *, pressure: str, energy_formula: str,
                 fmt: str = "png") -> list[Path]:
    """Every path figure of a run (those its pressure mode needs), cases overlaid."""
    plt = pyplot()
    written = []
    n_states = sum(n_rows(c.frame) for c in curves)
    note = (f"curves: monotone cubic interpolation through the {n_states} computed states"
            if len(curves) == 1 else "curves: monotone cubic interpolation through the computed states")
    for q in quantities(pressure):
        path = Path(figures_dir) / f"{q.stem}.{fmt}"
        column = energy_column(energy_formula) if q.column == ENERGY else q.column
        if not any(has_values(c, column) for c in curves):
            continue  # E/E_p and max J/J0 of the neo-Hookean material
        if not claim():
            written.append(path)  # another process's share: not built here (style.share)
            continue
        fig, ax = plt.subplots()
        draw_quantity(ax, curves, q.column, energy_formula=energy_formula, quantity=q)
        set_title(ax, title(curves), fontsize="medium")
        finish_legend(ax)
        footnote(ax, note)
        written.append(save(fig, path))
    return written
