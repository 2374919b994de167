"""``membrane penetration-energy`` and ``membrane critical-inflation``: closed forms, no BVP.

Both tabulate :mod:`membrane_cli.api` results (``tables/penetration_energy.csv``;
``tables/critical_inflation.csv`` and ``tables/inflation_pressure.csv``) and draw them
(:mod:`membrane_cli.figures.closed_forms`).
"""

from __future__ import annotations

from membrane_cli import api, tables
from membrane_cli.commands import with_painters
from membrane_cli.rundir import RunFolder
from membrane_cli.runner import EXIT_OK, UI
from membrane_cli.specs import CriticalInflationSpec, PenetrationEnergySpec, fmt
from membrane_cli.summary import text_table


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


def _penetration_summary(spec: PenetrationEnergySpec, table: dict) -> str:
    """A line per J0: its rho range and E_p/(A G) at both ends (plain text: no rich to import)."""
    col = api.formula_column(spec.formula)
    columns = ("J0", "rho/R from .. to", "E_p/(A G) at the first rho", "at the last rho")
    rows = []
    for J0 in dict.fromkeys(table["J0"]):
        idx = [i for i, j in enumerate(table["J0"]) if j == J0]
        lo, hi = idx[0], idx[-1]
        rows.append((fmt(J0), f"{fmt(table['rho'][lo])} .. {fmt(table['rho'][hi])}",
                     fmt(table[col][lo]), fmt(table[col][hi])))
    return text_table(f"penetration energy E_p/(A G), A = 4 pi R^2, {spec.formula} formula", columns, rows,
                      right=columns[2:])


def critical_inflation_job(spec: CriticalInflationSpec, run: RunFolder, ui: UI, payload: dict):
    # a worker imports matplotlib while this process tabulates, then forks itself so that the
    # two figures are drawn at once (figures/workers.py)
    return with_painters("critical", spec.figures, ui,
                         lambda painters: _critical_inflation_job(spec, run, ui, payload, painters))


def _critical_inflation_job(spec: CriticalInflationSpec, run: RunFolder, ui: UI, payload: dict, painters):
    res = api.critical_inflation_data(spec)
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
    if painters is not None:
        run.write_manifest()  # the figure marks the located crossovers of the manifest
        painters.draw(run.path, spec)
    return EXIT_OK, (lambda: _critical_summary(spec, payload))


def _critical_summary(spec: CriticalInflationSpec, payload: dict) -> str:
    """One line per rho: the J0 covered, the governing mode(s), the critical inflation's smallest
    and largest value (one value when it is the same at every J0, with why when that is r0 = 1),
    and where the mode changes (plain text: no rich to import)."""
    words = {"corrected": "corrected E_p (integral 2.212)", "thesis": "printed E_p (closed form 2.227)"}
    columns = ("rho/R", "J0 from .. to", "governing mode", "r0_crit/R smallest", "r0_crit/R largest",
               "mode changes at J0")
    rows, notes = [], []
    for c in payload["crossovers"]:
        got = [r for r in payload["rows"] if r["rho"] == c["rho"]]
        if not got:
            continue
        modes = sorted({r["mode"] for r in got})
        r0s = [r["r0_crit"] for r in got]
        lo, hi = min(r0s), max(r0s)
        rho = "0 (limit)" if c["rho"] == 0 else fmt(c["rho"])
        change = fmt(c["crossover_J0"]) if c["crossover_J0"] is not None else f"none ({'/'.join(modes)} throughout)"
        rows.append((rho, f"{fmt(got[0]['J0'])} .. {fmt(got[-1]['J0'])}", "/".join(modes), fmt(lo),
                     fmt(hi) if hi != lo else "(the same)", change))
        if hi == lo == 1.0 and modes == ["energy"]:
            notes.append(f"rho/R = {rho}: r0_crit/R = 1 at every J0: the energy criterion is met by any "
                         f"inflation, because the {words[spec.formula]} is 0 for a vanishing indenter")
    table = text_table(f"critical inflation r0/R of immediate failure, {words[spec.formula]}", columns, rows,
                       right=columns[3:])
    return "\n".join([table, *notes])
