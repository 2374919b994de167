"""``membrane penetration-energy`` and ``membrane critical-inflation``: closed forms, no BVP.

Both tabulate :mod:`membrane_cli.api` results (``tables/penetration_energy.csv``;
``tables/critical_inflation.csv`` and ``tables/inflation_pressure.csv``) and draw them
(:mod:`membrane_cli.figures.closed_forms`).
"""

from __future__ import annotations

from membrane_cli import api, tables
from membrane_cli.rundir import RunFolder
from membrane_cli.runner import EXIT_OK, UI
from membrane_cli.specs import CriticalInflationSpec, PenetrationEnergySpec, fmt


def penetration_energy_job(spec: PenetrationEnergySpec, run: RunFolder, ui: UI, payload: dict):
    res = api.penetration_energy(spec)
    table = res["table"]
    path = tables.write_table(run.tables / "penetration_energy.csv", table)
    chosen = table[api.formula_column(spec.formula)]
    payload.update(formula=spec.formula, table=str(path.resolve()),
                   rows=[{"J0": a, "rho": b, "E_p_over_AG": e} for a, b, e in zip(table["J0"], table["rho"], chosen)])
    run.manifest["tables"] = [run.relative(path)]
    if spec.figures:
        from membrane_cli.figures.closed_forms import penetration_figure

        penetration_figure(run.path, spec)
    ui.info(f"{len(chosen)} values of E_p/(A G) ({spec.formula}) written to {path}")
    return EXIT_OK, (lambda: _penetration_summary(spec, table))


def _penetration_summary(spec: PenetrationEnergySpec, table: dict):
    from rich.table import Table

    col = api.formula_column(spec.formula)
    t = Table(title=f"E_p/(A G), {spec.formula} formula (range per J0)")
    for c in ("J0", "rho", "E_p/(A G)"):
        t.add_column(c)
    for J0 in dict.fromkeys(table["J0"]):
        idx = [i for i, j in enumerate(table["J0"]) if j == J0]
        lo, hi = idx[0], idx[-1]
        t.add_row(f"{J0:g}", f"{table['rho'][lo]:g} .. {table['rho'][hi]:g}",
                  f"{table[col][lo]:.6g} .. {table[col][hi]:.6g}")
    return t


def critical_inflation_job(spec: CriticalInflationSpec, run: RunFolder, ui: UI, payload: dict):
    res = api.critical_inflation(spec)
    crit_path = tables.write_table(run.tables / "critical_inflation.csv", res["table"], api.CRITICAL_COLUMNS)
    p_path = tables.write_table(run.tables / "inflation_pressure.csv", res["pressure_table"], api.PRESSURE_COLUMNS)
    crossovers = [{"rho": rho, "crossover_J0": j} for rho, j in res["crossover_J0"].items()]
    table = res["table"]
    payload.update(
        formula=spec.formula,
        crossover_J0=crossovers[0]["crossover_J0"] if len(crossovers) == 1 else None,
        crossovers=crossovers,
        table=str(crit_path.resolve()),
        pressure_table=str(p_path.resolve()),
        rows=[dict(zip(table, vals)) for vals in zip(*table.values())],
        warnings=res["warnings"],
    )
    run.manifest["tables"] = [run.relative(crit_path), run.relative(p_path)]
    run.manifest["crossovers"] = crossovers
    for w in res["warnings"]:
        ui.warn(w)
    for c in crossovers:
        if c["crossover_J0"] is None:
            modes = {m for m, r in zip(table["mode"], table["rho"]) if r == c["rho"]}
            ui.info(f"rho = {c['rho']:g}: no crossover; the {'/'.join(sorted(modes))} mode governs for every J0 "
                    f"({spec.formula} formula)")
        else:
            ui.info(f"rho = {c['rho']:g}: the governing mode changes at J0 = {c['crossover_J0']:.10g} "
                    f"({spec.formula} formula)")
    if spec.figures:
        from membrane_cli.figures.closed_forms import critical_figures

        critical_figures(run.path, spec)
    return EXIT_OK, (lambda: _critical_summary(spec, payload))


def _critical_summary(spec: CriticalInflationSpec, payload: dict):
    from rich.table import Table

    t = Table(title=f"critical inflation, {spec.formula} formula")
    for c in ("rho", "J0 range", "mode(s)", "r0_crit range", "crossover J0"):
        t.add_column(c)
    for c in payload["crossovers"]:
        rows = [r for r in payload["rows"] if r["rho"] == c["rho"]]
        if not rows:
            continue
        modes = "/".join(sorted({r["mode"] for r in rows}))
        r0s = [r["r0_crit"] for r in rows]
        t.add_row(f"{c['rho']:g}", f"{rows[0]['J0']:g} .. {rows[-1]['J0']:g}", modes,
                  f"{min(r0s):.6g} .. {max(r0s):.6g}", fmt(c["crossover_J0"], ".10g"))
    return t
