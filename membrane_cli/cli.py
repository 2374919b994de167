"""The ``membrane`` command line: typer only, options -> spec dicts -> the runner.

Each command collects the flags the user gave (``None`` means "not given": the spec file's value,
then the model's default, applies), builds the spec with :func:`build_spec` and hands it with its
job (:func:`membrane_cli.commands.job_for`) to :func:`membrane_cli.runner.run_job`.  Nothing heavy
is imported at module level: ``membrane --help`` and ``membrane --version`` must not import
scipy, pandas or matplotlib (a test checks).

Adding a command: a spec model in :mod:`membrane_cli.specs.models` (listed in ``SPECS``), a job
module in :mod:`membrane_cli.commands` (listed in ``commands.JOBS``), and here a function taking
the shared option types below and calling :func:`_run`.

The option blocks of the commands look alike (``--J0``, ``--rho``, ... and the output options):
typer reads each command's options from its own signature, so they are declared per command, each
with its own default and help text; the shared ones are the ``*Opt`` types below.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from membrane_cli import __version__

app = typer.Typer(
    name="membrane",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    # plain click help: rich markup would eat the "[default: ...]" in the help texts, and plain
    # help (and plain usage errors) start faster
    rich_markup_mode=None,
    context_settings={"help_option_names": ["-h", "--help"]},
)


# --------------------------------------------------------------------------------------------
# shared options (numbers are taken as text and parsed by the spec, so lists, ranges, NaN and
# typos all get the same one-line message naming the parameter).  The commands' option blocks
# below look alike on purpose: typer reads a command's options from its own signature, each with
# its own default and help text, so they are declared per command (``duplicates`` lists them).
# --------------------------------------------------------------------------------------------


def _opt(flag: str, help: str, metavar: str | None = None, **kw) -> Any:
    return typer.Option(flag, help=help, metavar=metavar, show_default=False, **kw)


LIST = "LIST"  # "0.1,0.2" or "start:stop:step" (inclusive), or both mixed

#: the end of every command's --help: what the numbers mean (click keeps \b paragraphs as written)
UNITS = """\b
Quantities are nondimensional: lengths in R (the radius of the stress-free
sphere, R = 1), tensions and moduli in G (the membrane's shear modulus times
its thickness, G = 1). J0 is the Varga material's limit of areal dilation:
local failure when J = lam mu reaches J0 (J0 = 15: the membrane's area may grow
15-fold). rho = rho/R is the indenter radius, r0 = r0/R the inflated radius,
d/(2 r0) the indenter displacement over the inflated diameter (0: first
contact, 1: at the support). Outputs: force F/(G r0), pressure p/p0 (p0 the
inflation pressure) or p R/G, energy E/(A G) with A = 4 pi R^2, E/E_p over the
penetration energy; see the README, "Physical units"."""
OutOpt = Annotated[Optional[str], _opt("--out", "Parent folder of the run folder [default: runs].", "DIR")]
FiguresOpt = Annotated[Optional[bool], _opt("--figures/--no-figures", "Draw figures from the tables [default: on].")]
FormatOpt = Annotated[Optional[str], _opt("--format", "Figure format [default: png].", "png|pdf|svg")]
JsonOpt = Annotated[bool, _opt("--json", "Print one JSON object on stdout and nothing else there.")]
QuietOpt = Annotated[bool, _opt("--quiet", "No progress, messages or summary (errors still on stderr).")]
SpecOpt = Annotated[
    Optional[Path], _opt("--spec", "Read options from a TOML/JSON/YAML spec file; flags given override it.", "FILE")
]
FigureSizeOpt = Annotated[
    Optional[str], _opt("--figure-size", "Size of a one-panel figure in inches, WIDTH,HEIGHT [default: 6,4.2].",
                        "W,H")
]
FontSizeOpt = Annotated[Optional[str], _opt("--font-size", "Base font size of the figures, points [default: 10].",
                                            "PT")]
StyleOpt = Annotated[
    Optional[str], _opt("--style", "A matplotlib style file (.mplstyle) or style name, applied before --figure-size "
                        "and --font-size.", "FILE")
]


def _output_flags(out, figures, fmt, figure_size=None, font_size=None, style=None) -> dict[str, Any]:
    return {"out": out, "figures": figures, "format": fmt, "figure_size": figure_size, "font_size": font_size,
            "style": style}


def build_spec(command: str, spec_file: Path | None, flags: dict[str, Any]):
    """The validated spec: model defaults < spec file < flags given on the command line."""
    from membrane_cli.specs import SPECS, spec_from_file, validate

    given = {k: v for k, v in flags.items() if v is not None}
    if spec_file is not None:
        return spec_from_file(spec_file, command, given)
    return validate(SPECS[command], {"command": command, **given})


def _fail(msg: str, code: int = 2):
    from membrane_cli.runner import error

    error(msg)
    raise typer.Exit(code)


def _run_spec(spec, *, json_out: bool, quiet: bool) -> None:
    """Run a validated spec in a new run folder and exit with the job's code."""
    from membrane_cli import runner
    from membrane_cli.commands import job_for

    code, _ = runner.run_job(spec, job_for(spec.command), argv=list(sys.argv), json_out=json_out, quiet=quiet)
    raise typer.Exit(code)


def _run(command: str, spec_file: Path | None, flags: dict[str, Any], *, json_out: bool, quiet: bool) -> None:
    """Validate (exit 2 on bad input, before anything is written), run, exit with the job's code."""
    from membrane_cli.errors import SpecError

    try:
        spec = build_spec(command, spec_file, flags)
    except SpecError as exc:
        _fail(str(exc))
    _run_spec(spec, json_out=json_out, quiet=quiet)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"membrane {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool, typer.Option("--version", help="Print the version and exit.", callback=_version, is_eager=True)
    ] = False,
) -> None:
    """Indentation and failure of a fluid-filled spherical elastic membrane (Varga material).

    Every command writes a new run folder under runs/ (spec.json, manifest.json, tables/,
    figures/, run.log). Number options take lists and inclusive ranges: 0.1,0.2 or 0:1:0.01.

    Exit codes: 0 done, 1 internal error, 2 bad input, 3 a case ended in solver_failure,
    4 output became unwritable, 130 interrupted.
    """


# --------------------------------------------------------------------------------------------
# membrane indent
# --------------------------------------------------------------------------------------------


#: the options of ``membrane indent`` (the output options are the shared ones above), declared
#: here so that the command's signature reads one line per option
IJ0Opt = Annotated[Optional[str], _opt("--J0", "Varga parameter(s) J0 > 1 [default: 15].", LIST)]
IRhoOpt = Annotated[
    Optional[str], _opt("--rho", "Indenter radius rho/R, 0 < rho <= min(J0 - 1, 1) [default: 0.5].", LIST)
]
IR0Opt = Annotated[Optional[str], _opt("--r0", "Inflation r0/R > 1 [default: 1.5].", LIST)]
IPressureOpt = Annotated[
    Optional[str], _opt("--pressure", "volume (V = V0) or constant (permeable, p = p0) [default: volume].",
                        "volume|constant")
]
IMaterialOpt = Annotated[Optional[str], _opt("--material", "Strain energy [default: varga].", "varga|neo-hookean")]
IStretchLimitOpt = Annotated[
    Optional[str], _opt("--stretch-limit", "neo-Hookean only (it has no local failure): end where the pole "
                        "stretch lam(0) reaches L > r0 (stop stretch_limit) [default: 100].", "L")
]
IUntilOpt = Annotated[
    Optional[str], _opt("--until", "End at this d/(2 r0) in (0, 1) [default: the first terminal stop].", "D")
]
IStopOnEnergyOpt = Annotated[
    Optional[bool], _opt("--stop-on-energy/--no-stop-on-energy",
                         "End at the energy failure E = E_p under --energy-formula, as the thesis does.")
]
IStopAtShankOpt = Annotated[
    Optional[bool], _opt("--stop-at-shank/--no-stop-at-shank",
                         "End when the contact reaches the cap's equator (three-region model) instead of "
                         "going on with the membrane on the cylinder.")
]
IWrinklingOpt = Annotated[
    Optional[str], _opt("--wrinkling", "At wrinkling onset: go on with a tension-field (hoop-wrinkled) zone, or "
                        "stop there [default: relax].", "relax|stop")
]
IEnergyFormulaOpt = Annotated[
    Optional[str], _opt("--energy-formula", "E_p of --stop-on-energy, the figures' E/E_p and markers, and the "
                        "summary's first sentence: corrected (integral 2.212) or thesis (printed 2.227); tables "
                        "carry both [default: corrected].", "corrected|thesis")
]
IProfilesAtOpt = Annotated[
    Optional[str], _opt("--profiles-at", "d/(2 r0) values where states are computed and profiles written, "
                        "added to the shape figure (which by default shows about 1/3 and 2/3 of the "
                        "stop's displacement and the stop).", LIST)
]
ITolOpt = Annotated[
    Optional[str], _opt("--tol", "Solver tolerance of every event and requested displacement, in (0, 0.1] "
                        "[default: 1e-6].", "TOL")
]
IPathTolOpt = Annotated[
    Optional[str], _opt("--path-tol", "Tolerance of the rows between events, in [tol, 0.1] "
                        "[default: 1e-3, or tol if looser]; at most r0 - 1 (not below tol).", "TOL")
]
IMethodOpt = Annotated[
    Optional[str], _opt("--method", "Solver; shooting is the thesis's baseline [default: collocation].",
                        "collocation|shooting")
]
IRadiusOpt = Annotated[
    Optional[str], _opt("--radius", "Reference radius R: adds the dimensional columns d, contact_radius, ... "
                        "in --length-unit.", "R")
]
IInflatedRadiusOpt = Annotated[
    Optional[str], _opt("--inflated-radius", "Or the measured inflated radius r0 R (R = it / r0 per case).", "A")
]
IModulusOpt = Annotated[
    Optional[str], _opt("--modulus", "Membrane modulus G in N/m: adds F (in --force-unit) and p (Pa).", "G")
]
ILengthUnitOpt = Annotated[Optional[str], _opt("--length-unit", "Unit of the radii and of d.", "m|mm|um|nm")]
IForceUnitOpt = Annotated[Optional[str], _opt("--force-unit", "Unit of F.", "N|mN|uN|nN|pN")]


@app.command("indent", epilog=UNITS)
def indent(
    J0: IJ0Opt = None,
    rho: IRhoOpt = None,
    r0: IR0Opt = None,
    pressure: IPressureOpt = None,
    material: IMaterialOpt = None,
    stretch_limit: IStretchLimitOpt = None,
    until: IUntilOpt = None,
    stop_on_energy: IStopOnEnergyOpt = None,
    stop_at_shank: IStopAtShankOpt = None,
    wrinkling: IWrinklingOpt = None,
    energy_formula: IEnergyFormulaOpt = None,
    profiles_at: IProfilesAtOpt = None,
    tol: ITolOpt = None,
    path_tol: IPathTolOpt = None,
    method: IMethodOpt = None,
    radius: IRadiusOpt = None,
    inflated_radius: IInflatedRadiusOpt = None,
    modulus: IModulusOpt = None,
    length_unit: ILengthUnitOpt = None,
    force_unit: IForceUnitOpt = None,
    out: OutOpt = None,
    figures: FiguresOpt = None,
    fmt: FormatOpt = None,
    figure_size: FigureSizeOpt = None,
    font_size: FontSizeOpt = None,
    style: StyleOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    spec: SpecOpt = None,
) -> None:
    """Indent the inflated membrane from first contact to its first terminal stop.

    Every combination of the --J0, --rho and --r0 lists is a case; all cases go into one run
    folder, one table each (tables/<case>.csv), overlaid in the figures. Each case's stop and
    its governing failure under each E_p formula are in the summary, in tables/summary.csv and
    in --json (cases[i].failure); shapes_<case> shows the deformed membrane.
    """
    flags = dict(J0=J0, rho=rho, r0=r0, pressure=pressure, material=material, stretch_limit=stretch_limit,
                 until=until,
                 stop_on_energy=stop_on_energy, stop_at_shank=stop_at_shank, wrinkling=wrinkling,
                 energy_formula=energy_formula, profiles_at=profiles_at,
                 tol=tol, path_tol=path_tol, method=method, radius=radius, inflated_radius=inflated_radius,
                 modulus=modulus, length_unit=length_unit, force_unit=force_unit,
                 **_output_flags(out, figures, fmt, figure_size, font_size, style))
    _run("indent", spec, flags, json_out=json_out, quiet=quiet)


# --------------------------------------------------------------------------------------------
# membrane penetration-energy, membrane critical-inflation
# --------------------------------------------------------------------------------------------


@app.command("penetration-energy", epilog=UNITS)
def penetration_energy(
    J0: Annotated[Optional[str], _opt("--J0", "Varga parameter(s) J0 > 1 [default: 2,5,10,15].", LIST)] = None,
    rho: Annotated[
        Optional[str],
        _opt("--rho", "rho/R >= 0 (0: the limit); kept where <= min(J0 - 1, 1) [default: 0:1:0.01].", LIST),
    ] = None,
    formula: Annotated[
        Optional[str], _opt("--formula", "corrected (integral 2.212), thesis (printed 2.227) or quadrature [default: corrected].",
             "corrected|thesis|quadrature")
    ] = None,
    out: OutOpt = None,
    figures: FiguresOpt = None,
    fmt: FormatOpt = None,
    figure_size: FigureSizeOpt = None,
    font_size: FontSizeOpt = None,
    style: StyleOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    spec: SpecOpt = None,
) -> None:
    """Tabulate the penetration energy E_p/(A G) against rho/R and J0 (thesis 2.6, Fig. 2.8)."""
    flags = dict(J0=J0, rho=rho, formula=formula, **_output_flags(out, figures, fmt, figure_size, font_size, style))
    _run("penetration-energy", spec, flags, json_out=json_out, quiet=quiet)


@app.command("critical-inflation", epilog=UNITS)
def critical_inflation(
    J0: Annotated[Optional[str], _opt("--J0", "Varga parameter(s) J0 > 1 [default: 1.1:20:0.01].", LIST)] = None,
    rho: Annotated[
        Optional[str], _opt("--rho", "rho/R >= 0; 0 is the limit rho -> 0 of section 4.0.4 [default: 0].", LIST)
    ] = None,
    formula: Annotated[
        Optional[str], _opt("--formula", "Penetration-energy formula [default: corrected].", "corrected|thesis")
    ] = None,
    r0: Annotated[
        Optional[str],
        _opt("--r0", "r0/R values of the inflation-pressure table; warns beyond its maximum [default: 1:3:0.01].", LIST),
    ] = None,
    pressure_J0: Annotated[
        Optional[str], _opt("--pressure-J0", "J0 values of the inflation-pressure table [default: 2,5,10,15].", LIST)
    ] = None,
    out: OutOpt = None,
    figures: FiguresOpt = None,
    fmt: FormatOpt = None,
    figure_size: FigureSizeOpt = None,
    font_size: FontSizeOpt = None,
    style: StyleOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    spec: SpecOpt = None,
) -> None:
    """Critical inflation r0/R of immediate failure, and its mode, against J0 (4.0.4, Fig. 4.16).

    Also tabulates the inflation pressure p R/G (3.12) against r0/R with its maximum.
    """
    flags = dict(J0=J0, rho=rho, formula=formula, r0=r0, pressure_J0=pressure_J0,
                 **_output_flags(out, figures, fmt, figure_size, font_size, style))
    _run("critical-inflation", spec, flags, json_out=json_out, quiet=quiet)


# --------------------------------------------------------------------------------------------
# membrane failure-map (job: membrane_cli/commands/failure_map.py)
# --------------------------------------------------------------------------------------------


def _resume_failure_map(run_dir: Path, given: dict, *, workers, scheduler, figures, json_out: bool,
                        quiet: bool) -> None:
    """``membrane failure-map --resume RUN_DIR``: the map's options come from RUN_DIR/spec.json, so
    any other option of the map given with it (``given``: flag -> value or None) is bad input."""
    extra = [k for k, v in given.items() if v is not None]
    if extra:
        _fail(f"'resume' takes the map's options from RUN_DIR/spec.json; only --workers, --scheduler, "
              f"--no-figures, --json and --quiet may be given with it: {', '.join(extra)}")
    from membrane_cli.commands.failure_map import resume as resume_map
    from membrane_cli.errors import MembraneError

    try:
        code, _ = resume_map(run_dir, workers=workers, scheduler=scheduler, figures=figures, argv=list(sys.argv),
                             json_out=json_out, quiet=quiet)
    except MembraneError as exc:  # not a resumable folder (2), or its manifest cannot be rewritten (4)
        _fail(str(exc), exc.exit_code)
    raise typer.Exit(code)


@app.command("failure-map", epilog=UNITS)
def failure_map(
    J0: Annotated[Optional[str], _opt("--J0", "Varga parameter(s) J0 > 1 [default: 5].", LIST)] = None,
    rho: Annotated[
        Optional[str], _opt("--rho", "rho/R, 0 < rho <= min(J0 - 1, 1) [default: 0.01,0.1,0.2,0.5,1].", LIST)
    ] = None,
    r0: Annotated[
        Optional[str],
        _opt("--r0", "Inflations r0/R > 1 [default: 1 + r0-step, 1 + 2 r0-step, ... below the critical inflation "
             "under --energy-formula, per J0 and rho, with a finer step where that leaves fewer than 4].", LIST),
    ] = None,
    r0_step: Annotated[Optional[str], _opt("--r0-step", "Step of the default r0 grid [default: 0.05].", "STEP")] = None,
    energy_formula: Annotated[
        Optional[str], _opt("--energy-formula", "E_p that decides d_fail_bar and mode [default: corrected].",
                            "corrected|thesis")
    ] = None,
    tol: Annotated[Optional[str], _opt("--tol", "Tolerance of located events [default: 1e-6].", "TOL")] = None,
    path_tol: Annotated[
        Optional[str], _opt("--path-tol", "Tolerance between events, in [tol, 0.1] [default: 1e-2]; at most r0 - 1 "
                             "for a barely inflated case (not below tol).", "TOL")
    ] = None,
    workers: Annotated[
        Optional[str], _opt("--workers", "Worker processes; 1 runs in this process [default: every core].", "N")
    ] = None,
    scheduler: Annotated[
        Optional[str], _opt("--scheduler", "Send the cases to this Dask scheduler (pip install '.[cluster]').",
                            "ADDRESS")
    ] = None,
    keep_tables: Annotated[
        Optional[bool], _opt("--keep-tables/--no-keep-tables", "Also write each case's path table [default: off].")
    ] = None,
    wrinkling: Annotated[
        Optional[str],
        _opt("--wrinkling", "At wrinkling onset: go on with a tension-field zone to the failure, or stop "
             "there (the thesis's maps) [default: relax].", "relax|stop"),
    ] = None,
    method: Annotated[
        Optional[str],
        _opt("--method", "curve: follow each failure event in r0 per (J0, rho), certified, the path method "
             "where not (on the thesis grid about 0.7 of path's time); path: indent every case [default: curve; "
             "path with --keep-tables].", "curve|path"),
    ] = None,
    resume: Annotated[
        Optional[Path], _opt("--resume", "Finish the interrupted map of this run folder (its spec.json).", "RUN_DIR")
    ] = None,
    out: OutOpt = None,
    figures: FiguresOpt = None,
    fmt: FormatOpt = None,
    figure_size: FigureSizeOpt = None,
    font_size: FontSizeOpt = None,
    style: StyleOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    spec: SpecOpt = None,
) -> None:
    """Failure displacement d/(2 r0) and mode against inflation r0/R (thesis 4.0.5, Figs. 4.17-4.20).

    Every combination of J0, rho and r0 is a case.  --method curve (default) follows each failure
    event in r0 per (J0, rho), solves by the path method only the cases the curves do not certify,
    and locates the mode changes (tables/failure_map_changes.csv); --method path (and
    --keep-tables) indents every case to its first terminal stop.  The work runs in a pool of worker processes (or on a Dask
    cluster); finished cases are appended to tables/failure_map.csv at once, so --resume RUN_DIR
    finishes an interrupted map.
    """
    if resume is not None:
        given = {"--J0": J0, "--rho": rho, "--r0": r0, "--r0-step": r0_step, "--energy-formula": energy_formula,
                 "--tol": tol, "--path-tol": path_tol, "--keep-tables": keep_tables, "--wrinkling": wrinkling,
                 "--method": method, "--out": out,
                 "--format": fmt, "--figure-size": figure_size, "--font-size": font_size, "--style": style,
                 "--spec": spec}
        _resume_failure_map(resume, given, workers=workers, scheduler=scheduler, figures=figures,
                            json_out=json_out, quiet=quiet)
    flags = dict(J0=J0, rho=rho, r0=r0, r0_step=r0_step, energy_formula=energy_formula, tol=tol, path_tol=path_tol,
                 workers=workers, scheduler=scheduler, keep_tables=keep_tables, wrinkling=wrinkling, method=method,
                 **_output_flags(out, figures, fmt, figure_size, font_size, style))
    _run("failure-map", spec, flags, json_out=json_out, quiet=quiet)


# --------------------------------------------------------------------------------------------
# membrane fit (job: membrane_cli/commands/fit.py)
# --------------------------------------------------------------------------------------------


@app.command("fit")
def fit(
    data: Annotated[
        Optional[Path], typer.Argument(metavar="DATA.csv", show_default=False,
                                       help="CSV of indentation and force ('#' lines are comments; other columns ignored).")
    ] = None,
    d_column: Annotated[Optional[str], _opt("--d-column", "Column of the indentation [default: d].", "NAME")] = None,
    F_column: Annotated[Optional[str], _opt("--F-column", "Column of the force [default: F].", "NAME")] = None,
    length_unit: Annotated[
        Optional[str], _opt("--length-unit", "Unit of d and of the radii (required).", "m|mm|um|nm")
    ] = None,
    force_unit: Annotated[Optional[str], _opt("--force-unit", "Unit of F (required).", "N|mN|uN|nN|pN")] = None,
    indenter_radius: Annotated[
        Optional[str], _opt("--indenter-radius", "Radius a of the indenter's cap, in the length unit (required).", "A")
    ] = None,
    inflated_radius: Annotated[
        Optional[str], _opt("--inflated-radius", "Measured radius r0 R of the inflated membrane (required).", "A")
    ] = None,
    pressure: Annotated[
        Optional[str], _opt("--pressure", "volume (V = V0) or constant (permeable, p = p0) [default: volume].",
                            "volume|constant")
    ] = None,
    material: Annotated[Optional[str], _opt("--material", "Strain energy [default: varga].", "varga|neo-hookean")] = None,
    fix: Annotated[
        Optional[list[str]], _opt("--fix", "Hold a parameter at a value, e.g. J0=15 (G in N/m); repeatable.", "NAME=VALUE")
    ] = None,
    tol: Annotated[Optional[str], _opt("--tol", "Solver tolerance of the model's paths in (0, 0.01] [default: 1e-4].",
                                       "TOL")] = None,
    out: OutOpt = None,
    figures: FiguresOpt = None,
    fmt: FormatOpt = None,
    figure_size: FigureSizeOpt = None,
    font_size: FontSizeOpt = None,
    style: StyleOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
    spec: SpecOpt = None,
) -> None:
    """Fit the membrane modulus G, J0 and the inflation r0 to a measured force-indentation curve.

    One continuation path per trial parameter set; least squares on the relative force
    residual; 95% intervals and correlations from the Jacobian; warnings when the data do not
    identify a parameter; the failure the fitted model predicts under each E_p formula.
    """
    flags = dict(data=None if data is None else str(data), d_column=d_column, F_column=F_column,
                 length_unit=length_unit, force_unit=force_unit, indenter_radius=indenter_radius,
                 inflated_radius=inflated_radius, pressure=pressure, material=material,
                 fix=fix or None, tol=tol,
                 **_output_flags(out, figures, fmt, figure_size, font_size, style))
    _run("fit", spec, flags, json_out=json_out, quiet=quiet)


# --------------------------------------------------------------------------------------------
# membrane run, membrane reproduce
# --------------------------------------------------------------------------------------------


@app.command("run", epilog=UNITS)
def run(
    spec_file: Annotated[Path, typer.Argument(metavar="SPEC", help="TOML, JSON or YAML spec with a 'command' key.")],
    out: OutOpt = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Run a spec file; its 'command' key picks the command and the other keys are its options.

    \b
    Keys (the options' Python names, hyphens allowed; lists as arrays or as
    text such as "0.1,0.2" or "1.1:1.5:0.1"):
    command = "indent": J0, rho, r0, pressure, material, stretch_limit, until, stop_on_energy,
        stop_at_shank, wrinkling, energy_formula, profiles_at, tol, path_tol, method,
        radius, inflated_radius, modulus, length_unit, force_unit
    command = "penetration-energy": J0, rho, formula
    command = "critical-inflation": J0, rho, formula, r0, pressure_J0
    command = "failure-map": J0, rho, r0, r0_step, energy_formula, tol,
        path_tol, workers, scheduler, keep_tables, wrinkling, method
    command = "fit": data, d_column, F_column, length_unit, force_unit,
        indenter_radius, inflated_radius, pressure, material, fix, tol
    every command: out, figures, format, figure_size, font_size, style
    \b
    Example (indent.toml):
        command = "indent"
        J0 = 15
        rho = [0.1, 0.5]
        energy_formula = "thesis"
    """
    from membrane_cli.errors import SpecError
    from membrane_cli.specs import spec_from_file

    try:
        spec = spec_from_file(spec_file, None, {} if out is None else {"out": out})
    except SpecError as exc:
        _fail(str(exc))
    _run_spec(spec, json_out=json_out, quiet=quiet)


@app.command("reproduce")
def reproduce(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN_DIR", help="A run folder (holding spec.json).")],
    out: Annotated[
        Optional[str], _opt("--out", "Parent of the new run folder [default: RUN_DIR's parent].", "DIR")
    ] = None,
    figures: Annotated[
        Optional[bool], _opt("--figures/--no-figures", "Draw the figures [default: as the stored spec says].")
    ] = None,
    json_out: JsonOpt = False,
    quiet: QuietOpt = False,
) -> None:
    """Rerun a run folder's spec into a new folder and compare the tables (exit 0 match, 1 not).

    The verdict compares the tables only (to 100 x the spec's tolerance); figures are drawn as
    the stored spec says unless --figures or --no-figures is given.
    """
    from membrane_cli.commands.reproduce import reproduce as reproduce_run
    from membrane_cli.errors import SpecError

    try:
        code = reproduce_run(run_dir, out=out, figures=figures, argv=list(sys.argv), json_out=json_out, quiet=quiet)
    except SpecError as exc:
        _fail(str(exc))
    raise typer.Exit(code)


# --------------------------------------------------------------------------------------------
# membrane collect (no run folder: it reads them)
# --------------------------------------------------------------------------------------------


@app.command("collect", epilog=UNITS)
def collect(
    run_dirs: Annotated[list[Path], typer.Argument(metavar="RUN_DIR...", help="indent and failure-map run folders.",
                                                   show_default=False)],
    out: Annotated[Optional[Path], _opt("--out", "Write the CSV to FILE [default: stdout].", "FILE")] = None,
    quiet: QuietOpt = False,
) -> None:
    """One CSV of every case's summary row from any number of run folders.

    \b
    Columns: run_dir, command, status, then those of tables/summary.csv:
    case, J0, rho, r0, pressure, material, stop_reason, stop_d_bar,
    mode_corrected, d_fail_corrected_bar, mode_thesis, d_fail_thesis_bar
    (the governing failure under each E_p formula: mode local, energy, none or
    unknown; d_fail empty unless local or energy). Folders of other commands are
    left out with a note on stderr; a path that is not a run folder is bad input
    (exit 2). A shell loop over runs ends in one table:
        membrane collect runs/*-indent-* --out cases.csv
    """
    from membrane_cli.commands.collect import collect as collect_rows
    from membrane_cli.commands.collect import to_csv, write
    from membrane_cli.errors import MembraneError

    def note(msg: str) -> None:
        if not quiet:
            print(f"note: {msg}", file=sys.stderr)

    try:
        text = to_csv(collect_rows(run_dirs, note=note))
        if out is None:
            sys.stdout.write(text)
        else:
            write(text, out, run_dirs)
            note(f"{text.count(chr(10)) - 1} case(s) written to {out}")
    except MembraneError as exc:
        _fail(str(exc), exc.exit_code)


# --------------------------------------------------------------------------------------------
# membrane benchmark (a developer's measurement of this machine: CSV and a figure under --out,
# no run folder, no spec -- it is not a result of the model)
# --------------------------------------------------------------------------------------------


@app.command("benchmark")
def benchmark(
    quick: Annotated[bool, _opt("--quick", "CI-sized subset: scenes a and c, two settings per method, one run.")] = False,
    scenes: Annotated[
        Optional[str], _opt("--scenes", "Comma list of a, b, b_shank, c, d [default: all; --quick: a,c].", LIST)
    ] = None,
    repeats: Annotated[Optional[int], _opt("--repeats", "Timed runs per setting [default: 5; --quick: 1].", "N")] = None,
    out: Annotated[
        str, _opt("--out", "Folder for the CSV files and the figure [default: benchmarks/out/work_precision].", "DIR")
    ] = "benchmarks/out/work_precision",
    startup: Annotated[bool, _opt("--startup/--no-startup", "Also time `membrane --help` and `penetration-energy`.")] = True,
    profile: Annotated[bool, _opt("--profile", "Only profile the core's run of scene b (cProfile) and print the hotspots.")] = False,
) -> None:
    """Work-precision study: the collocation core against the thesis's RK4 shooting baseline.

    Median wall time and error per setting (collocation tol 1e-3..1e-10, shooting n_div
    250..20000) on the scenes below; prints the table and the speed-up at matched error.

    \b
    Scenes (volume-controlled unless said; d/(2 r0) of the timed state):
      a        J0 = 15, rho = 0.5, r0 = 1.5, one state at d/(2 r0) = 0.3
      b        the same case, the whole run from first contact to local
               failure (the core only: the baseline has no shank model)
      b_shank  the same case, first contact to shank contact (both methods)
      c        permeable (constant pressure) J0 = 10, rho = 0.1, r0 = 1.5,
               one state at d/(2 r0) = 0.2
      d        J0 = 5, rho = 0.01, r0 = 1.2, one state at d/(2 r0) = 0.04
               (a small indenter: a thin contact layer)
    A single state is timed as one continuation step, a solve from the converged
    state 0.01 before it.
    """
    from membrane_cli.devtools.benchmark import SCENES, profile_core
    from membrane_cli.devtools.benchmark import run as run_benchmark

    names = [s.strip() for s in scenes.split(",")] if scenes else None
    bad = [s for s in names or [] if s not in SCENES]
    if bad:
        _fail(f"'--scenes' must be a comma list of {', '.join(SCENES)}: {scenes!r}")
    if repeats is not None and repeats < 1:
        _fail(f"'--repeats' must be >= 1: {repeats}")
    if profile:
        profile_core(out=out)
    else:
        run_benchmark(quick=quick, scenes=names, repeats=repeats, out=out, startup=startup)


def main() -> None:
    """Console entry point (``membrane``)."""
    import os

    # One BLAS thread unless the user set a thread count OpenBLAS reads (when numpy loads it, which no
    # command has done yet).  The solves' dense algebra is on blocks of a few dozen rows, where
    # OpenBLAS's second thread only spins and synchronises: measured 0.1 s of CPU and of wall
    # time on the main case's --no-figures run; the failure map's parallelism is processes.
    if not any(os.environ.get(v) for v in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"
    from membrane_cli import lazy_submodules, skipped_docs

    # scipy's and matplotlib's imports without the docstrings they write (0.09 s and 0.13 s),
    # and without the numpy submodules scipy's array-API layer executes and no run uses (0.03-0.06 s)
    skipped_docs.install()
    lazy_submodules.install()
    try:
        app()
    finally:
        # At exit the interpreter's last garbage collections walk every object the run made and
        # every module it imported (numpy, scipy, pydantic: a few hundred thousand objects), which
        # cost a run ~0.1-0.2 s of CPU after its work was done.  Frozen objects are skipped by
        # those walks; they are still freed, files closed and atexit handlers run as before.
        import gc

        gc.freeze()


if __name__ == "__main__":  # pragma: no cover
    main()
