"""``membrane failure-map`` figures (Figs. 4.17-4.20), drawn from ``tables/failure_map.csv`` only.

Per J0: d_fail/(2 r0) against r0/R under the spec's formula, one curve per rho/R, a marker per
case by mode (local X, energy o); a case that ended without failure is a hollow marker at its
stop (indenter at the support D, wrinkling s, shank contact ^, solver failure x).  Then
``failure_map_formulas``: the governing failure under the corrected (solid) and printed (dashed)
E_p side by side, one panel per J0.
"""

from __future__ import annotations

import math
from pathlib import Path

from membrane_cli.commands.failure_cases import TABLE, governing
from membrane_cli.figures.style import pyplot, save
from membrane_cli.specs import FailureMapSpec

#: thesis figure number of each J0 of 4.18
THESIS_FIGURES = {5.0: "4_17", 10.0: "4_18", 15.0: "4_19", 2.0: "4_20"}

_MODE_MARKERS = {"local": "X", "energy": "o"}
_STOP_MARKERS = {"bottomed_out": "D", "wrinkling": "s", "shank_contact": "^", "contact_loss": "v",
                 "solver_failure": "x", "end_reached": "|"}


def _value(x) -> float | None:
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else float(x)


def _governing_columns(df, energy_formula: str) -> None:
    """d_fail_bar and mode recomputed from the located failures under ``energy_formula`` (so a
    table can be drawn under either formula; for the run's own formula they are its columns)."""
    import numpy as np

    energy = "d_energy_bar" if energy_formula == "corrected" else "d_energy_thesis_bar"
    chosen = [governing(_value(a), _value(b), s) for a, b, s in zip(df["d_local_bar"], df[energy], df["stop_reason"])]
    df["d_fail_bar"] = [np.nan if d is None else d for d, _ in chosen]
    df["mode"] = [m for _, m in chosen]


def _per_J0(plt, J0: float, gJ, spec: FailureMapSpec, figures: Path) -> Path:
    """Fig. 4.17-4.20 of one J0: the governing failure against r0/R, a curve per rho/R."""
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    seen = set()
    for k, (rho, g) in enumerate(gJ.groupby("rho", sort=True)):
        color = f"C{k % 10}"
        g = g.sort_values("r0")
        r0, d = g["r0"].to_numpy(float), g["d_fail_bar"].to_numpy(float)
        ax.plot(r0, d, "-", color=color, lw=1.4, label=rf"$\bar{{\rho}}={rho:g}$")
        for mode, marker in _MODE_MARKERS.items():
            sel = (g["mode"] == mode).to_numpy()
            if sel.any():
                ax.plot(r0[sel], d[sel], marker, color=color, ms=6, ls="none")
                seen.add(("mode", mode))
        for _, row in g[g["mode"].isin(["none", "unknown"])].iterrows():
            marker = _STOP_MARKERS.get(row["stop_reason"], "*")
            ax.plot(row["r0"], row["stop_d_bar"], marker, mfc="none", mec=color, ms=7, ls="none")
            seen.add(("stop", row["stop_reason"]))
    for kind, name in sorted(seen):
        if kind == "mode":
            ax.plot([], [], _MODE_MARKERS[name], color="0.3", ls="none", label=f"{name} failure")
        else:
            ax.plot([], [], _STOP_MARKERS.get(name, "*"), mfc="none", mec="0.3", ls="none",
                    label=f"no failure: {name.replace('_', ' ')}")
    ax.set_xlabel(r"$r_0/R$")
    ax.set_ylabel(r"$d/(2r_0)$ at failure")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title(rf"$J_0={J0:g}$, $E_p$ {spec.energy_formula}", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # outside: the curves fill the box
    number = THESIS_FIGURES.get(float(J0))
    stem = f"fig{number}_failure_map_J{J0:g}" if number else f"failure_map_J{J0:g}"
    return save(fig, figures / f"{stem}.{spec.format}")


def _formulas(plt, df, J0s: list, spec: FailureMapSpec, figures: Path) -> Path:
    """The same paths, the governing failure under each E_p (fmin skips a missing failure; both
    missing stays NaN), one panel per J0."""
    import numpy as np

    fig, axes = plt.subplots(1, len(J0s), figsize=(5.2 * len(J0s), 4.4), squeeze=False)
    for ax, J0 in zip(axes[0], J0s):
        gJ = df[df["J0"] == J0]
        for k, (rho, g) in enumerate(gJ.groupby("rho", sort=True)):
            g = g.sort_values("r0")
            color = f"C{k % 10}"
            local = g["d_local_bar"].to_numpy(float)
            for col, ls in (("d_energy_bar", "-"), ("d_energy_thesis_bar", "--")):
                d = np.fmin(local, g[col].to_numpy(float))
                ax.plot(g["r0"], d, ls, color=color, lw=1.4, label=rf"$\bar{{\rho}}={rho:g}$" if ls == "-" else None)
        ax.set_title(rf"$J_0={J0:g}$", fontsize=10)
        ax.set_xlabel(r"$r_0/R$")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(True, alpha=0.3)
    axes[0][0].set_ylabel(r"$d/(2r_0)$ at failure")
    axes[0][0].plot([], [], "-", color="0.3", label=r"corrected $E_p$ (2.212)")
    axes[0][0].plot([], [], "--", color="0.3", label=r"printed $E_p$ (2.227)")
    axes[0][0].legend(fontsize=8)
    return save(fig, figures / f"failure_map_formulas.{spec.format}")


def map_figures(run_dir: Path, spec: FailureMapSpec) -> list[Path]:
    """One figure per J0 (Figs. 4.17-4.20) under the chosen formula, and the two formulas compared."""
    from membrane_cli.tables import read_table

    plt = pyplot()
    run_dir = Path(run_dir)
    df = read_table(run_dir / "tables" / TABLE)
    _governing_columns(df, spec.energy_formula)
    figures = run_dir / "figures"
    written = [_per_J0(plt, J0, gJ, spec, figures) for J0, gJ in df.groupby("J0", sort=True)]
    J0s = sorted(df["J0"].unique())
    if J0s:
        written.append(_formulas(plt, df, J0s, spec, figures))
    return written
