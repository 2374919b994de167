"""``membrane indent`` figures, drawn from the run folder's tables: the path and the shapes.

* Path figures (:mod:`membrane_cli.figures.paths`), one per thesis figure against d/(2 r0),
  cases overlaid: volume-controlled runs get Figs. 4.2-4.12; constant-pressure runs 4.2-4.7,
  4.9, 4.10 and 4.13-4.15 (p/p0 = 1 there throughout: the volume V/V0 of 4.13 is drawn instead
  of a flat pressure line).  A figure whose column is empty in every case (E/E_p and max J/J0 of
  the neo-Hookean material) is not drawn.
* ``shapes_<case>`` (:mod:`membrane_cli.figures.shapes`) for every case: the meridian at the
  states of the default shape figure (about 1/3 and 2/3 of the stop's displacement, each
  ``--profiles-at`` value, the stop) from their profile tables, to scale, coloured by J/J0.

Which profile tables make a case's shape figure, and what each is, is in the manifest
(``cases[i].shapes``); a folder without it (an older run) draws its profile tables.  The figure
options of the spec (``figure_size``, ``font_size``, ``style``) apply to every figure.
"""

from __future__ import annotations

import json
from pathlib import Path

from membrane_cli.figures.style import case_label, claim, context
from membrane_cli.specs import IndentSpec, case_name


#: drawing cost of a shape figure (three panels, an inset, a colour bar) in path figures
#: (measured: 0.30-0.40 s against 0.12-0.15 s), so the workers' shares come out even
SHAPE_WEIGHT = 2.5


def _manifest_cases(run_dir: Path) -> dict[str, dict]:
    try:
        m = json.loads((run_dir / "manifest.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return {c["id"]: c for c in m.get("cases") or [] if isinstance(c, dict) and "id" in c}


def indent_figures(run_dir: Path, spec: IndentSpec, case_ids: list[str]) -> list[Path]:
    """Every indentation figure of a run folder; returns the files written.

    The shape figures come first: the dearest figures first let the workers' shares
    (:func:`membrane_cli.figures.style.claim`) come out even."""
    from membrane_cli.figures.paths import path_figures

    run_dir = Path(run_dir)
    records = _manifest_cases(run_dir)
    curves = _curves(run_dir, spec, case_ids, records)
    written: list[Path] = []
    with context(**spec.figure_options()):
        written += _shape_figures(run_dir, spec, curves, records)
        if curves:
            written += path_figures(curves, run_dir / "figures", pressure=spec.pressure,
                                    energy_formula=spec.energy_formula, fmt=spec.format)
    return written


def _curves(run_dir: Path, spec: IndentSpec, case_ids: list[str], records: dict) -> list:
    """Each case's table as a labelled curve (numpy columns: no pandas in a figure worker)."""
    from membrane_cli.figures.paths import CaseCurve, vary
    from membrane_cli.tables import read_columns

    params = {case_name(J0, rho, r0, spec.material): (J0, rho, r0) for J0, rho, r0 in spec.cases()}
    curves = []
    for cid in case_ids:
        path = run_dir / "tables" / f"{cid}.csv"
        if not path.is_file() or cid not in params:
            continue
        J0, rho, r0 = params[cid]
        stop = (records.get(cid) or {}).get("stop") or {}
        curves.append(CaseCurve("", read_columns(path), spec.pressure, spec.material,
                                J0 if spec.material == "varga" else None, rho, r0, stop.get("reason")))
    varying = vary(curves)
    for c in curves:
        c.label = case_label(varying, J0=c.J0, rho=c.rho, r0=c.r0, material=c.material)
    return curves


def _shape_figures(run_dir: Path, spec: IndentSpec, curves: list, records: dict) -> list[Path]:
    """``shapes_<case>`` of every case with profile tables (another process's share not built)."""
    from membrane_cli.figures.shapes import color_range, shape_figure

    cases = []
    for c in curves:
        cid = case_name(c.J0, c.rho, c.r0, spec.material)
        panels = _panels(run_dir, cid, records.get(cid) or {}, c)
        if panels:
            cases.append((c, cid, panels))
    # one colour scale for every case of the run (the profile tables are read by every process,
    # which costs little beside a figure, so that each draws its share on the same scale)
    ranges = [color_range(panels, c.J0) for c, _, panels in cases]
    vrange = (min(r[0] for r in ranges), max(r[1] for r in ranges)) if ranges else None
    written = []
    for c, cid, panels in cases:
        path = run_dir / "figures" / f"shapes_{cid}.{spec.format}"
        if not claim(SHAPE_WEIGHT):
            written.append(path)
            continue
        written.append(shape_figure(path, panels, rho=c.rho, r0=c.r0, J0=c.J0, pressure=spec.pressure,
                                    material=spec.material, vrange=vrange))
    return written


def _panels(run_dir: Path, cid: str, record: dict, curve) -> list:
    """The shape figure's panels of one case from its profile tables."""
    from membrane_cli.figures.paths import last_row
    from membrane_cli.figures.shapes import Panel, site_of
    from membrane_cli.tables import read_columns

    entries = record.get("shapes")
    if entries is None:  # an older run folder: every profile table of the case
        files = sorted((run_dir / "tables").glob(f"{cid}_profile_*.csv"),
                       key=lambda p: float(p.stem.rsplit("_", 1)[1]))
        entries = [{"d_bar": float(p.stem.rsplit("_", 1)[1]), "table": str(p.relative_to(run_dir)), "tag": ""}
                   for p in files]
    stop_reason = (record.get("stop") or {}).get("reason")
    last = last_row(curve.frame)
    panels = []
    for e in entries:
        path = run_dir / e["table"]
        if not path.is_file():
            continue
        prof = read_columns(path)
        at_stop = str(e.get("tag", "")).endswith("(stop)")
        site = site_of(stop_reason, prof, last) if at_stop and stop_reason else None
        panels.append(Panel(float(e["d_bar"]), prof, e.get("tag", ""), site))
    return panels
