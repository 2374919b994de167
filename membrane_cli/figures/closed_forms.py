"""Figures of the closed-form commands: Fig. 2.8 (penetration energy), Fig. 4.16 (critical
inflation by mode) and the inflation pressure p R/G against r0/R (3.12), drawn from the tables.

Every figure takes the run's figure options (``figure_size``, ``font_size``, ``style``) and the
shared look of :mod:`membrane_cli.figures.style`.  The tables are read into numpy columns
(:func:`membrane_cli.tables.read_columns`), not pandas: these commands compute in a few
hundredths of a second, and importing pandas was a seventh of their time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from membrane_cli.figures.style import claim, context, legend, pyplot, save, set_title
from membrane_cli.specs import CriticalInflationSpec, PenetrationEnergySpec


def _groups(cols: dict, key: str):
    """``(value, {column: rows of that value})`` for each value of ``key`` in order of first
    appearance (pandas' ``groupby(key, sort=False)``)."""
    values = cols[key]
    for v in dict.fromkeys(values.tolist()):
        mask = values == v
        yield v, {k: c[mask] for k, c in cols.items()}


def penetration_figure(run_dir: Path, spec: PenetrationEnergySpec) -> Path:
    """Fig. 2.8: E_p/(A G) against rho/R for each J0, corrected (solid) and printed (dashed)."""
    from membrane_cli.tables import read_columns

    run_dir = Path(run_dir)
    df = read_columns(run_dir / "tables" / "penetration_energy.csv")
    with context(**spec.figure_options()):
        plt = pyplot()
        fig, ax = plt.subplots()
        groups = list(_groups(df, "J0"))
        for k, (J0, g) in enumerate(groups):
            color = f"C{k % 10}"
            # a marker per J0, staggered along the curves: the curves of J0 >= 5 lie within a
            # line width of each other, and colour alone does not part them (nor in greyscale)
            n = len(g["rho"])
            step = max(1, n // 8)
            mk = dict(marker=J0_MARKERS[k % len(J0_MARKERS)], ms=4.5, mec="0.15", mew=0.4,
                      markevery=(min(n - 1, (k * step) // max(1, len(groups))), step))
            ax.plot(g["rho"], g["E_p_over_AG"], "-", color=color, label=rf"$J_0 = {J0:g}$", **mk)
            ax.plot(g["rho"], g["E_p_thesis_over_AG"], "--", color=color, **mk)
            if "E_p_quadrature_over_AG" in g:
                step = max(1, len(g["rho"]) // 12)
                ax.plot(g["rho"][::step], g["E_p_quadrature_over_AG"][::step], "o", mfc="none", color=color, ms=4)
        ax.axhline(0.0, color="0.3", lw=0.8, ls=":")
        ax.axhline(1.0, color="0.3", lw=0.8, ls=":")
        ax.plot([], [], "-", color="0.3", label="corrected (integral 2.212)")
        ax.plot([], [], "--", color="0.3", label="printed closed form (2.227)")
        ax.plot([], [], ":", color="0.3", label=r"limits $\rho/R \to 0$: 0 and 1 (2.233)")
        if "E_p_quadrature_over_AG" in df:
            ax.plot([], [], "o", mfc="none", color="0.3", label="quadrature of 2.212")
        ax.set_xlabel(r"indenter radius $\rho/R$")
        ax.set_ylabel(r"penetration energy $E_p/(AG)$, $A = 4\pi R^2$")
        legend(ax)
        return save(fig, run_dir / "figures" / f"fig2_08_penetration_energy.{spec.format}")


#: the marker of each J0's curves in Fig. 2.8
J0_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "h")

#: the E_p formulas in a title
FORMULA_TITLE = {"corrected": r"corrected $E_p$ (integral 2.212)", "thesis": r"printed $E_p$ (closed form 2.227)"}


def _rho_label(rho):
    return r"$\rho/R \to 0$" if rho == 0 else rf"$\rho/R = {rho:g}$"


def critical_figures(run_dir: Path, spec: CriticalInflationSpec) -> list[Path]:
    """Fig. 4.16 (critical inflation by mode) and the inflation pressure p R/G against r0/R.

    Fig. 4.16: the governing critical inflation per rho (solid; dashed beyond the
    inflation-pressure maximum, reachable under volume control only), the other criterion dotted
    where it does not govern, the pressure maximum, and the located J0 where the mode changes
    (from the manifest's ``crossovers``).  The pressure figure: p R/G of 3.12 per J0, solid up to
    the pressure maximum (located, o), dashed beyond it (unstable at fixed pressure) and dotted
    beyond local failure r0/R = sqrt(J0) (X).  Each figure is built only by the process whose
    share it is (:func:`~membrane_cli.figures.style.claim`; in-process: this one).
    """
    run_dir = Path(run_dir)
    figs = run_dir / "figures"
    out = [figs / f"fig4_16_critical_inflation.{spec.format}", figs / f"inflation_pressure.{spec.format}"]
    with context(**spec.figure_options()):
        if claim():
            _critical_figure(run_dir, spec.formula, out[0])
        if claim():
            _pressure_figure(run_dir, out[1])
    return out


def _crossovers(run_dir: Path) -> dict[float, list[float]]:
    """The located crossover J0 of each rho, from the manifest (the table's J0 grid only
    brackets it)."""
    import json

    out: dict[float, list[float]] = {}
    try:
        for c in json.loads((run_dir / "manifest.json").read_text()).get("crossovers") or []:
            if c.get("crossover_J0") is not None:
                out.setdefault(float(c["rho"]), []).append(float(c["crossover_J0"]))
    except (OSError, ValueError):
        pass
    return out


#: the failure modes in the legend of Fig. 4.16, and their colours when one rho is drawn
MODE_WORDS = {"local": r"local failure ($r_0/R = \sqrt{J_0}$)", "energy": r"energy failure ($E = E_p$)"}
MODE_COLOR = {"local": "C0", "energy": "C3"}


def _critical_figure(run_dir: Path, formula: str, path: Path) -> Path:
    """Fig. 4.16 from ``tables/critical_inflation.csv``."""
    from membrane_cli.tables import read_columns

    plt = pyplot()
    df = read_columns(run_dir / "tables" / "critical_inflation.csv")
    crossovers = _crossovers(run_dir)
    fig, ax = plt.subplots()
    groups = list(_groups(df, "rho"))
    # one rho (the thesis's rho -> 0): the mode by colour; several: the rho by colour, the mode by width
    by_rho = len(groups) > 1
    width = {"local": 2.6, "energy": 1.3} if by_rho else {"local": 2.2, "energy": 2.2}
    any_beyond, n_changes = False, 0
    for k, (rho, g) in enumerate(groups):
        color = f"C{k % 10}"
        any_beyond |= _governing(ax, rho, g, color if by_rho else None, width)
        for Jc in crossovers.get(float(rho)) or []:
            _crossover(ax, Jc, n_changes, rho, color if by_rho else None)
            n_changes += 1
        if k == 0:
            _reference(ax, rho, g, color if by_rho else None)
        if np.all(g["r0_crit"] <= 1.0 + 1e-12) and np.all(g["mode"].astype(str) == "energy"):
            ax.annotate(r"any inflation already stores more than $E_p$ (which $\to 0$ as $\rho/R \to 0$)",
                        xy=(g["J0"].mean(), 1.0), xytext=(0, 6), textcoords="offset points", ha="center",
                        fontsize="x-small", color=color if by_rho else MODE_COLOR["energy"])
        if k == 0:
            ax.plot(g["J0"], g["r0_pmax"], "-", color="0.55", lw=0.9, label="inflation-pressure maximum")
    if by_rho:
        ax.plot([], [], "-", color="0.3", lw=width["local"], label="thick: local failure governs")
        ax.plot([], [], "-", color="0.3", lw=width["energy"], label="thin: energy failure governs")
    if any_beyond:
        ax.plot([], [], "--", color="0.3", label="beyond the pressure maximum\n(volume control only)")
    ax.set_xlabel(r"Varga parameter $J_0$")
    ax.set_ylabel(r"critical inflation $r_0/R$")
    set_title(ax, f"inflation of immediate failure, {FORMULA_TITLE[formula]}", fontsize="medium")
    legend(ax, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return save(fig, path)


def _governing(ax, rho, g, rho_color, width) -> bool:
    """The governing critical inflation of one rho, each mode where it governs: solid up to the
    pressure maximum, dashed beyond it.  ``rho_color`` None: the mode by colour (one rho).
    Returns whether any of it lies beyond the maximum."""
    r0c, modes, pmax = g["r0_crit"], g["mode"].astype(str), g["r0_pmax"]
    local_governs = np.isfinite(np.where(modes == "local", r0c, np.nan)).any()
    beyond = False
    for mode in ("local", "energy"):
        y = np.where(modes == mode, r0c, np.nan)
        if not np.isfinite(y).any():
            continue
        color = rho_color or MODE_COLOR[mode]
        # beyond the inflation-pressure maximum: reachable under volume control only (dashed)
        stable = np.where(y <= pmax, y, np.nan)
        unstable = np.where(y > pmax, y, np.nan)
        label = _rho_label(rho) if rho_color else f"{MODE_WORDS[mode]}, {_rho_label(rho)}"
        ax.plot(g["J0"], stable, "-", color=color, lw=width[mode],
                label=None if rho_color and mode == "energy" and local_governs else label)
        ax.plot(g["J0"], unstable, "--", color=color, lw=width[mode])
        beyond |= bool(np.isfinite(unstable).any())
    return beyond


def _crossover(ax, Jc: float, n: int, rho, rho_color) -> None:
    """A located change of the governing mode at J0 = Jc, the n-th on the figure."""
    ax.axvline(Jc, color=rho_color or "0.5", lw=0.8, ls="-.", zorder=1)
    ax.annotate(rf"$J_0 = {Jc:.5g}$: the mode changes" + (f" ({_rho_label(rho)})" if rho_color else ""),
                xy=(Jc, 0.98 - 0.05 * n), xycoords=("data", "axes fraction"), xytext=(4, 0),
                textcoords="offset points", fontsize="x-small", va="top", color=rho_color or "0.35")


def _reference(ax, rho, g, rho_color) -> None:
    """The other criterion where it does not govern, dotted, for reference (the first rho)."""
    modes = g["mode"].astype(str)
    for mode, col, text in (("local", "r0_local", r"$r_0/R = \sqrt{J_0}$ where it does not govern"),
                            ("energy", "r0_energy", r"$E(r_0) = E_p$ where it does not govern")):
        yref = np.where(modes != mode, g[col], np.nan)
        if np.isfinite(yref).any():
            ax.plot(g["J0"], yref, ":", color=rho_color or MODE_COLOR[mode], lw=0.9,
                    label=text + (f", {_rho_label(rho)}" if rho_color else ""))


def _pressure_figure(run_dir: Path, path: Path) -> Path:
    """p R/G of 3.12 against r0/R per J0 from ``tables/inflation_pressure.csv``."""
    from membrane_cli.core.critical import pressure_maximum
    from membrane_cli.tables import read_columns

    plt = pyplot()
    pt = read_columns(run_dir / "tables" / "inflation_pressure.csv")
    fig, ax = plt.subplots()
    for k, (J0, g) in enumerate(_groups(pt, "J0")):
        color = f"C{k % 10}"
        r0, p = g["r0"], g["p"]
        r_loc = float(np.sqrt(J0))
        r_max, p_max = (float(v) for v in pressure_maximum(J0))
        ok = r0 <= min(r_max, r_loc)
        ax.plot(np.where(ok, r0, np.nan), np.where(ok, p, np.nan), "-", color=color, lw=1.6, label=rf"$J_0 = {J0:g}$")
        unstable = (r0 >= r_max) & (r0 <= r_loc)
        ax.plot(np.where(unstable, r0, np.nan), np.where(unstable, p, np.nan), "--", color=color, lw=1.4)
        failed = r0 >= r_loc
        ax.plot(np.where(failed, r0, np.nan), np.where(failed, p, np.nan), ":", color=color, lw=1.0)
        if r_max <= r0.max():
            ax.plot([r_max], [p_max], "o", color=color, ms=5, mec="0.15", mew=0.5, zorder=5)
        if r_loc <= r0.max():
            ax.plot([r_loc], [np.interp(r_loc, r0, p)], "X", color=color, ms=7, mec="0.15", mew=0.5, zorder=5)
    ax.plot([], [], "o", color="0.3", label="pressure maximum (located)")
    ax.plot([], [], "--", color="0.3", label="beyond it: unstable at fixed pressure")
    ax.plot([], [], "X", color="0.3", label=r"local failure, $r_0/R = \sqrt{J_0}$")
    ax.plot([], [], ":", color="0.3", label="beyond local failure")
    ax.set_xlabel(r"inflation $r_0/R$")
    ax.set_ylabel(r"inflation pressure $p R/G$ (3.12)")
    set_title(ax, "the inflated sphere", fontsize="medium")
    legend(ax, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return save(fig, path)
