"""The Python API, the one public Python surface: one function per job, each mirrored by a command.

==========================  ==========================================  =================================
function                    returns                                     CLI
==========================  ==========================================  =================================
:func:`indent`              ``list[IndentResult]``, one per case        ``membrane indent``
:func:`penetration_energy`  ``{"formula", "table", "skipped"}``         ``membrane penetration-energy``
:func:`critical_inflation`  a DataFrame (``attrs``: ``crossover_J0``,   ``membrane critical-inflation``
                            ``pressure_table``, ``warnings``)
:func:`failure_map`         a DataFrame, one row per case               ``membrane failure-map``
:func:`resume`              ``(exit_code, payload)``                    ``membrane failure-map --resume``
:func:`fit`                 :class:`~membrane_cli.fitting.FitResult`    ``membrane fit DATA.csv``
==========================  ==========================================  =================================

Each takes named keyword options (``help(api.indent)`` lists them with their defaults) and/or a
spec (a model from :mod:`membrane_cli.specs`, or a dict of its fields, such as a run folder's
``spec.json`` loaded: a dict that names its ``command`` may hold the output fields too, which
are unused) that the options given
override, validated by the same rules as the CLI flags; a key that is not an option is rejected
with the function's own keys::

    from membrane_cli import api
    (res,) = api.indent(J0=15, rho=0.5, r0=1.5)
    res.failure, res.to_frame(), res.profile(0.3), res.plot("F_bar", ax=ax)
    table = api.penetration_energy(J0=[2, 5], rho="0:1:0.1")["table"]   # columns -> lists
    df = api.failure_map(J0=5, rho=[0.1, 0.5], r0="1.1:1.5:0.1", workers=2)
    fit = api.fit(data="curve.csv", length_unit="um", force_unit="nN", indenter_radius=2,
                  inflated_radius=10, fix={"J0": 10})      # fit.parameters["G"]["ci95"]

Quantities are nondimensional (R = 1, G = 1): ``rho`` is rho/R, ``r0`` is r0/R, ``d_bar`` is
d/(2 r0), forces F/(G r0), energies E/(A G) with A = 4 pi R^2.

Nothing here writes files except :func:`resume`, which finishes an interrupted map in its own
run folder (the folder is the map's state); run folders come from :mod:`membrane_cli.runner`.
The method of ``indent`` is picked here: ``collocation`` is the core's continuation,
``shooting`` the thesis's baseline (:mod:`membrane_cli.baselines.shooting_path`).  The
numerical code is imported lazily, so importing this module stays cheap.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from membrane_cli.errors import SpecError
from membrane_cli.specs import (
    CriticalInflationSpec,
    FailureMapSpec,
    FitSpec,
    IndentSpec,
    PenetrationEnergySpec,
    RunSpec,
    case_name,
    validate,
)

#: columns of the penetration-energy table
PENETRATION_COLUMNS = ("J0", "rho", "E_p_over_AG", "E_p_thesis_over_AG")
#: columns of the critical-inflation table (r0_pmax, p_max: the inflation-pressure maximum)
CRITICAL_COLUMNS = ("J0", "rho", "r0_crit", "mode", "r0_local", "r0_energy", "r0_pmax", "p_max")
#: columns of the inflation-pressure table: p R/G (3.12), r0^2/J0, stored energy, r0 > r0_pmax
PRESSURE_COLUMNS = ("J0", "r0", "p", "J_over_J0", "E_over_AG", "beyond_max")


#: keyword options of the API functions that are not spec fields (hooks), passed on as they are
_HOOKS = ("on_state", "on_progress")


def _keywords(model: type[RunSpec]):
    """Give an API function named keyword parameters and check the keys against them.

    The decorated function is written with its options as keyword-only parameters with their
    defaults (the model's), so ``help()``, ``inspect.signature`` and tab completion show them.
    The wrapper takes the options actually given, rejects any key that is not one of them (the
    message lists the function's own keys, not the run folder's ``out``, ``figures``, ...),
    validates spec + given options into one ``model`` by the CLI's rules (given options override
    the spec's fields) and calls the function with that spec and its hooks: its body reads the
    spec, not its keyword parameters.
    """

    def deco(fn):
        params = inspect.signature(fn).parameters.values()
        names = tuple(p.name for p in params if p.kind is p.KEYWORD_ONLY)

        def check(keys, where: str = "") -> None:
            for k in keys:
                if str(k).replace("-", "_") not in names or (where and k in _HOOKS):
                    raise SpecError(f"unknown key '{k}'{where} (known keys: "
                                    f"{', '.join(n for n in names if not where or n not in _HOOKS)})")

        @functools.wraps(fn)
        def wrapper(spec: RunSpec | Mapping[str, Any] | None = None, /, **options):
            check(options)
            if isinstance(spec, Mapping):
                # a run folder's spec.json as it is (it names its command): its output fields
                # (out, figures, figure_size, ...) are accepted and unused, the API writes no
                # folder; in a dict written by hand they are rejected like a typo
                saved = spec.get("command") == model.model_fields["command"].default
                check([k for k in spec if k != "command" and not (saved and k in model.model_fields)],
                      " in the spec")
            hooks = {k: options.pop(k) for k in _HOOKS if k in options}
            return fn(_as_spec(model, spec, options), **hooks)

        return wrapper

    return deco


def _as_spec(model: type[RunSpec], spec: RunSpec | Mapping[str, Any] | None, options: Mapping[str, Any]):
    if isinstance(spec, model) and not options:
        return spec
    data = spec.model_dump() if isinstance(spec, RunSpec) else dict(spec or {})
    data.update(options)
    data.setdefault("command", model.model_fields["command"].default)
    return validate(model, data)


# --------------------------------------------------------------------------------------------
# indent
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One indentation case: a combination of the spec's J0, rho and r0 lists."""

    J0: float
    rho: float
    r0: float
    material: str = "varga"

    @property
    def id(self) -> str:
        return case_name(self.J0, self.rho, self.r0, self.material)

    def as_dict(self) -> dict[str, Any]:
        return {"id": self.id, "J0": self.J0 if self.material == "varga" else None, "rho": self.rho,
                "r0": self.r0}


def cases(spec: IndentSpec) -> list[Case]:
    """The spec's cases, every combination, J0 slowest."""
    return [Case(J0, rho, r0, spec.material) for J0, rho, r0 in spec.cases()]


def _run_indentation(material, *, method: str = "collocation", **kwargs):
    """The path method of ``method``: the core's continuation, or the thesis's shooting baseline
    (looked up here so tests can substitute a fake).

    The baseline takes no ``tol``, ``path_tol``, ``stop_at_shank`` or ``wrinkling`` (its Newton
    tolerance is its own; it always ends at shank contact and detects no wrinkling):
    :class:`~membrane_cli.specs.IndentSpec` admits them with method ``shooting`` only at their
    defaults (``COLLOCATION_ONLY``), so leaving them out here drops nothing asked for.
    """
    if method == "shooting":
        from membrane_cli.baselines.shooting_path import run_indentation_shooting

        keep = ("r0", "rho", "pressure", "until", "stop_on_energy", "profiles_at", "on_state")
        return run_indentation_shooting(material, **{k: kwargs[k] for k in keep if k in kwargs})
    from membrane_cli.core.continuation import run_indentation

    return run_indentation(material, **kwargs)


def indent_case(spec: IndentSpec, case: Case, *, on_state: Callable[[dict], None] | None = None,
                keep_states: bool = True):
    """Run one case of ``spec``; ``on_state(row)`` sees every converged state as it arrives.

    Returns an :class:`~membrane_cli.results.IndentResult`.  ``keep_states``: the core keeps each
    row's converged state (memory, no solve) for profiles on demand and the shape figure (the
    baseline keeps none).  ``stop_on_energy`` ends the run at the energy failure under
    ``spec.energy_formula``.
    """
    from membrane_cli.core.materials import make_material
    from membrane_cli.results import IndentResult

    material = make_material(spec.material, case.J0, spec.stretch_limit)
    stop_on_energy = spec.energy_formula if spec.stop_on_energy else False
    res = _run_indentation(
        material,
        r0=case.r0,
        rho=case.rho,
        pressure=spec.pressure,
        until=spec.until,
        stop_on_energy=stop_on_energy,
        stop_at_shank=spec.stop_at_shank,
        wrinkling=spec.wrinkling,
        profiles_at=tuple(spec.profiles_at),
        tol=spec.tol,
        path_tol=spec.path_tol_used,
        method=spec.method,
        on_state=on_state,
        keep_states=keep_states,
    )
    options = dict(until=spec.until, stop_on_energy=stop_on_energy, stop_at_shank=spec.stop_at_shank,
                   wrinkling=spec.wrinkling)
    return IndentResult.from_core(res, energy_formula=spec.energy_formula, method=spec.method,
                                  run_options=options)


@_keywords(IndentSpec)
def indent(spec: IndentSpec | Mapping[str, Any] | None = None, /, *,
           J0: float | Sequence[float] | str = 15.0,
           rho: float | Sequence[float] | str = 0.5,
           r0: float | Sequence[float] | str = 1.5,
           pressure: str = "volume",
           material: str = "varga",
           stretch_limit: float = 100.0,
           until: float | None = None,
           stop_on_energy: bool = False,
           stop_at_shank: bool = False,
           wrinkling: str = "relax",
           energy_formula: str = "corrected",
           profiles_at: Sequence[float] | str = (),
           tol: float = 1e-6,
           path_tol: float | None = None,
           method: str = "collocation",
           on_state: Callable[[Case, dict], None] | None = None):
    """Indent every case from first contact to its first terminal stop (``membrane indent``).

    Quantities are nondimensional: R = 1, G = 1 (the reference radius and the membrane modulus);
    see the README, "Physical units".

    Parameters
    ----------
    spec : IndentSpec or dict, optional
        A spec to start from; the keyword options given override its fields.
    J0, rho, r0 : number, list, numpy array or pandas Series, or text (``"0.1,0.2"``, ``"1.1:1.5:0.1"``)
        Varga parameter J0 > 1 (J0 = max areal dilation J at local failure), indenter radius
        rho/R in (0, min(J0 - 1, 1)], inflation r0/R > 1.  Every combination is a case, J0 slowest.
    pressure : {"volume", "constant"}
        V = V0 (fluid-filled), or p = p0 (a permeable membrane, thesis 4.0.3).
    material : {"varga", "neo-hookean"}
    stretch_limit : float
        The neo-Hookean run's end: the pole stretch lam(0) > r0 at which it stops (stop
        ``stretch_limit``; that material has no local failure).  Not used by ``varga``.
    until : float, optional
        End at d/(2 r0) = ``until`` (stop ``end_reached``).
    stop_on_energy : bool
        End at the energy failure E = E_p under ``energy_formula``, as the thesis does.
    stop_at_shank : bool
        End when the contact reaches the cap's equator.
    wrinkling : {"relax", "stop"}
        At wrinkling onset (hoop tension zero, the event ``wrinkling``): go on with a hoop-wrinkled
        zone (tension-field theory) to the first terminal stop, or end there.
    energy_formula : {"corrected", "thesis"}
        The E_p the results speak of first (``repr``, :meth:`IndentResult.plot`) and that
        ``stop_on_energy`` stops at; every result carries both (``failure``, the E/E_p columns).
    profiles_at : list of float
        Displacements d/(2 r0) where a state is solved exactly and its profile kept
        (:meth:`IndentResult.profile` computes any other on demand).
    tol : float
        Solver tolerance in (0, 0.1] of every event row and requested displacement.
    path_tol : float, optional
        Tolerance of the rows between events (``membrane indent --path-tol``; default 1e-3, or
        ``tol`` if looser).
    method : {"collocation", "shooting"}
        The core, or the thesis's RK4 shooting baseline.
    on_state : callable, optional
        ``on_state(case, row)`` for every converged state, in arrival order.

    Returns
    -------
    list of IndentResult
        One per case (:func:`cases` order): ``res.failure``, ``res.to_frame()``,
        ``res.profile(d_bar)``, ``res.profile_at_stop()``, ``res.plot(...)``.
    """
    out = []
    for case in cases(spec):
        hook = None if on_state is None else (lambda row, c=case: on_state(c, row))
        out.append(indent_case(spec, case, on_state=hook))
    return out


# --------------------------------------------------------------------------------------------
# penetration energy and critical inflation (closed forms; no BVP)
# --------------------------------------------------------------------------------------------


@_keywords(PenetrationEnergySpec)
def penetration_energy(spec: PenetrationEnergySpec | Mapping[str, Any] | None = None, /, *,
                       J0: float | Sequence[float] | str = (2.0, 5.0, 10.0, 15.0),
                       rho: float | Sequence[float] | str = "0:1:0.01",
                       formula: str = "corrected") -> dict:
    """E_p/(A G) of 2.212 for every admissible (J0, rho) pair, under both closed forms
    (``membrane penetration-energy``; A = 4 pi R^2, G the membrane modulus).

    ``rho`` = 0 is the limit rho -> 0; a pair outside the domain rho <= min(J0 - 1, 1) is skipped.

    Returns ``{"formula", "table", "skipped"}``: ``table`` maps column name to list
    (:data:`PENETRATION_COLUMNS`, plus ``E_p_quadrature_over_AG`` when the formula is
    ``quadrature``); ``skipped`` lists the (J0, rho) pairs outside the domain 2.232.
    """
    import numpy as np

    from membrane_cli.core import penetration as pen

    pairs = spec.pairs()
    J0 = np.array([p[0] for p in pairs], float)
    rho = np.array([p[1] for p in pairs], float)
    table: dict[str, list] = {"J0": J0.tolist(), "rho": rho.tolist()}
    for formula in ("corrected", "thesis") + (("quadrature",) if spec.formula == "quadrature" else ()):
        table[formula_column(formula)] = np.asarray(pen.penetration_energy(J0, rho, formula=formula), float).tolist()
    kept = set(pairs)
    skipped = [(a, b) for a in spec.J0 for b in spec.rho if (a, b) not in kept]
    return {"formula": spec.formula, "table": table, "skipped": skipped}


def formula_column(formula: str) -> str:
    """Name of the penetration-energy column that holds ``formula``'s value."""
    return {"corrected": "E_p_over_AG", "thesis": "E_p_thesis_over_AG",
            "quadrature": "E_p_quadrature_over_AG"}[formula]


@_keywords(CriticalInflationSpec)
def critical_inflation(spec: CriticalInflationSpec | Mapping[str, Any] | None = None, /, *,
                       J0: float | Sequence[float] | str = "1.1:20:0.01",
                       rho: float | Sequence[float] | str = 0.0,
                       formula: str = "corrected",
                       r0: float | Sequence[float] | str | None = None,
                       pressure_J0: float | Sequence[float] | str = (2.0, 5.0, 10.0, 15.0)):
    """Critical inflation r0/R of immediate failure for each (J0, rho) as a DataFrame
    (``membrane critical-inflation``, section 4.0.4, Fig. 4.16).

    Columns :data:`CRITICAL_COLUMNS`: ``mode`` is ``local`` (r0/R = sqrt(J0): the inflated sphere
    already reaches J = J0) or ``energy`` (its energy already equals E_p under ``formula``),
    whichever comes first; ``r0_pmax``, ``p_max`` the inflation-pressure maximum of that J0.
    ``rho`` = 0 is the limit rho -> 0.  ``df.attrs`` holds

    formula         the E_p formula
    crossover_J0    ``{rho: J0 or None}``, where the governing mode changes for J0 in (1, 1000]
                    (None: one mode governs throughout)
    pressure_table  the inflated sphere (p R/G of 3.12, J/J0, E/(A G)) over the ``r0`` grid
                    (default 1:3:0.01) for each ``pressure_J0``, as columns
                    (:data:`PRESSURE_COLUMNS` -> lists): ``pd.DataFrame(df.attrs["pressure_table"])``.
                    Plain lists, not a DataFrame: pandas compares and deep-copies ``attrs`` in
                    ``concat``, ``merge`` and most operations, and a DataFrame there made
                    ``pd.concat`` of two results fail (truth value of a DataFrame is ambiguous)
    warnings        requested r0 beyond the pressure maximum (unstable under pressure control)
    """
    import pandas as pd

    res = critical_inflation_data(spec)
    df = pd.DataFrame(res["table"], columns=list(CRITICAL_COLUMNS))
    df.attrs.update(formula=res["formula"], crossover_J0=res["crossover_J0"], warnings=res["warnings"],
                    pressure_table=_columns(res["pressure_table"], PRESSURE_COLUMNS))
    return df


def critical_inflation_data(spec: CriticalInflationSpec) -> dict:
    """What :func:`critical_inflation` returns, as plain data (the command's job writes it):
    ``{"formula", "crossover_J0", "table", "pressure_table", "warnings"}``, tables as column dicts."""
    from membrane_cli.core import critical as crit

    crossover = {rho: crit.crossover_J0(rho=rho, formula=spec.formula) for rho in spec.rho}
    ptab, warnings = _pressure_table(spec)
    return {"formula": spec.formula, "crossover_J0": crossover, "table": _critical_table(spec),
            "pressure_table": ptab, "warnings": warnings}


def _critical_table(spec: CriticalInflationSpec) -> dict[str, list]:
    import numpy as np

    from membrane_cli.core import critical as crit

    table: dict[str, list] = {k: [] for k in CRITICAL_COLUMNS}
    for rho in spec.rho:
        J0s = [J0 for J0, r in spec.pairs() if r == rho]
        if not J0s:
            continue
        t = crit.critical_inflation_table(J0s, rho, spec.formula)
        r_max, p_max = crit.pressure_maximum(np.asarray(J0s, float))
        cols = {**{k: np.asarray(t[k]).tolist() for k in ("J0", "r0_crit", "r0_local", "r0_energy")},
                "mode": list(t["mode"]), "rho": [rho] * len(J0s),
                "r0_pmax": np.atleast_1d(r_max).tolist(), "p_max": np.atleast_1d(p_max).tolist()}
        for k in CRITICAL_COLUMNS:
            table[k] += cols[k]
    return table


def _pressure_table(spec: CriticalInflationSpec) -> tuple[dict[str, list], list[str]]:
    import numpy as np

    from membrane_cli.core import critical as crit

    r0_grid = np.asarray(spec.r0_grid(), float)
    ptab: dict[str, list] = {k: [] for k in PRESSURE_COLUMNS}
    warnings = []
    for J0 in spec.pressure_J0:
        r0_at_max, p_max = crit.pressure_maximum(J0)
        t = crit.inflation_pressure_table(J0, r0_grid)
        beyond = r0_grid > r0_at_max
        for k in PRESSURE_COLUMNS[:-1]:
            ptab[k] += np.asarray(t[k]).tolist()
        ptab["beyond_max"] += beyond.tolist()
        if spec.r0 is not None and beyond.any():
            warnings.append(
                f"J0 = {J0:g}: r0 = {', '.join(f'{v:g}' for v in r0_grid[beyond])} beyond the inflation-pressure "
                f"maximum p R/G = {p_max:.6g} at r0/R = {r0_at_max:.6g} (unstable under pressure control)"
            )
    return ptab, warnings


# --------------------------------------------------------------------------------------------
# failure map
# --------------------------------------------------------------------------------------------


@_keywords(FailureMapSpec)
def failure_map(spec: FailureMapSpec | Mapping[str, Any] | None = None, /, *,
                J0: float | Sequence[float] | str = 5.0,
                rho: float | Sequence[float] | str = (0.01, 0.1, 0.2, 0.5, 1.0),
                r0: float | Sequence[float] | str | None = None,
                r0_step: float = 0.05,
                energy_formula: str = "corrected",
                tol: float = 1e-6,
                path_tol: float = 1e-2,
                wrinkling: str = "relax",
                method: str = "curve",
                workers: int | None = None,
                scheduler: str | None = None):
    """The failure map as a DataFrame, without files (``membrane failure-map``, 4.0.5).

    One row per case (J0, rho/R, r0/R), sorted, columns ``commands.failure_cases.COLUMNS``: the
    located local failure ``d_local_bar`` and energy failures ``d_energy_bar`` (corrected E_p),
    ``d_energy_thesis_bar`` (printed), the governing ``d_fail_bar`` and ``mode`` under
    ``energy_formula``, the wrinkling onset ``d_wrinkle_bar`` (``wrinkling="relax"``: the path goes
    on past it with a tension-field zone; ``"stop"``: it ends there), and the path's stop.  ``r0`` None: per (J0, rho), 1 + r0_step, ... below
    the critical inflation under ``energy_formula``.  ``method="curve"`` (default) follows
    each failure event in r0 per (J0, rho) and solves by the path method only the cases the curves
    do not certify (the same rows; on the thesis grid 0.7 of the path method's time, on a grid of
    step 0.005 0.4); ``"path"`` indents every case.  The cases run on ``workers`` processes
    (every core by default) or on the Dask ``scheduler``.  ``df.attrs``: ``energy_formula``,
    ``method``, ``changes`` (a DataFrame of the located mode changes and critical inflations,
    columns ``commands.failure_cases.CHANGE_COLUMNS``) and ``curves`` (counts: cases from curves,
    fallbacks to the path method, coarse path checks, solves spent locating the changes).
    """
    import pandas as pd

    from membrane_cli.commands import failure_cases as fc
    from membrane_cli.parallel import WorkerLost, default_workers, execute, lost_hint

    kw = dict(tol=spec.tol, path_tol=spec.path_tol, energy_formula=spec.energy_formula, keep_rows=False,
              wrinkling=spec.wrinkling)
    cases = spec.cases()
    tasks = [((J0_, rho_, r0_), kw) for J0_, rho_, r0_ in cases]
    if spec.method == "curve":
        # cases the inflated sphere decides need no curve; the others go by (J0, rho)
        tasks = [t for t in tasks if fc.decided_by_inflation(t[0][0], t[0][2])]
        tasks += fc.group_tasks([c for c in cases if not fc.decided_by_inflation(c[0], c[2])], kw)
    rows, changes, stats = [], [], {}
    with contextlib.closing(execute(tasks, fc.solve_unit, workers=spec.workers or default_workers(),
                                    scheduler=spec.scheduler, preload=fc.WORKER_MODULES)) as results:
        for args, result in results:
            if isinstance(result, BaseException):
                name = case_name(*args) if not isinstance(args[2], tuple) else f"J{args[0]:g}_rho{args[1]:g}"
                raise WorkerLost(f"{name} lost with its worker: {str(result).rstrip('.')}{lost_hint(result)}") from result
            if "group_rows" in result:
                rows += result["group_rows"]
                changes += result["changes"]
                for k, v in result["stats"].items():
                    stats[k] = stats.get(k, 0) + v
            else:
                rows.append(result["row"])
    df = pd.DataFrame(fc.sort_rows(rows), columns=list(fc.COLUMNS))
    # a column without a value anywhere (None) is a float column of NaN, as read from the CSV
    df = df.astype({c: float for c in df.columns if df[c].dtype == object and df[c].map(_is_number).all()})
    df.attrs["energy_formula"] = spec.energy_formula
    df.attrs["method"] = spec.method
    # plain lists, not a DataFrame (see critical_inflation): pd.DataFrame(df.attrs["changes"])
    df.attrs["changes"] = _columns({c: [ch.get(c) for ch in changes] for c in fc.CHANGE_COLUMNS},
                                   fc.CHANGE_COLUMNS)
    df.attrs["curves"] = stats
    return df


def _is_number(v) -> bool:
    return v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))


def _columns(table: dict, columns) -> dict[str, list]:
    """A side table for ``df.attrs``: its columns as lists of Python values (numpy values and
    arrays in ``attrs`` would be compared elementwise by pandas)."""
    out = {}
    for c in columns:
        v = table.get(c, [])
        out[c] = [x.item() if hasattr(x, "item") else x for x in (v.tolist() if hasattr(v, "tolist") else v)]
    return out


def resume(run_dir: str | Path, *, workers: int | str | None = None, scheduler: str | None = None,
           figures: bool | None = None, json_out: bool = False, quiet: bool = False) -> tuple[int, dict]:
    """Finish the interrupted map of ``run_dir`` in that folder; return ``(exit_code, payload)``.

    The physics comes from ``run_dir/spec.json``; ``workers`` / ``scheduler`` (either replaces
    both) and ``figures`` may change.  Raises :class:`~membrane_cli.errors.SpecError` before any
    work when the folder is not a failure-map run folder or its run is still going.
    """
    from membrane_cli.commands.failure_map import resume as resume_map

    return resume_map(run_dir, workers=workers, scheduler=scheduler, figures=figures, json_out=json_out,
                      quiet=quiet)


# --------------------------------------------------------------------------------------------
# fit
# --------------------------------------------------------------------------------------------


def fit_data(spec: FitSpec):
    """The spec's data file, read and validated: ``(CurveFile, FitData)`` (data units, SI;
    :func:`membrane_cli.fitting.load_fit_data`)."""
    from membrane_cli import fitting

    return fitting.load_fit_data(spec)


@_keywords(FitSpec)
def fit(spec: FitSpec | Mapping[str, Any] | None = None, /, *,
        data: str | None = None,
        d_column: str = "d",
        F_column: str = "F",
        length_unit: str | None = None,
        force_unit: str | None = None,
        indenter_radius: float | None = None,
        inflated_radius: float | None = None,
        pressure: str = "volume",
        material: str = "varga",
        fix: Mapping[str, float] | Sequence[str] | str | None = None,
        tol: float = 1e-4,
        on_progress: Callable[[str], None] | None = None):
    """Fit G (and J0, r0 unless fixed) to the force-indentation curve in ``data``, a CSV file
    (``membrane fit``, issue 15).

    ``length_unit`` (m, mm, um, nm) is that of the indentation column and of both radii,
    ``force_unit`` (N, mN, uN, nN, pN) that of the force column; ``fix`` holds parameters at a
    value (``{"J0": 15}``; G in N/m).  Returns a :class:`~membrane_cli.fitting.FitResult`:
    ``parameters`` (value, ci95, unit), ``correlation``, ``predicted_failure`` per E_p formula,
    ``warnings``, ``points`` and ``curve`` in the data's units; ``as_dict()`` is the CLI's JSON
    without the run folder.  ``on_progress(message)`` sees the fit's progress lines.  For arrays
    instead of a file: :func:`membrane_cli.fitting.prepare_data` and
    :func:`membrane_cli.fitting.fit`.
    """
    from membrane_cli import fitting

    _, fdata = fit_data(spec)
    return fitting.fit(fdata, material=spec.material, pressure=spec.pressure, fix=spec.fix,
                       tol=spec.tol, on_progress=on_progress)
