"""``membrane fit`` figure: the fitted force-indentation curve over the data, residuals below.

Drawn from the run folder's tables only (``fit_points.csv``, ``fit_curve.csv``,
``fit_parameters.csv``, ``fit_failure.csv``), in the data's units.
"""

from __future__ import annotations

import math
from pathlib import Path

from membrane_cli.figures.style import PRESSURE_WORDS, context, legend, pyplot, save

#: marker of a predicted failure mode (the printed formula's hollow, as in the indent figures)
_MARKERS = {"local": "X", "energy": "o"}
_PRETTY = {"G": "G", "J0": r"J_0", "r0": r"r_0/R", "R": "R", "rho": r"\rho/R"}
#: units as printed (the micro sign)
_SHOW = {"um": "\u00b5m", "uN": "\u00b5N"}


def _show(unit: str) -> str:
    return _SHOW.get(unit, unit)


def _ci_text(name: str, row) -> str:
    value, lo, hi, unit = row["value"], row["ci95_lo"], row["ci95_hi"], row["unit"]
    unit = "" if not isinstance(unit, str) else unit
    unit = {"N/m": r"\,\mathrm{N/m}", "": ""}.get(unit, rf"\,\mathrm{{{unit}}}")
    head = rf"${_PRETTY.get(name, name)} = {value:.4g}{unit}$"  # (G in N/m; J0, r0 have none)
    if bool(row.get("fixed", False)) is True:
        return head + " (fixed)"
    if isinstance(lo, float) and math.isnan(lo):
        return head
    hi_s = "\\infty" if hi == math.inf else f"{hi:.4g}"
    return head + rf"  $[{lo:.4g},\ {hi_s}]$"


def fit_figure(run_dir: Path, spec) -> list[Path]:
    """``figures/fit.<format>`` in the run's figure options (size, font, style); returns the
    files written."""
    with context(**spec.figure_options()):
        return _fit_figure(run_dir, spec)


def _fit_figure(run_dir: Path, spec) -> list[Path]:
    import numpy as np

    from membrane_cli.tables import read_table

    plt = pyplot()
    run_dir = Path(run_dir)
    tdir = run_dir / "tables"
    pts = read_table(tdir / "fit_points.csv")
    curve = read_table(tdir / "fit_curve.csv")
    params = read_table(tdir / "fit_parameters.csv").set_index("name")
    fail_path = tdir / "fit_failure.csv"
    fails = _failure_rows(read_table(fail_path)) if fail_path.is_file() else []
    lu, fu = _show(spec.length_unit), _show(spec.force_unit)

    w, h = plt.rcParams["figure.figsize"]  # the one-panel size: the residual panel goes below
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(w, h * 1.42), sharex=True,
                                  gridspec_kw={"height_ratios": [3, 1.2], "hspace": 0.08})
    beyond = pts["beyond_stop"].astype(bool).to_numpy()
    fitted = pts["fitted"].astype(bool).to_numpy()
    inside = fitted & ~beyond
    d, F = pts["d"].to_numpy(float), pts["F"].to_numpy(float)
    ax.plot(d[inside], F[inside], "o", ms=4.5, mfc="none", mec="0.15", mew=0.9, label="data",
            zorder=3)
    if beyond.any():
        ax.plot(d[beyond], F[beyond], "x", ms=6, color="C3", mew=1.2,
                label="data beyond the model's stop", zorder=3)
    # the x range holds the data and every predicted failure
    x_top = max([float(np.nanmax(d)) * 1.04] + [float(row["d"]) * 1.04 for row in fails])
    cd, cF = curve["d"].to_numpy(float), curve["F"].to_numpy(float)
    keep = cd <= x_top
    ax.plot(cd[keep], cF[keep], "-", color="C0", lw=1.8, label="fitted model", zorder=2)
    _draw_failures(ax, fails)
    rms = float(np.sqrt(np.nanmean(pts["residual"].to_numpy(float)[fitted] ** 2)))
    _parameter_box(ax, params, rms, lu)
    ax.set_ylabel(f"force $F$ ({fu})")
    ax.set_xlim(0.0, x_top)
    ax.set_ylim(bottom=0.0)
    legend(ax, loc="lower right")
    material = "" if spec.material == "varga" else f"{spec.material}, "
    ax.set_title(f"{material}{PRESSURE_WORDS.get(spec.pressure, spec.pressure)}, indenter "
                 f"{spec.indenter_radius:g} {lu}, inflated radius {spec.inflated_radius:g} {lu}",
                 fontsize="small")
    _draw_residuals(axr, d, 100.0 * pts["residual"].to_numpy(float), inside, beyond, fitted, rms)
    axr.set_xlabel(f"indentation $d$ ({lu})")
    return [save(fig, run_dir / "figures" / f"fit.{spec.format}")]


def _failure_rows(fails) -> list:
    """The rows of ``fit_failure.csv`` that name a failure mode with a finite displacement."""
    return [row for _, row in fails.iterrows()
            if isinstance(row["mode"], str) and row["mode"] in _MARKERS and math.isfinite(row["d"])]


def _draw_failures(ax, fails) -> None:
    """The predicted failures as markers on the curve."""
    drawn = set()
    for row in fails:
        mode = row["mode"]
        # local failure is the same under both formulas: drawn once, filled; energy failure
        # filled under the corrected E_p, hollow under the printed one (as in indent's figures)
        key = (mode, None if mode == "local" else row["formula"])
        if key in drawn:
            continue
        drawn.add(key)
        hollow = mode == "energy" and row["formula"] == "thesis"
        label = "local failure" if mode == "local" else f"energy failure ({row['formula']} $E_p$)"
        ax.plot(row["d"], row["F"], _MARKERS[mode], ms=9, color="C1",
                mfc="none" if hollow else "C1", mew=1.4, label=label, zorder=4, clip_on=False)


def _parameter_box(ax, params, rms: float, lu: str) -> None:
    """The fitted parameters with their 95% intervals, R and the rms residual, top left."""
    lines = [_ci_text(n, params.loc[n]) for n in ("G", "J0", "r0") if n in params.index]
    if "R" in params.index:
        r = params.loc["R"]
        lines.append(rf"$R = {r['value']:.4g}$ {lu}")
    lines.append(f"[95% intervals]   rms residual {100 * rms:.2g}%")
    ax.text(0.03, 0.97, "\n".join(lines), transform=ax.transAxes, va="top", ha="left",
            fontsize="small", bbox=dict(boxstyle="round,pad=0.4", fc="white", ec="0.7", alpha=0.9))


def _draw_residuals(axr, d, res, inside, beyond, fitted, rms: float) -> None:
    """The relative residuals in % below the curve, the band +-rms shaded."""
    import numpy as np

    axr.axhspan(-100 * rms, 100 * rms, color="0.9", zorder=0)
    axr.axhline(0.0, color="0.4", lw=0.8)
    axr.plot(d[inside], res[inside], "o", ms=3.5, mfc="none", mec="0.15", mew=0.8)
    if beyond.any():
        axr.plot(d[beyond], res[beyond], "x", ms=5, color="C3", mew=1.1)
    axr.text(0.99, 0.95, r"shaded: $\pm$ rms", transform=axr.transAxes, ha="right", va="top",
             fontsize="x-small", color="0.35")
    axr.set_ylabel(r"$F_\mathrm{model}/F - 1$ (%)")
    lim = max(3.0 * 100 * rms, float(np.nanmax(np.abs(res[fitted]))) * 1.15, 1e-3)
    axr.set_ylim(-lim, lim)
