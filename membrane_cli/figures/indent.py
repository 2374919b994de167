"""``membrane indent`` figures: one per thesis figure against d/(2 r0), and the deformed shapes.

Volume-controlled runs get Figs. 4.2-4.12, constant-pressure runs 4.2-4.10 and 4.13-4.15; cases
are overlaid and events marked (a marker per kind; the printed-formula energy failure hollow).
A figure whose column is empty in every case (E/E_p of the neo-Hookean material) is not drawn.
"""

from __future__ import annotations

from pathlib import Path

from membrane_cli.figures.style import pyplot, save
from membrane_cli.specs import IndentSpec, case_name

X_LABEL = r"$d/(2r_0)$"

#: (file stem, column, y label) for the thesis's indentation figures, volume-controlled
_COMMON = [
    ("fig4_02_phi_c1", "phi_c1_bar", r"$\bar{\phi}_{c_1}$"),
    ("fig4_03_area_c1", "area_c1_pct", r"$\frac{A_{\phi_{c_1}}}{A_0}\times 100$"),
    ("fig4_04_phi_c2", "phi_c2_bar", r"$\bar{\phi}_{c_2}$"),
    ("fig4_05_area_c2", "area_c2_pct", r"$\frac{A_{\phi_{c_2}}}{A_0}\times 100$"),
    ("fig4_06_lambda_0", "lambda_0_bar", r"$\bar{\lambda}_0$"),
    ("fig4_07_lambda_pi", "lambda_pi_bar", r"$\bar{\lambda}_{\pi}$"),
    ("fig4_08_pressure", "p_bar", r"$\bar{p}_f$"),
    ("fig4_09_force", "F_bar", r"$\bar{F}$"),
    ("fig4_10_u_c2", "u_c2_over_rho", r"$u_{\phi_{c_2}}/\rho$"),
]
_VOLUME = [
    ("fig4_11_energy_ratio", "{energy}", r"$E/E_p$"),
    ("fig4_12_dilation_ratio", "J_max_over_J0", r"$\max(J)/J_0$"),
]
_CONSTANT = [
    ("fig4_13_volume_ratio", "V_over_V0", r"$V/V_0$"),
    ("fig4_14_energy_ratio", "{energy}", r"$E/E_p$"),
    ("fig4_15_dilation_ratio", "J_max_over_J0", r"$\max(J)/J_0$"),
]

#: marker per event kind (the event column may hold "kind" or "kind:formula", ";"-joined)
_MARKERS = {"local_failure": "X", "energy_failure": "o", "wrinkling": "s", "contact_loss": "v",
            "shank_contact": "^", "bottomed_out": "D", "profile": "|"}


def _case_labels(spec: IndentSpec) -> dict[str, str]:
    """Legend labels naming only the parameters that vary between cases."""
    cases = spec.cases()
    vary = [len(set(c[i] for c in cases)) > 1 for i in range(3)]
    if not any(vary):
        vary = [spec.material == "varga", True, True]
    out = {}
    for J0, rho, r0 in cases:
        parts = []
        if vary[0] and spec.material == "varga":
            parts.append(rf"$J_0={J0:g}$")
        if vary[1]:
            parts.append(rf"$\bar{{\rho}}={rho:g}$")
        if vary[2]:
            parts.append(rf"$r_0/R={r0:g}$")
        out[case_name(J0, rho, r0, spec.material)] = ", ".join(parts)
    return out


def _event_kinds(cell) -> list[tuple[str, str | None]]:
    if not isinstance(cell, str) or not cell:
        return []
    out = []
    for item in cell.split(";"):
        kind, _, formula = item.strip().partition(":")
        out.append((kind, formula or None))
    return out


def indent_figures(run_dir: Path, spec: IndentSpec, case_ids: list[str]) -> list[Path]:
    """Every indentation figure of a run folder; returns the files written."""
    from membrane_cli.tables import read_table

    plt = pyplot()
    run_dir = Path(run_dir)
    tables, figs = run_dir / "tables", run_dir / "figures"
    labels = _case_labels(spec)
    data = {cid: read_table(tables / f"{cid}.csv") for cid in case_ids if (tables / f"{cid}.csv").is_file()}
    energy = "E_over_Ep" if spec.energy_formula == "corrected" else "E_over_Ep_thesis"
    specs = _COMMON + (_VOLUME if spec.pressure == "volume" else _CONSTANT)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    written = []
    for stem, column, ylabel in specs:
        column = column.format(energy=energy)
        fig, ax = plt.subplots(figsize=(6, 4.2))
        seen_kinds = set()
        plotted = 0
        for k, (cid, df) in enumerate(data.items()):
            if column not in df or df[column].isna().all():
                continue  # e.g. E/E_p of the neo-Hookean material, which has no E_p
            plotted += 1
            color = colors[k % len(colors)]
            ax.plot(df["d_bar"], df[column], "-", color=color, lw=1.5, label=labels.get(cid, cid))
            for _, row in df[df["event"].notna() & (df["event"] != "")].iterrows():
                for kind, formula in _event_kinds(row["event"]):
                    hollow = kind == "energy_failure" and formula == "thesis"
                    ax.plot(row["d_bar"], row[column], _MARKERS.get(kind, "*"), ms=7,
                            mfc="none" if hollow else color, mec=color)
                    seen_kinds.add((kind, formula))
        if not plotted:
            plt.close(fig)
            continue
        for kind, formula in sorted(seen_kinds, key=str):
            hollow = kind == "energy_failure" and formula == "thesis"
            ax.plot([], [], _MARKERS.get(kind, "*"), color="0.3", mfc="none" if hollow else "0.3",
                    label=kind.replace("_", " ") + (f" ({formula})" if formula else ""))
        if column in ("J_max_over_J0",) or column == energy:
            ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel(X_LABEL)
        ax.set_ylabel(ylabel)
        ax.set_xlim(left=0.0)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8)
        written.append(save(fig, figs / f"{stem}.{spec.format}"))
    for J0, rho, r0 in spec.cases():
        cid = case_name(J0, rho, r0, spec.material)
        profiles = sorted(tables.glob(f"{cid}_profile_*.csv"), key=lambda p: float(p.stem.rsplit("_", 1)[1]))
        if profiles:
            written.append(_shapes(figs / f"shapes_{cid}.{spec.format}", profiles, rho, r0, labels.get(cid, cid)))
    return written


def _shapes(path: Path, profiles: list[Path], rho: float, r0: float, label: str) -> Path:
    """Deformed meridians with the indenter (cylinder of radius rho, hemispherical cap) and support."""
    import numpy as np

    from membrane_cli.tables import read_table

    plt = pyplot()
    n = len(profiles)
    ncol = min(n, 3)
    nrow = -(-n // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 4.4 * nrow), squeeze=False)
    t = np.linspace(0.0, np.pi, 121)
    for ax, p in zip(axes.flat, profiles):
        df = read_table(p).sort_values("phi")
        d_bar = float(p.stem.rsplit("_", 1)[1])
        u, h = df["u"].to_numpy(float), df["h"].to_numpy(float)
        h_d = float(h[0])  # phi = 0 is the indenter tip
        top = max(2.0 * r0, float(np.nanmax(h))) * 1.08
        # inflated sphere for reference, resting on the support
        ax.plot(r0 * np.cos(2 * t), r0 + r0 * np.sin(2 * t), ls=":", color="0.6", lw=0.8)
        ax.plot(u, h, color="C0", lw=1.8)
        ax.plot(-u, h, color="C0", lw=1.8)
        # indenter: cap of radius rho centred at h_d + rho, then the cylinder's shank
        cx, cy = rho * np.cos(np.pi + t), h_d + rho + rho * np.sin(np.pi + t)
        ax.fill_between(cx, cy, top, color="0.75", zorder=3)
        ax.plot(cx, cy, color="0.2", lw=1.2, zorder=4)
        ax.plot([-rho, -rho], [h_d + rho, top], color="0.2", lw=1.2, zorder=4)
        ax.plot([rho, rho], [h_d + rho, top], color="0.2", lw=1.2, zorder=4)
        width = max(1.15 * float(np.nanmax(u)), 1.2 * r0, 1.3 * rho)
        ax.fill_between([-width, width], [0, 0], [-0.08 * top] * 2, color="0.55", hatch="//", zorder=3)
        ax.axhline(0.0, color="0.2", lw=1.2)
        ax.set_xlim(-width, width)
        ax.set_ylim(-0.08 * top, top)
        ax.set_aspect("equal")
        ax.set_title(rf"$d/(2r_0)={d_bar:.4g}$", fontsize=10)
        ax.set_xlabel(r"$u/R$")
        ax.set_ylabel(r"$h/R$")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(label, fontsize=10)
    return save(fig, path)
