"""Figures of the closed-form commands: Fig. 2.8 (penetration energy), Fig. 4.16 (critical
inflation by mode) and the inflation pressure p R/G against r0/R (3.12)."""

from __future__ import annotations

from pathlib import Path

from membrane_cli.figures.style import pyplot, save
from membrane_cli.specs import CriticalInflationSpec, PenetrationEnergySpec


def penetration_figure(run_dir: Path, spec: PenetrationEnergySpec) -> Path:
    """Fig. 2.8: E_p/(A G) against rho/R for each J0, corrected (solid) and printed (dashed)."""
    from membrane_cli.tables import read_table

    plt = pyplot()
    run_dir = Path(run_dir)
    df = read_table(run_dir / "tables" / "penetration_energy.csv")
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for k, (J0, g) in enumerate(df.groupby("J0", sort=False)):
        color = f"C{k % 10}"
        ax.plot(g["rho"], g["E_p_over_AG"], "-", color=color, label=rf"$J_0={J0:g}$")
        ax.plot(g["rho"], g["E_p_thesis_over_AG"], "--", color=color)
        if "E_p_quadrature_over_AG" in g:
            step = max(1, len(g) // 12)
            ax.plot(g["rho"][::step], g["E_p_quadrature_over_AG"][::step], "o", mfc="none", color=color, ms=4)
    ax.axhline(0.0, color="0.3", lw=0.8, ls=":")
    ax.axhline(1.0, color="0.3", lw=0.8, ls=":")
    ax.plot([], [], "-", color="0.3", label="corrected (integral 2.212)")
    ax.plot([], [], "--", color="0.3", label="printed closed form (2.227)")
    ax.plot([], [], ":", color="0.3", label=r"limits $\bar{\rho}\to 0$: 0 and 1 (2.233)")
    if "E_p_quadrature_over_AG" in df:
        ax.plot([], [], "o", mfc="none", color="0.3", label="quadrature of 2.212")
    ax.set_xlabel(r"$\bar{\rho}=\rho/R$")
    ax.set_ylabel(r"$E_p/(AG)$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, run_dir / "figures" / f"fig2_08_penetration_energy.{spec.format}")


def critical_figures(run_dir: Path, spec: CriticalInflationSpec) -> list[Path]:
    """Fig. 4.16 (critical inflation by mode) and the inflation pressure p R/G against r0/R."""
    import numpy as np

    from membrane_cli.tables import read_table

    plt = pyplot()
    run_dir = Path(run_dir)
    df = read_table(run_dir / "tables" / "critical_inflation.csv")
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    mode_color = {"local": "C0", "energy": "C3"}
    for k, (rho, g) in enumerate(df.groupby("rho", sort=False)):
        J0 = g["J0"].to_numpy(float)
        r0c = g["r0_crit"].to_numpy(float)
        modes = g["mode"].astype(str).to_numpy()
        rlabel = r"$\bar{\rho}\to 0$" if rho == 0 else rf"$\bar{{\rho}}={rho:g}$"
        for mode in ("local", "energy"):
            y = np.where(modes == mode, r0c, np.nan)
            ax.plot(J0, y, "-", color=mode_color[mode], lw=2.0 - 0.4 * k,
                    label=f"{mode} failure, {rlabel}" if np.isfinite(y).any() else None)
        change = np.flatnonzero(modes[1:] != modes[:-1])
        for i in change:
            ax.axvline(0.5 * (J0[i] + J0[i + 1]), color="0.5", lw=0.8, ls="--")
        if k == 0:
            ax.plot(J0, g["r0_local"], ":", color=mode_color["local"], lw=0.8, label=r"$r_0/R=\sqrt{J_0}$")
            ax.plot(J0, g["r0_energy"], ":", color=mode_color["energy"], lw=0.8, label=r"$E(r_0)=E_p$")
    ax.set_xlabel(r"$J_0$")
    ax.set_ylabel(r"$r_0/R$")
    ax.set_title(f"critical inflation ({spec.formula} E_p)", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    out = [save(fig, run_dir / "figures" / f"fig4_16_critical_inflation.{spec.format}")]

    pt = read_table(run_dir / "tables" / "inflation_pressure.csv")
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    for k, (J0, g) in enumerate(pt.groupby("J0", sort=False)):
        ax.plot(g["r0"], g["p"], "-", color=f"C{k % 10}", label=rf"$J_0={J0:g}$")
        i = int(np.nanargmax(g["p"].to_numpy(float)))
        ax.plot(g["r0"].iloc[i], g["p"].iloc[i], "o", color=f"C{k % 10}", ms=5)
    ax.plot([], [], "o", color="0.3", label="maximum (tabulated)")
    ax.set_xlabel(r"$r_0/R$")
    ax.set_ylabel(r"$p_f R/G$")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    out.append(save(fig, run_dir / "figures" / f"inflation_pressure.{spec.format}"))
    return out
