"""Run specifications: one frozen pydantic model per command, validated once, at the edge.

Every command's options are one model (:class:`IndentSpec`, :class:`PenetrationEnergySpec`,
:class:`CriticalInflationSpec`, :class:`FailureMapSpec`); the CLI flags, a spec file
(``membrane run``, ``--spec``) and the Python API (:mod:`membrane_cli.api`) all go through the
same model, so a value is checked by one rule whichever way it arrives.  The core trusts what
passes.

Symbols (thesis numbering): ``J0`` the Varga parameter (2.111), ``rho`` = rho/R the indenter
radius, ``r0`` = r0/R the inflation (3.2), ``d_bar`` = d/(2 r0) the indenter displacement
(Fig. 4.1), E_p the penetration energy (2.212, domain 2.232: rho/R <= min(J0 - 1, 1), the rule of
:func:`membrane_cli.core.penetration.in_domain`).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping
import os
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, StrictBool, model_validator

from membrane_cli.core.checks import J0_MAX, R0_MAX
from membrane_cli.core.penetration import in_domain, rho_max
from membrane_cli.errors import SpecError
from membrane_cli.specs.values import (
    address_field,
    check_each,
    g,
    int_field,
    no_repeats,
    normalise_keys,
    number_field,
    optional_number_field,
    parse_number,
    parse_range,
    read_spec_file,
    text_field,
    validate,
    values_field,
)


class RunSpec(BaseModel):
    """Options every command shares: where the run folder goes and which figures it gets."""

    # defer_build: a command builds the validator of its own model on first use, not all seven
    # at import (0.03 s of every run's start-up)
    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

    #: CLI command name, also the ``command`` key of a spec file
    command: str
    out: str = "runs"
    figures: StrictBool = True
    format: Literal["png", "pdf", "svg"] = "png"
    #: a one-panel figure's (width, height) in inches (panels of shape figures scale with it)
    figure_size: values_field("figure_size") | None = None
    #: base font size of every figure, points
    font_size: optional_number_field("font_size") = None
    #: a matplotlib style file (``.mplstyle``) or style name, applied before the two above
    style: text_field("style") = None

    #: how the results are shown, not what they are: left out of the run's hash
    OUTPUT: ClassVar[frozenset] = frozenset({"out", "figures", "format", "figure_size", "font_size", "style"})

    @model_validator(mode="after")
    def _output_rules(self):
        if not self.out.strip():  # Path("") is ".": the run folder landed in the working directory
            raise ValueError(f"'out' must name a directory (default: runs): {self.out!r}")
        if self.figure_size is not None:
            if len(self.figure_size) != 2:
                raise ValueError(f"'figure_size' must be two numbers, width,height in inches: "
                                 f"{','.join(g(x) for x in self.figure_size)}")
            check_each("figure_size", self.figure_size, lambda x: 0.5 <= x <= 50.0, "in [0.5, 50] inches")
        if self.font_size is not None and not 1.0 <= self.font_size <= 72.0:
            raise ValueError(f"'font_size' must be in [1, 72] points: {g(self.font_size)}")
        if self.style is not None:
            _check_style(self.style)
        return self

    def figure_options(self) -> dict[str, Any]:
        """The figure options for :func:`membrane_cli.figures.style.context`."""
        return {"figure_size": self.figure_size, "font_size": self.font_size, "style": self.style}

    def notes(self) -> list[str]:
        """Warnings about admissible but questionable input (printed, stored in the manifest)."""
        return []

    def case_id(self) -> str:
        """Short id of the run's cases for the run-folder name."""
        return "run"


def _check_style(style: str) -> None:
    """A style file that exists, or the name of one of matplotlib's styles."""
    if style.endswith(".mplstyle") or "/" in style or "\\" in style:
        if not Path(style).is_file():
            raise ValueError(f"'style' must be a matplotlib style file that exists: {style!r}")
        return
    import matplotlib.style

    if style not in matplotlib.style.available:
        raise ValueError(f"'style' must be a .mplstyle file or one of matplotlib's styles "
                         f"({', '.join(sorted(matplotlib.style.available)[:6])}, ...): {style!r}")


#: the upper bounds of J0 and r0 as the messages state them (core.checks.J0_MAX, R0_MAX)
_J0_RULE = f"<= {J0_MAX:.0e} (a million-fold area: beyond any membrane)".replace("e+0", "e")
#: bounds of radius, inflated_radius and modulus (each in its unit): every scaled column
#: (F = G r0 R F_bar in pN, p = G/R p_bar, energies G R^2) stays finite within them
UNIT_SCALE_MIN, UNIT_SCALE_MAX = 1e-30, 1e30
_R0_RULE = f"<= {R0_MAX:.0e} (a thousand-fold radius: beyond any membrane)".replace("e+0", "e")


#: the tightest collocation tolerance taken: solve_bvp's own floor is 100 eps (2.2e-14), and
#: --tol 1e-300 spent 16 s refining to the node cap; the stress matrix's tightest is 1e-8
TOL_MIN = 1e-10
#: the smallest --until: --until 1e-12 asked for a first state there, which failed after 40 s
UNTIL_MIN = 1e-6


def _check_tol_floor(tol: float) -> None:
    if tol < TOL_MIN:
        raise ValueError(f"'tol' must be >= {TOL_MIN:g} (double precision resolves collocation "
                         f"residuals to about 1e-14 of the states): {g(tol)}")


def _check_rho_in_domain(J0s, rhos) -> None:
    """Every (J0, rho) pair in the domain 2.232 (the indentation commands need E_p for each)."""
    for J0, rho in itertools.product(J0s, rhos):
        if not in_domain(rho, J0):
            raise ValueError(f"'rho' must be <= min(J0 - 1, 1) = {g(rho_max(J0))} for J0 = {g(J0)}: {g(rho)}")


# --------------------------------------------------------------------------------------------
# membrane indent
# --------------------------------------------------------------------------------------------


def _unit_or_none(kind: str):
    def parse(v):
        if v is None:
            return None
        from membrane_cli import units

        return units.length_unit(v, "length_unit") if kind == "length" else units.force_unit(v, "force_unit")

    return parse


class IndentSpec(RunSpec):
    """``membrane indent``: continuation from first contact to the first terminal stop."""

    command: Literal["indent"] = "indent"
    J0: values_field("J0") = (15.0,)
    rho: values_field("rho") = (0.5,)
    r0: values_field("r0") = (1.5,)
    pressure: Literal["volume", "constant"] = "volume"
    material: Literal["varga", "neo-hookean"] = "varga"
    #: the neo-Hookean run's end: the pole stretch lam(0) at which it stops (``stretch_limit``)
    stretch_limit: number_field("stretch_limit") = 100.0
    until: optional_number_field("until") = None
    stop_on_energy: StrictBool = False
    stop_at_shank: StrictBool = False
    #: at wrinkling onset: go on with a tension-field (hoop-wrinkled) zone, or stop there
    wrinkling: Literal["relax", "stop"] = "relax"
    energy_formula: Literal["corrected", "thesis"] = "corrected"
    profiles_at: values_field("profiles_at", allow_empty=True) = ()
    tol: number_field("tol") = 1e-6
    #: tolerance of the table's rows between events (every event row and requested displacement
    #: is solved at ``tol``); None: :data:`PATH_TOL`, or ``tol`` if that is looser
    path_tol: optional_number_field("path_tol") = None
    method: Literal["collocation", "shooting"] = "collocation"
    #: physical units (README "Physical units"): the reference radius R, or the inflated radius
    #: r0 R (then R = inflated_radius / r0 per case), in ``length_unit``; the modulus G in N/m.
    #: They only add dimensional columns to the tables (output options: not in the API, not in
    #: the run's hash)
    radius: optional_number_field("radius") = None
    inflated_radius: optional_number_field("inflated_radius") = None
    modulus: optional_number_field("modulus") = None
    length_unit: Annotated[str | None, BeforeValidator(_unit_or_none("length"))] = None
    force_unit: Annotated[str | None, BeforeValidator(_unit_or_none("force"))] = None

    #: options of the collocation core that the thesis's shooting baseline does not take (its
    #: Newton tolerance is its own; it has no shank model and always ends at shank contact; it
    #: does not detect wrinkling): with method "shooting" they must stay at their defaults rather
    #: than be silently dropped
    COLLOCATION_ONLY: ClassVar[tuple[str, ...]] = ("tol", "path_tol", "stop_at_shank", "wrinkling")
    #: output options: the figures' and the dimensional columns' (they change no number)
    OUTPUT: ClassVar[frozenset] = RunSpec.OUTPUT | {"radius", "inflated_radius", "modulus", "length_unit",
                                                    "force_unit"}
    #: default tolerance of the path rows: their outputs are then within 2e-5 of their range
    #: over the run of tight values in the main case, 100 times below what a figure shows,
    #: at a third of the cost of rows at 1e-6 (1e-2: within 5e-3, visible)
    PATH_TOL: ClassVar[float] = 1e-3

    @property
    def path_tol_used(self) -> float:
        """The path tolerance the run uses (``path_tol``, or its default)."""
        return self.path_tol if self.path_tol is not None else max(self.tol, self.PATH_TOL)

    @model_validator(mode="after")
    def _rules(self):
        check_each("J0", self.J0, lambda x: x > 1.0, "> 1")
        check_each("J0", self.J0, lambda x: x <= J0_MAX, _J0_RULE)
        check_each("rho", self.rho, lambda x: x > 0.0, "> 0")
        check_each("r0", self.r0, lambda x: x > 1.0, "> 1 (an uninflated membrane is slack)")
        check_each("r0", self.r0, lambda x: x <= R0_MAX, _R0_RULE)
        for name in ("J0", "rho", "r0"):
            no_repeats(name, getattr(self, name))
        if self.until is not None and not 0.0 < self.until < 1.0:
            raise ValueError(f"'until' must be in (0, 1) (it is d/(2 r0)): {g(self.until)}")
        check_each("profiles_at", self.profiles_at, lambda x: 0.0 < x < 1.0, "in (0, 1) (it is d/(2 r0))")
        if not 0.0 < self.tol <= 0.1:
            raise ValueError(f"'tol' must be in (0, 0.1]: {g(self.tol)}")
        _check_tol_floor(self.tol)
        if self.until is not None and self.until < UNTIL_MIN:
            raise ValueError(f"'until' must be >= {UNTIL_MIN:g} (the path's first state lies at d/(2 r0) "
                             f"1e-4 or, where that fails, a hundredth of it): {g(self.until)}")
        if self.path_tol is not None and not self.tol <= self.path_tol <= 0.1:
            raise ValueError(f"'path_tol' must be in [tol, 0.1] = [{g(self.tol)}, 0.1]: {g(self.path_tol)}")
        if self.method == "shooting":
            for name in self.COLLOCATION_ONLY:
                default = type(self).model_fields[name].default
                if getattr(self, name) != default:
                    raise ValueError(f"'{name}' must stay at its default {default!r} with method 'shooting' (the "
                                     f"thesis's baseline does not take --{name.replace('_', '-')}): "
                                     f"{getattr(self, name)!r}")
        if self.material == "varga":  # the Varga energy always needs E_p (energy failure, E/E_p columns)
            _check_rho_in_domain(self.J0, self.rho)
        elif not self.stretch_limit > max(self.r0):
            raise ValueError(f"'stretch_limit' must be > r0 (the inflated sphere's stretch lam(0) = r0, "
                             f"here up to {g(max(self.r0))}): {g(self.stretch_limit)}")
        self._check_units()
        return self

    def _check_units(self) -> None:
        """Dimensional columns: one of radius / inflated_radius with its length unit; the
        modulus (forces and pressures) needs a radius and a force unit."""
        if self.radius is not None and self.inflated_radius is not None:
            raise ValueError(f"'radius' and 'inflated_radius' are exclusive (R, or r0 R with R = "
                             f"inflated_radius / r0): {g(self.radius)}, {g(self.inflated_radius)}")
        for name in ("radius", "inflated_radius", "modulus"):
            v = getattr(self, name)
            if v is not None and v <= 0.0:
                raise ValueError(f"'{name}' must be > 0: {g(v)}")
            if v is not None and not UNIT_SCALE_MIN <= v <= UNIT_SCALE_MAX:
                # beyond any membrane, and the scaled columns overflowed: --modulus 1e308 wrote
                # F = inf with exit 0
                raise ValueError(f"'{name}' must be in [{UNIT_SCALE_MIN:g}, {UNIT_SCALE_MAX:g}] "
                                 f"(in its unit): {g(v)}")
        scaled = self.radius is not None or self.inflated_radius is not None
        if scaled and self.length_unit is None:
            name = "radius" if self.radius is not None else "inflated_radius"
            raise ValueError(f"'length_unit' is required with '{name}': one of m, mm, um, nm")
        if self.modulus is not None and not scaled:
            raise ValueError(f"'modulus' needs 'radius' or 'inflated_radius' (F = G r0 R F_bar): "
                             f"{g(self.modulus)}")
        if self.modulus is not None and self.force_unit is None:
            raise ValueError("'force_unit' is required with 'modulus': one of N, mN, uN, nN, pN")

    def dimensional(self) -> bool:
        """Whether the case tables get dimensional columns."""
        return self.radius is not None or self.inflated_radius is not None

    def notes(self) -> list[str]:
        out = []
        if self.until is not None:
            late = [d for d in self.profiles_at if d > self.until]
            if late:
                out.append(f"'profiles_at' values beyond 'until' = {g(self.until)} will not be reached: "
                           + ", ".join(g(d) for d in late))
        if self.material != "varga" and self.J0 != (15.0,):
            out.append(f"'J0' is not used by the {self.material} material")
        if self.material != "varga" and self.stop_on_energy:
            out.append(f"'stop_on_energy' is not used by the {self.material} material (it has no "
                       "penetration energy E_p, so no energy failure)")
        if self.material == "varga" and self.stretch_limit != type(self).model_fields["stretch_limit"].default:
            out.append("'stretch_limit' is not used by the varga material (it fails locally where "
                       "J reaches J0)")
        if self.material == "varga":
            out += self._inflation_notes()
        if self.length_unit is not None and not self.dimensional():
            out.append("'length_unit' is not used without 'radius' or 'inflated_radius'")
        if self.force_unit is not None and self.modulus is None:
            out.append("'force_unit' is not used without 'modulus'")
        return out

    def _inflation_notes(self) -> list[str]:
        """r0 already at local failure, or (constant pressure) at or past the pressure maximum."""
        from membrane_cli.core.critical import pressure_maximum  # the one formula (3.12)

        out = []
        for J0 in self.J0:
            failed = [r for r in self.r0 if r * r >= J0]
            if failed:
                out.append(f"'r0' >= sqrt(J0) = {math.sqrt(J0):.6g} for J0 = {g(J0)}: "
                           + ", ".join(g(r) for r in failed)
                           + " (the inflated sphere already meets local failure: the case stops at d = 0)")
            if self.pressure == "constant":
                r_max = pressure_maximum(J0)[0]
                past = [r for r in self.r0 if r >= r_max * (1 - 1e-9) and r * r < J0]
                if past:
                    out.append(f"'r0' at or beyond the inflation-pressure maximum r0 = {r_max:.6g} for J0 = {g(J0)}: "
                               + ", ".join(g(r) for r in past)
                               + " (under constant pressure the inflated sphere is unstable there; first contact "
                               "may not converge)")
        return out

    def cases(self) -> list[tuple[float, float, float]]:
        """Every combination (J0, rho, r0), J0 slowest; one J0 only for materials without it."""
        J0s = self.J0 if self.material == "varga" else self.J0[:1]
        return list(itertools.product(J0s, self.rho, self.r0))

    def case_id(self) -> str:
        """``J15_rho0.5_r1.5`` (one case) or ``4cases-<hash>``, with ``-constant`` under constant
        pressure, so the folder name says which problem it holds."""
        cases = self.cases()
        head = case_name(*cases[0], material=self.material) if len(cases) == 1 else f"{len(cases)}cases"
        tail = "-constant" if self.pressure == "constant" else ""
        # (the units only add columns: left out of the hash, they are in OUTPUT)
        return f"{head}{tail}" if len(cases) == 1 else f"{head}{tail}-{spec_hash(self, exclude=self.OUTPUT)}"


# --------------------------------------------------------------------------------------------
# membrane penetration-energy, membrane critical-inflation (closed forms)
# --------------------------------------------------------------------------------------------


class _ClosedFormSpec(RunSpec):
    """What the two closed-form commands share: each rho must fit at least one J0's domain 2.232;
    the (J0, rho) pairs outside it are skipped with a note."""

    def pairs(self) -> list[tuple[float, float]]:
        """(J0, rho) pairs inside the domain 2.232, J0 slowest."""
        return [(J0, rho) for J0, rho in itertools.product(self.J0, self.rho) if in_domain(rho, J0)]

    def _check_rho_domain(self) -> None:
        if "rho" not in self.model_fields_set:
            return  # the default grid: each J0 keeps its part of it (notes), whatever the J0
        widest = max(self.J0)
        for rho in self.rho:
            if not in_domain(rho, widest):
                raise ValueError(f"'rho' must be <= min(J0 - 1, 1) = {g(rho_max(widest))} for J0 = {g(widest)}: "
                                 f"{g(rho)}")

    def notes(self) -> list[str]:
        out = []
        for J0 in self.J0:
            n = sum(1 for rho in self.rho if not in_domain(rho, J0))
            if n:
                out.append(f"J0 = {g(J0)}: {n} rho value(s) above min(J0 - 1, 1) = {g(rho_max(J0))} skipped")
        if len(out) > 5:  # a long J0 grid would print a wall; the count says enough
            out = out[:3] + [f"... and {len(out) - 3} more J0 values with skipped rho"]
        return out

    def case_id(self) -> str:
        return f"{self.formula}-{spec_hash(self)}"


class PenetrationEnergySpec(_ClosedFormSpec):
    """``membrane penetration-energy``: E_p/(A G) against rho/R and J0 (section 2.6, Fig. 2.8)."""

    command: Literal["penetration-energy"] = "penetration-energy"
    # Fig. 2.8's caption does not list its J0; 2, 5, 10, 15 is the thesis's J0 set (4.9, 4.16, 4.18).
    J0: values_field("J0") = (2.0, 5.0, 10.0, 15.0)
    # rho = 0 is the limit rho -> 0 (2.233); each J0 keeps the part of the range in its domain 2.232
    rho: values_field("rho") = tuple(parse_range("0:1:0.01", "rho"))
    formula: Literal["corrected", "thesis", "quadrature"] = "corrected"

    @model_validator(mode="after")
    def _rules(self):
        check_each("J0", self.J0, lambda x: x > 1.0, "> 1")
        check_each("J0", self.J0, lambda x: x <= J0_MAX, _J0_RULE)
        check_each("rho", self.rho, lambda x: x >= 0.0, ">= 0 (0 is the limit rho -> 0)")
        no_repeats("J0", self.J0)
        no_repeats("rho", self.rho)
        self._check_rho_domain()
        return self


class CriticalInflationSpec(_ClosedFormSpec):
    """``membrane critical-inflation``: the inflation at which failure is immediate (4.0.4)."""

    command: Literal["critical-inflation"] = "critical-inflation"
    J0: values_field("J0") = tuple(parse_range("1.1:20:0.01", "J0"))
    #: rho = 0 is the limit rho -> 0 of section 4.0.4
    rho: values_field("rho") = (0.0,)
    formula: Literal["corrected", "thesis"] = "corrected"
    #: r0 values of the inflation-pressure table; None: a grid 1:3:0.01 and no warnings
    r0: values_field("r0") | None = None
    #: J0 values of the inflation-pressure table (the thesis's J0 set, 4.18)
    pressure_J0: values_field("pressure_J0") = (2.0, 5.0, 10.0, 15.0)

    DEFAULT_R0_GRID: ClassVar[str] = "1:3:0.01"

    @model_validator(mode="after")
    def _rules(self):
        check_each("J0", self.J0, lambda x: x > 1.0, "> 1")
        check_each("J0", self.J0, lambda x: x <= J0_MAX, _J0_RULE)
        check_each("pressure_J0", self.pressure_J0, lambda x: x > 1.0, "> 1")
        check_each("pressure_J0", self.pressure_J0, lambda x: x <= J0_MAX, _J0_RULE)
        check_each("rho", self.rho, lambda x: x >= 0.0, ">= 0 (0 is the limit rho -> 0)")
        if self.r0 is not None:
            check_each("r0", self.r0, lambda x: x >= 1.0, ">= 1")
            check_each("r0", self.r0, lambda x: x <= R0_MAX, _R0_RULE)
        for name in ("J0", "rho", "pressure_J0"):
            no_repeats(name, getattr(self, name))
        self._check_rho_domain()
        return self

    def r0_grid(self) -> tuple[float, ...]:
        return self.r0 if self.r0 is not None else tuple(parse_range(self.DEFAULT_R0_GRID, "r0"))


# --------------------------------------------------------------------------------------------
# membrane failure-map
# --------------------------------------------------------------------------------------------


def critical_r0(J0: float, rho: float, formula: str = "thesis") -> float:
    """The critical inflation under ``formula`` (core/critical.py): where the map's curves reach d = 0."""
    from membrane_cli.core.critical import critical_inflation

    return float(critical_inflation(J0, rho, formula=formula)["r0_crit"])


#: the fewest r0 values of a default grid below the critical inflation (the step is refined to get them)
MIN_GRID_POINTS = 4


def auto_r0(J0: float, rho: float, step: float, formula: str = "thesis") -> tuple[float, ...]:
    """The failure map's default r0 grid: 1 + step, 1 + 2 step, ... strictly below the critical
    inflation under ``formula`` (:func:`critical_r0`), beyond which failure is at d = 0.

    Under the corrected E_p the critical inflation of a small indenter is close to 1 (1.0031 for
    J0 = 5, rho = 0.01): where ``step`` leaves fewer than :data:`MIN_GRID_POINTS` values below it,
    the step is refined (to two significant digits) so that every curve is drawn.
    """
    r_crit = critical_r0(J0, rho, formula)

    def grid(h: float) -> tuple[float, ...]:
        out = []
        k = 1
        while True:
            r0 = float(f"{1.0 + k * h:.12g}")
            if r0 >= r_crit * (1.0 - 1e-12):
                return tuple(out)
            out.append(r0)
            k += 1

    out = grid(step)
    if len(out) < MIN_GRID_POINTS and r_crit > 1.0:
        out = grid(float(f"{(r_crit - 1.0) / (MIN_GRID_POINTS + 1):.2g}"))
    return out


class FailureMapSpec(RunSpec):
    """``membrane failure-map``: failure displacement and mode against inflation (4.0.5)."""

    command: Literal["failure-map"] = "failure-map"
    J0: values_field("J0") = (5.0,)
    rho: values_field("rho") = (0.01, 0.1, 0.2, 0.5, 1.0)
    #: None: per (J0, rho), :func:`auto_r0` under ``energy_formula``
    r0: values_field("r0") | None = None
    r0_step: number_field("r0_step") = 0.05
    energy_formula: Literal["corrected", "thesis"] = "corrected"
    #: measured (README, "membrane failure-map"): with tol 1e-6 the located failure displacements
    #: are within 1e-8 of a tol = path_tol = 1e-8 reference for path_tol 1e-2, 1e-3 and 1e-4; on
    #: the thesis's whole grid path_tol 1e-2 was the fastest and the only one with no spurious stop
    tol: number_field("tol") = 1e-6
    path_tol: number_field("path_tol") = 1e-2
    #: execution only (results do not depend on them): None = every core; 1 = in this process
    workers: int_field("workers") = None
    scheduler: address_field("scheduler") = None
    keep_tables: StrictBool = False
    #: at wrinkling onset: go on with a tension-field zone (to the failure), or stop there
    wrinkling: Literal["relax", "stop"] = "relax"
    #: event curves continued in r0 per (J0, rho), certified, with the path method as fallback;
    #: or every case by the path method.  Same rows (within 1e-6 on the thesis grid but one fold,
    #: where the path's own d_max is 1.3e-6 below the vertex: README); part of the hash
    #: because the solve counts and times in the table differ.  ``keep_tables`` with no method
    #: given is the path method (:meth:`_keep_tables_walks_paths`)
    method: Literal["curve", "path"] = "curve"

    #: fields that choose how the map is computed or shown, not what it is (left out of the run's hash)
    EXECUTION: ClassVar[frozenset] = RunSpec.OUTPUT | {"workers", "scheduler"}

    @model_validator(mode="before")
    @classmethod
    def _keep_tables_walks_paths(cls, data):
        # each case's path table is a path's rows: asked for with no method given, every case is
        # indented by the path method (the curve method, the default, has no path for most)
        if isinstance(data, dict) and data.get("keep_tables") is True and data.get("method") is None:
            data = {**data, "method": "path"}
        return data

    @model_validator(mode="after")
    def _rules(self):
        check_each("J0", self.J0, lambda x: x > 1.0, "> 1")
        check_each("J0", self.J0, lambda x: x <= J0_MAX, _J0_RULE)
        check_each("rho", self.rho, lambda x: x > 0.0, "> 0")
        if self.r0 is not None:
            check_each("r0", self.r0, lambda x: x > 1.0, "> 1 (an uninflated membrane is slack)")
            check_each("r0", self.r0, lambda x: x <= R0_MAX, _R0_RULE)
        for name in ("J0", "rho") + (("r0",) if self.r0 is not None else ()):
            no_repeats(name, getattr(self, name))
        _check_rho_in_domain(self.J0, self.rho)
        if not 0.0 < self.r0_step <= 1.0:
            raise ValueError(f"'r0_step' must be in (0, 1]: {g(self.r0_step)}")
        if not 0.0 < self.tol <= 0.1:
            raise ValueError(f"'tol' must be in (0, 0.1]: {g(self.tol)}")
        _check_tol_floor(self.tol)
        if not self.tol <= self.path_tol <= 0.1:
            raise ValueError(f"'path_tol' must be in [tol, 0.1] = [{g(self.tol)}, 0.1]: {g(self.path_tol)}")
        self._check_execution()
        if self.keep_tables and self.method == "curve":
            raise ValueError("'keep_tables' needs 'method' = 'path' (a case decided by event curves has no "
                             "path table): give --method path")
        if self.r0 is None:
            for J0, rho in itertools.product(self.J0, self.rho):
                if not auto_r0(J0, rho, self.r0_step, self.energy_formula):
                    raise ValueError(
                        f"'r0' default grid must not be empty: for J0 = {g(J0)}, rho = {g(rho)} the critical "
                        f"inflation {g(critical_r0(J0, rho, self.energy_formula))} is not above 1 "
                        f"(give --r0)")
        return self

    def _check_execution(self) -> None:
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"'workers' must be >= 1: {self.workers}")
        if self.scheduler is not None:
            import importlib.util

            if importlib.util.find_spec("distributed") is None:
                raise ValueError(f"'scheduler' needs Dask distributed (pip install 'membrane[cluster]'): "
                                 f"{self.scheduler!r}")
            from membrane_cli.parallel import unreachable

            why = unreachable(self.scheduler)
            if why:
                raise ValueError(f"'scheduler' must be a reachable Dask scheduler: {self.scheduler!r}: {why}")

    def notes(self) -> list[str]:
        out = []
        if self.scheduler is not None and self.workers is not None:
            out.append(f"'workers' = {self.workers} is not used: the cases go to the scheduler {self.scheduler}")
        elif self.workers is not None:
            from membrane_cli.parallel import default_workers

            if self.workers > default_workers():
                out.append(f"'workers' = {self.workers} is more than the {default_workers()} cores this "
                           f"process may run on: the pool has {default_workers()} processes")
        if self.r0 is not None and self.r0_step != 0.05:
            out.append("'r0_step' is not used: 'r0' is given")
        return out

    def cases(self) -> list[tuple[float, float, float]]:
        """Every case (J0, rho, r0), sorted; the r0 grid of the default is per (J0, rho)."""
        out = []
        for J0, rho in itertools.product(sorted(self.J0), sorted(self.rho)):
            r0s = self.r0 if self.r0 is not None else auto_r0(J0, rho, self.r0_step, self.energy_formula)
            out.extend((J0, rho, r0) for r0 in sorted(r0s))
        return out

    def case_id(self) -> str:
        J0 = f"J{g(self.J0[0])}-" if len(self.J0) == 1 else ""
        return f"{J0}{len(self.cases())}cases-{spec_hash(self, exclude=self.EXECUTION)}"


# --------------------------------------------------------------------------------------------
# membrane fit
# --------------------------------------------------------------------------------------------


def _parse_fix(value: Any) -> dict[str, float]:
    """``--fix``: ``{"J0": 15}``, ``"J0=15"``, ``"J0=15,r0=1.2"`` or a list of such strings."""
    if value is None:
        return {}
    if isinstance(value, Mapping):
        items = list(value.items())
    else:
        texts = [value] if isinstance(value, str) else list(value)
        items = []
        for text in texts:
            if not isinstance(text, str):
                raise ValueError(f"'fix' must be NAME=VALUE (e.g. J0=15): {text!r}")
            for part in text.split(","):
                name, eq, val = part.partition("=")
                if not eq or not name.strip() or not val.strip():
                    raise ValueError(f"'fix' must be NAME=VALUE (e.g. J0=15): {part.strip()!r}")
                items.append((name.strip(), val.strip()))
    out: dict[str, float] = {}
    for name, val in items:
        name = str(name)
        if name in out:
            raise ValueError(f"'fix' must not name a parameter twice: {name!r}")
        out[name] = parse_number(val, f"fix {name}")
    return out


def _absolute_path(value: Any) -> Any:
    """A data file's path (text or a ``pathlib.Path``) made absolute, so ``membrane reproduce``
    finds it from anywhere."""
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if isinstance(value, str) and value.strip():
        return str(Path(value).expanduser().resolve())
    return value


class FitSpec(RunSpec):
    """``membrane fit``: G, J0 and r0 from a measured force-indentation curve (issue 15).

    The data file is read and checked here (:func:`membrane_cli.fitting.load_fit_data`), so bad
    data is rejected with one line before a run folder exists or anything is solved.
    """

    command: Literal["fit"] = "fit"
    data: Annotated[str, BeforeValidator(_absolute_path)]
    d_column: str = "d"
    F_column: str = "F"
    length_unit: Annotated[str | None, BeforeValidator(_unit_or_none("length"))] = None
    force_unit: Annotated[str | None, BeforeValidator(_unit_or_none("force"))] = None
    indenter_radius: optional_number_field("indenter_radius") = None
    inflated_radius: optional_number_field("inflated_radius") = None
    pressure: Literal["volume", "constant"] = "volume"
    material: Literal["varga", "neo-hookean"] = "varga"
    fix: Annotated[dict[str, float], BeforeValidator(_parse_fix)] = {}
    #: measured (membrane_cli/fitting/model.py): the model's force at tol 1e-4 is within 2.4e-5 of
    #: exact states, far below any measured noise; a path costs 0.5 s there
    tol: number_field("tol") = 1e-4

    @model_validator(mode="after")
    def _rules(self):
        from membrane_cli import fitting

        if not 0.0 < self.tol <= 1e-2:
            raise ValueError(f"'tol' must be in (0, 0.01]: {g(self.tol)}")
        _check_tol_floor(self.tol)
        for name, choices in (("length_unit", "m, mm, um, nm"), ("force_unit", "N, mN, uN, nN, pN")):
            if getattr(self, name) is None:
                raise ValueError(f"'{name}' is required: one of {choices}")
        if self.d_column == self.F_column:
            # one column as both: the fit ran 49 s and ended in a solver failure
            raise ValueError(f"'d_column' and 'F_column' must be two columns: both {self.d_column!r}")
        fitting.check_fix(self.fix, self.material, 0.0)  # names and values; r0's bound below
        _, data = fitting.load_fit_data(self)
        fitting.check_fix(self.fix, self.material, data.a / data.A, self.pressure)
        return self

    def case_id(self) -> str:
        stem = "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in Path(self.data).stem)
        return stem[:40] or "data"


#: command name -> spec model; ``membrane run`` and ``membrane reproduce`` dispatch through this
SPECS: dict[str, type[RunSpec]] = {
    model.model_fields["command"].default: model
    for model in (IndentSpec, PenetrationEnergySpec, CriticalInflationSpec, FailureMapSpec, FitSpec)
}


# --------------------------------------------------------------------------------------------
# names, hashes, spec files
# --------------------------------------------------------------------------------------------


def case_name(J0: float | None, rho: float, r0: float, material: str = "varga") -> str:
    """File-name-safe case id, e.g. ``J15_rho0.5_r1.5`` (``nh_rho0.5_r1.5`` for neo-Hookean)."""
    head = f"J{g(J0)}" if material == "varga" else "nh"
    return f"{head}_rho{g(rho)}_r{g(r0)}"


def spec_hash(spec: BaseModel, exclude=RunSpec.OUTPUT) -> str:
    """8 hex digits identifying a spec's physics (output options, or ``exclude``, left out)."""
    data = spec.model_dump(mode="json", exclude=set(exclude))
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:8]


def spec_from_file(path: str | Path, command: str | None = None, overrides: Mapping[str, Any] = ()) -> RunSpec:
    """The spec in a file, with ``overrides`` (flags given on the command line) taking precedence.

    ``command`` is the command the file is used with (``--spec``); ``None`` for ``membrane run``,
    where the file's ``command`` key picks it.
    """
    data = normalise_keys(read_spec_file(path), source=str(path))
    file_command = data.get("command")
    if command is None:
        if file_command is None:
            raise SpecError(f"{path}: 'command' is required (one of {', '.join(SPECS)})")
        command = file_command
    elif file_command is not None and file_command != command:
        raise SpecError(f"{path}: 'command' is {file_command!r} but the file is used with {command!r}")
    if not isinstance(command, str) or command not in SPECS:  # a list or table is unhashable
        raise SpecError(f"{path}: 'command' must be one of {', '.join(SPECS)}: {command!r}")
    if command == "fit" and isinstance(data.get("data"), str) and not Path(data["data"]).expanduser().is_absolute():
        # the data file named in a spec file is found next to it, wherever the command runs
        # (a --data flag, in the overrides, stays relative to the working directory)
        data["data"] = str(Path(path).resolve().parent / Path(data["data"]).expanduser())
    given = normalise_keys(dict(overrides))
    data = {**data, **given, "command": command}
    return validate(SPECS[command], data, source=str(path), given=given)


def dump_spec(spec: RunSpec) -> dict[str, Any]:
    """The spec as plain JSON data (tuples as lists), the content of ``spec.json``."""
    return spec.model_dump(mode="json")
