"""``membrane indent``: every case of the spec from first contact to its first terminal stop.

Each case's states are appended to ``tables/<case>.csv`` as the solver produces them (an
interrupt leaves a valid partial table), then the finished table is rewritten in path order with
the profiles beside it: those asked for (``--profiles-at``) and those of the default shape figure
(kept states at about 1/3 and 2/3 of the stop's displacement, and the stop itself: evaluated on
the states the path computed anyway, no extra solve).  Each finished case adds its row to
``tables/summary.csv`` (the stop and the governing failure under each E_p formula); the manifest
records each case's stop, failure, events and files; the figures
(:mod:`membrane_cli.figures.indent`) are drawn from the tables at the end.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

from membrane_cli import api, tables
from membrane_cli.commands import with_painters
from membrane_cli.rundir import RunFolder
from membrane_cli.runner import EXIT_OK, EXIT_SOLVER, UI
from membrane_cli.specs import IndentSpec, fmt
from membrane_cli.summary import SUMMARY_COLUMNS, clean_d_bar, clean_failure, summary_row, text_table

SUMMARY_TABLE = "summary.csv"


def stop_dict(result, columns) -> dict[str, Any]:
    """The stop with every table column at the stop (the stop's row, else the last row); its
    d_bar clipped to [0, 1] when outside by rounding only."""
    row = result.stop.row or (result.rows[-1] if result.rows else {})
    out = {"reason": result.stop.reason, "d_bar": clean_d_bar(result.stop.d_bar), "message": result.stop.message}
    out.update({c: row.get(c) for c in columns if c != "d_bar"})
    return out


def profile_name(case_id: str, d_bar: float) -> str:
    """File name of a case's profile table at ``d_bar``."""
    return f"{case_id}_profile_{float(d_bar)!r}.csv"


def _write_profile(run: RunFolder, case_id: str, d_bar: float, prof) -> Any:
    p = run.tables / profile_name(case_id, d_bar)
    tables.write_table(p, prof, [c for c in tables.PROFILE_COLUMNS if c in prof])
    return p


def _write_profiles(run: RunFolder, case_id: str, result) -> dict:
    """Each requested profile as ``tables/<case>_profile_<d_bar>.csv``; {repr(d_bar): path}."""
    return {repr(float(d)): _write_profile(run, case_id, d, prof) for d, prof in sorted(result.profiles.items())}


def _write_shapes(run: RunFolder, case_id: str, result, written: dict) -> list[dict]:
    """The default shape figure's states (:meth:`IndentResult.shape_profiles`) as profile tables
    (a requested one is not written twice); ``[{"d_bar", "table", "tag"}]`` in path order."""
    out = []
    for d, prof, tag in result.shape_profiles(solve=False):  # no extra solve in a run
        path = written.get(repr(float(d))) or _write_profile(run, case_id, d, prof)
        out.append({"d_bar": float(d), "table": path, "tag": tag})
    return out


def dimensions(spec: IndentSpec, case) -> dict[str, Any] | None:
    """The dimensional columns of a case (``--radius`` or ``--inflated-radius``, ``--modulus``):
    ``{"columns", "units", "scales", "row": row -> {column: value}, "comment"}``, or None.

    d = 2 r0 R d_bar, F = G r0 R F_bar, pressure = (G/R) p, contact radii a sin(-tau_c1) and
    a u_c2/rho (:mod:`membrane_cli.units`), in the spec's length and force units (pressure in
    Pa; ``p`` is already the scaled pressure p R/G of the table).
    """
    from membrane_cli import units

    if not spec.dimensional():
        return None
    lu, fu = spec.length_unit, spec.force_unit
    R = spec.radius if spec.radius is not None else spec.inflated_radius / case.r0
    sc = units.Scales(R=units.length_to_si(R, lu), r0=case.r0, G=spec.modulus)
    cols = [c for c in units.DIMENSIONAL_COLUMNS if spec.modulus is not None or c not in ("F", "pressure")]
    unit_of = {c: units.dimensional_units(lu, fu or "N")[c] for c in cols}
    scales = {"R": R, "R_unit": lu, "r0_R": R * case.r0, "a": R * case.rho, "G": spec.modulus,
              "G_unit": units.MODULUS_UNIT, "length_unit": lu, "force_unit": fu}

    def row(r):
        dims = units.dimensional_row(r, sc, case.rho, lu, fu if spec.modulus is not None else None)
        return {c: dims[c] for c in cols}

    comment = ["units: " + ", ".join(f"{c} [{unit_of[c]}]" for c in cols)
               + f"; R = {R:.12g} {lu}, a = rho R = {R * case.rho:.12g} {lu}"
               + (f", G = {spec.modulus:.12g} N/m" if spec.modulus is not None else "")]
    return {"columns": cols, "units": unit_of, "scales": scales, "row": row, "comment": comment}


def _solve(spec: IndentSpec, case, run: RunFolder, ui: UI, payload: dict, label: str):
    """Run one case, streaming its states to its table; an interrupt records the partial case."""
    from membrane_cli.core.results import ALL_COLUMNS

    table_path = run.tables / f"{case.id}.csv"
    dims = dimensions(spec, case)
    columns = ALL_COLUMNS + tuple(dims["columns"] if dims else ())
    comment = dims["comment"] if dims else ()
    stream = tables.AppendTable(table_path, columns, comment=comment)
    bar = ui.task(label, spec.until if spec.until is not None else 1.0)

    def on_state(row):
        if dims:
            row = {**row, **dims["row"](row)}
        stream.append(row)  # flushed: an interrupt leaves a valid partial table
        bar.update(row.get("d_bar"), f"d/(2r0)={fmt(row.get('d_bar'))}")
        ui.debug(f"{case.id} state d_bar={row.get('d_bar')} event={row.get('event') or ''}")

    base = {"id": case.id, **case.as_dict(), "pressure": spec.pressure, "material": spec.material,
            "table": str(table_path.resolve())}
    try:
        result = api.indent_case(spec, case, on_state=on_state)
    except KeyboardInterrupt:
        stream.close()
        partial = {**base, "stop": None, "partial": True, "n_rows": stream.rows_in_file()}
        payload["cases"].append(partial)
        run.add_case({**partial, "table": run.relative(table_path)})
        raise
    stream.close()
    stream.check()  # a write failure the core may have swallowed
    rows = [{**r, **dims["row"](r)} for r in result.rows] if dims else result.rows
    with _timed(run.manifest.setdefault("timings", {}), "tables_s"):
        tables.write_table(table_path, rows, columns, comment=comment)  # path order
    return result, base, bar, table_path


@contextlib.contextmanager
def _timed(timings: dict, key: str):
    """Add the wall time of the block to ``timings[key]`` (the manifest's job timings)."""
    t0 = time.perf_counter()
    try:
        yield
    finally:
        timings[key] = timings.get(key, 0.0) + time.perf_counter() - t0


def indent_job(spec: IndentSpec, run: RunFolder, ui: UI, payload: dict):
    # the figure workers start before the solve: they import matplotlib while this process solves
    return with_painters("indent", spec.figures, ui, lambda painters: _indent_job(spec, run, ui, payload, painters))


def _indent_job(spec: IndentSpec, run: RunFolder, ui: UI, payload: dict, painters):
    from membrane_cli.core.results import ALL_COLUMNS

    timings = run.manifest.setdefault("timings", {})
    payload["cases"] = []
    all_cases = api.cases(spec)
    solver_failures = 0
    summary = tables.AppendTable(run.tables / SUMMARY_TABLE, SUMMARY_COLUMNS)  # a row per finished case
    run.manifest["tables"] = [run.relative(summary.path)]
    try:
        for i, case in enumerate(all_cases, 1):
            t0 = time.perf_counter()
            result, base, bar, table_path = _solve(spec, case, run, ui, payload, f"[{i}/{len(all_cases)}] {case.id}")
            with _timed(timings, "tables_s"):
                profiles = _write_profiles(run, case.id, result)
                shapes = _write_shapes(run, case.id, result, profiles)
            result.states = None  # the states' memory is not needed past the shapes
            stop = stop_dict(result, ALL_COLUMNS)
            dims = dimensions(spec, case)
            if dims:
                stop.update(dims["row"](result.stop.row or (result.rows[-1] if result.rows else {})))
            elapsed = time.perf_counter() - t0
            bar.finish(f"{stop['reason']} at {fmt(stop['d_bar'])}")
            if stop["reason"] == "solver_failure":
                solver_failures += 1
            record = {
                **base, "stop": stop, "failure": clean_failure(result.failure), "failure_text": result.failure_text(),
                "events": [e.as_dict() for e in result.events],
                "profiles": {k: str(v.resolve()) for k, v in profiles.items()},
                "E_p": result.E_p, "E_p_thesis": result.E_p_thesis, "p0": result.p0,
                "warnings": list(result.warnings), "n_rows": len(result.rows), "timings": dict(result.timings),
            }
            if dims:
                record["units"] = dims["units"]
                record["scales"] = dims["scales"]
            payload["cases"].append(record)
            summary.append(summary_row(record))
            run.add_case({**record, "stop": {k: stop[k] for k in ("reason", "d_bar", "message")},
                          "table": run.relative(table_path),
                          "profiles": {k: run.relative(v) for k, v in profiles.items()},
                          "shapes": [{**sh, "table": run.relative(sh["table"])} for sh in shapes]})
            for w in result.warnings:
                ui.warn(f"{case.id}: {w}")
            msg = (f"{case.id}: {stop['reason']} at d/(2 r0) = {fmt(stop['d_bar'])} "
                   f"({len(result.rows)} states, {elapsed:.2f} s)")
            if stop["reason"] == "solver_failure" and stop["message"]:
                msg += f": {stop['message']}"
            ui.news(msg)
    finally:
        summary.close()
    summary.check()
    if painters is not None:
        with _timed(timings, "figures_s"):
            written = painters.draw(run.path, spec, [c["id"] for c in payload["cases"]])
        ui.debug(f"figures: {', '.join(p.name for p in written)}")
    return (EXIT_SOLVER if solver_failures else EXIT_OK), (lambda: _summary(spec, payload))


def _summary(spec: IndentSpec, payload: dict) -> str:
    """The per-case table, then per case the governing failure in one sentence and its events
    (plain text: no rich to import for it)."""
    ratio = "E_over_Ep" if spec.energy_formula == "corrected" else "E_over_Ep_thesis"
    words = {"corrected": "corrected E_p", "thesis": "printed E_p"}[spec.energy_formula]
    rows, lines = [], []
    for c in payload["cases"]:
        s = c["stop"]
        rows.append((c["id"], s["reason"], fmt(s["d_bar"]), fmt(s.get(ratio)), fmt(s.get("J_max_over_J0")),
                     fmt(s.get("F_bar"))))
        lines.append(f"{c['id']}: {c['failure_text']}")
        events = ", ".join(
            f"{e['kind']}{':' + e['formula'] if e.get('formula') else ''} at {fmt(clean_d_bar(e['d_bar']))}"
            for e in c["events"])
        lines.append(f"{c['id']} events: {events or 'none'}")
    columns = ("case", "stop", "d/(2r0)", "E/E_p", "max J/J0", "F/(G r0)")
    table = text_table(f"membrane indent ({spec.pressure} pressure; E/E_p with the {words})", columns, rows,
                       right=columns[2:])
    return "\n".join([table, *lines])
