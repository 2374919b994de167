"""The fit's data: a measured force-indentation curve read, validated and put in SI.

Validation at the edge (STYLE 3): every rule here raises :class:`~membrane_cli.errors.SpecError`
with one line naming the quantity, the rule, the value and its row, before any path is solved.
Symbols are those of :mod:`membrane_cli.fitting` (A, a, d, F, G, J0, r0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from membrane_cli import units
from membrane_cli.core.checks import J0_MAX
from membrane_cli.errors import SpecError
from membrane_cli.specs.values import parse_number

#: unknowns per material, in result order
PARAMETERS: dict[str, tuple[str, ...]] = {"varga": ("G", "J0", "r0"), "neo-hookean": ("G", "r0")}


@dataclass(frozen=True)
class FitData:
    """A validated force-indentation curve in SI (m, N) and the units to report it in."""

    d: np.ndarray  # indentation, m, shape (n,), >= 0, strictly increasing
    F: np.ndarray  # force, N, shape (n,)
    a: float  # indenter radius, m
    A: float  # inflated radius r0 R, m
    length_unit: str
    force_unit: str

    @property
    def d_bar(self) -> np.ndarray:
        return self.d / (2.0 * self.A)

    @property
    def fitted(self) -> np.ndarray:
        """Mask of the points that enter the residual (d > 0)."""
        return self.d > 0.0

    def d_out(self, d_si):
        return units.length_from_si(d_si, self.length_unit)

    def F_out(self, F_si):
        return units.force_from_si(F_si, self.force_unit)


def _fmt(x: float) -> str:
    return f"{x:.6g}"


def prepare_data(d: Sequence[float], F: Sequence[float], *, length_unit: str | None,
                 force_unit: str | None, indenter_radius: float | None,
                 inflated_radius: float | None, n_unknowns: int = 3,
                 d_name: str = "d", F_name: str = "F") -> FitData:
    """Validate a curve given in ``length_unit`` / ``force_unit`` and convert it to SI.

    Raises :class:`SpecError` (one line: the quantity, the rule, the value and its row, rows
    counted from 1 as in the data file after its header) for: units missing or unknown, a
    missing, non-positive or non-finite radius, an indenter not smaller than the membrane,
    NaN or inf anywhere, negative or non-increasing indentation, an indentation of the whole
    diameter, a non-positive force where d > 0, forces no modulus in [G_MIN, G_MAX] gives, and
    fewer points (with d > 0) than unknowns.
    """
    lu = units.length_unit(length_unit, "length_unit")
    fu = units.force_unit(force_unit, "force_unit")
    radii = {}
    for name, v in (("indenter_radius", indenter_radius), ("inflated_radius", inflated_radius)):
        if v is None:
            raise SpecError(f"'{name}' is required (in the length unit, {lu})")
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise SpecError(f"'{name}' must be a number: {v!r}") from None
        if not math.isfinite(v) or v <= 0.0:
            raise SpecError(f"'{name}' must be a finite number > 0: {v!r}")
        radii[name] = v
    a, A = radii["indenter_radius"], radii["inflated_radius"]
    if a >= A:
        raise SpecError(f"'indenter_radius' must be < 'inflated_radius' (the indenter must be "
                        f"smaller than the membrane): {_fmt(a)} >= {_fmt(A)} {lu}")
    d = np.asarray(d, dtype=float).ravel()
    F = np.asarray(F, dtype=float).ravel()
    if d.size != F.size:
        raise SpecError(f"'{d_name}' and '{F_name}' must have the same length: {d.size} != {F.size}")
    for name, v in ((d_name, d), (F_name, F)):
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.argmax(bad))
            raise SpecError(f"'{name}' must be a finite number: {float(v[i])!r} in row {i + 1}")
    if d.size and (d < 0).any():
        i = int(np.argmax(d < 0))
        raise SpecError(f"'{d_name}' (indentation) must be >= 0: {_fmt(d[i])} in row {i + 1}")
    if d.size > 1 and (np.diff(d) <= 0).any():
        i = int(np.argmax(np.diff(d) <= 0)) + 1
        raise SpecError(f"'{d_name}' (indentation) must be strictly increasing: {_fmt(d[i])} in "
                        f"row {i + 1} after {_fmt(d[i - 1])}")
    if d.size and d[-1] >= 2.0 * A:
        raise SpecError(f"'{d_name}' (indentation) must be < 2 x inflated_radius = {_fmt(2 * A)} "
                        f"{lu}: {_fmt(d[-1])} in row {d.size}")
    if d.size and d[-1] < D_BAR_MIN * 2.0 * A:
        raise SpecError(f"'{d_name}' (indentation) must reach at least {D_BAR_MIN:g} x 2 x inflated_radius = "
                        f"{_fmt(D_BAR_MIN * 2 * A)} {lu} (below, the model's forces are not resolved): "
                        f"its largest is {_fmt(d[-1])}")
    pos = d > 0
    if (F[pos] <= 0).any():
        i = int(np.flatnonzero(pos & (F <= 0))[0])
        raise SpecError(f"'{F_name}' (force) must be > 0 where the indentation is > 0 (the fit "
                        f"divides by it): {_fmt(F[i])} in row {i + 1}")
    F_si, A_si = units.force_to_si(F, fu), units.length_to_si(A, lu)
    _check_force_scale(F_si[pos], A_si, F_name, fu)
    n = int(pos.sum())
    if n < n_unknowns:
        raise SpecError(f"the data must have at least as many points with {d_name} > 0 as "
                        f"unknowns ({n_unknowns}): {n}")
    return FitData(d=units.length_to_si(d, lu), F=F_si, a=units.length_to_si(a, lu), A=A_si,
                   length_unit=lu, force_unit=fu)


#: the range of the model's force F_bar = F/(G r0 R) over the data's reach, generously: 1e-15
#: is below the force next to first contact on a barely inflated sphere (tension ~ G (r0 - 1)),
#: 1e6 above any state's
F_BAR_RANGE = (1e-15, 1e6)


def _check_force_scale(F_si: np.ndarray, A_si: float, F_name: str, fu: str) -> None:
    """Forces no modulus in [G_MIN, G_MAX] could produce: F = G r0 R F_bar with r0 R the
    inflated radius, so F / (r0 R) is G F_bar.  Data scaled by 1e300 (a unit off by far more
    than any unit) went to the search and ended as "no start point", exit 3."""
    if not F_si.size:
        return
    lo, hi = float(np.min(F_si)) / A_si, float(np.max(F_si)) / A_si
    if hi > G_MAX * F_BAR_RANGE[1] or lo < G_MIN * F_BAR_RANGE[0]:
        value = hi if hi > G_MAX * F_BAR_RANGE[1] else lo
        raise SpecError(f"'{F_name}' (force) over the inflated radius is {value:.3g} N/m, which no "
                        f"modulus G in [{G_MIN:g}, {G_MAX:g}] N/m gives (F = G r0 R F_bar, F_bar in "
                        f"[{F_BAR_RANGE[0]:g}, {F_BAR_RANGE[1]:g}]): check the force unit ({fu}) "
                        "and the length unit")


@dataclass(frozen=True)
class CurveFile:
    """The two columns of a force-indentation file, as read (the data's units)."""

    path: str
    d: np.ndarray
    F: np.ndarray
    columns: tuple[str, ...]


def read_curve(path, d_column: str = "d", F_column: str = "F") -> CurveFile:
    """Read the indentation and force columns of a CSV file (lines starting with ``#`` are
    comments; other columns are ignored).

    Raises :class:`SpecError` with one line for a missing or unreadable file, a missing column
    (naming the columns there are), a row with more cells than the header (decimal commas,
    ``0,5`` for 0.5, split a number so: read as two, it would be the wrong one), an empty or
    NaN cell, and a cell that is not a number as the options' numbers are written (its data
    row, from 1; ``1_0`` and digits other than ASCII's are not: :func:`parse_number`).
    """
    import csv
    from pathlib import Path

    p = Path(path)
    try:
        with open(p, newline="", encoding="utf-8-sig") as fh:
            lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    except FileNotFoundError:
        raise SpecError(f"'data' file not found: {str(p)!r}") from None
    except IsADirectoryError:
        raise SpecError(f"'data' must be a CSV file, not a folder: {str(p)!r}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"'data' file cannot be read: {str(p)!r}: {exc}") from None
    try:
        rows = list(csv.reader(lines))
    except csv.Error as exc:
        raise SpecError(f"'data' file is not valid CSV: {str(p)!r}: {exc}") from None
    if not rows:
        raise SpecError(f"'data' file has no header line: {str(p)!r}")
    header = [h.strip() for h in rows[0]]
    idx = {}
    for opt, name in (("d_column", d_column), ("F_column", F_column)):
        if name not in header:
            raise SpecError(f"'{opt}' must name a column of {p.name} (columns: "
                            f"{', '.join(header)}): {name!r}")
        if header.count(name) > 1:  # which one is meant cannot be known (the first was taken)
            raise SpecError(f"'{opt}' names a column that {p.name} has {header.count(name)} times: {name!r}")
        idx[opt] = header.index(name)
    out = {"d_column": [], "F_column": []}
    for i, row in enumerate(rows[1:], 1):
        if len(row) > len(header):
            raise SpecError(f"row {i} of {p.name} has {len(row)} cells, its header {len(header)} "
                            f"(a decimal comma? write 0.5, not 0,5): {','.join(row)!r}")
        for opt, name in (("d_column", d_column), ("F_column", F_column)):
            j = idx[opt]
            cell = row[j].strip() if j < len(row) else ""
            if cell == "" or cell.lower() in ("nan", "na", "null"):
                raise SpecError(f"'{name}' has no value in row {i} of {p.name}: {cell!r}")
            try:
                out[opt].append(parse_number(cell, name))
            except ValueError:
                raise SpecError(f"'{name}' must be a finite number: {cell!r} in row {i} of {p.name}") from None
    return CurveFile(str(p), np.array(out["d_column"], dtype=float),
                     np.array(out["F_column"], dtype=float), tuple(header))


#: the least the data's largest indentation d / (2 A) may be: the model's paths start at d/(2 r0)
#: 1e-4 and reach down to a hundredth of it; data ending at 1e-7 gave undefined forces at the
#: optimum (an SVD that did not converge), at 1e-6 a fit
D_BAR_MIN = 1e-5


#: the fixed modulus's bounds, N/m: those of `membrane indent --modulus` (specs.UNIT_SCALE_MIN/MAX)
G_MIN, G_MAX = 1e-30, 1e30


def check_fix(fix: Mapping[str, float] | None, material: str, a_over_A: float,
              pressure: str = "volume") -> dict[str, float]:
    """Validate the fixed parameters (names of :data:`PARAMETERS`, values in the domain).

    With the data's ``a_over_A`` (indenter over inflated radius, > 0) the fixed values must also
    leave a case the model can solve: rho = a r0 / A <= min(J0 - 1, 1) (2.232) for some r0 > 1,
    r0^2 < J0 (else the inflated sphere has already failed), and under constant pressure r0
    below the inflation-pressure maximum.  (Fixed outside it, the search's bounds were empty:
    J0 = 1.1 ended in a math domain error, J0 2 with r0 1.5 in an SVD of a degenerate fit.)
    """
    names = PARAMETERS[material]
    out: dict[str, float] = {}
    for k, v in dict(fix or {}).items():
        if k not in names:
            raise SpecError(f"'fix' names a parameter of the {material} fit ({', '.join(names)}): {k!r}")
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise SpecError(f"'fix' {k} must be a number: {v!r}") from None
        if not math.isfinite(v):
            raise SpecError(f"'fix' {k} must be a finite number: {v!r}")
        if k == "G" and v <= 0:
            raise SpecError(f"'fix' G must be > 0 (N/m): {_fmt(v)}")
        if k == "G" and not G_MIN <= v <= G_MAX:
            # beyond any membrane: G 1e40 searched past a minute for forces it cannot meet
            raise SpecError(f"'fix' G must be in [{G_MIN:g}, {G_MAX:g}] (N/m): {_fmt(v)}")
        if k in ("J0", "r0") and v <= 1:
            raise SpecError(f"'fix' {k} must be > 1: {_fmt(v)}")
        if k == "J0" and v > J0_MAX:
            raise SpecError(f"'fix' J0 must be <= {J0_MAX:g}: {_fmt(v)}")
        if k == "r0" and a_over_A * v > 1:
            raise SpecError(f"'fix' r0 must be <= inflated_radius / indenter_radius = "
                            f"{_fmt(1 / a_over_A)} (rho = a r0 / A <= 1): {_fmt(v)}")
        out[k] = v
    if len(out) >= len(names):
        raise SpecError(f"'fix' must leave at least one parameter free: {', '.join(out)}")
    if a_over_A > 0:
        _check_fixed_case(out, material, a_over_A, pressure)
    return out


def _check_fixed_case(fix: Mapping[str, float], material: str, a_over_A: float, pressure: str) -> None:
    """The domain rules of :func:`check_fix` that combine fixed values with the data's a / A."""
    J0, r0 = fix.get("J0"), fix.get("r0")
    if J0 is not None:
        if J0 - 1.0 <= a_over_A:
            raise SpecError(f"'fix' J0 must be > 1 + indenter_radius / inflated_radius = {_fmt(1.0 + a_over_A)} "
                            f"(rho = a r0 / A <= J0 - 1 for some r0 > 1): {_fmt(J0)}")
        if r0 is not None and r0 * r0 >= J0:
            raise SpecError(f"'fix' r0 must be < sqrt(J0) = {_fmt(math.sqrt(J0))} (at r0^2 = J0 the "
                            f"inflated sphere has failed): {_fmt(r0)}")
        if r0 is not None and a_over_A * r0 > J0 - 1.0:
            raise SpecError(f"'fix' r0 must be <= (J0 - 1) x inflated_radius / indenter_radius = "
                            f"{_fmt((J0 - 1.0) / a_over_A)} (rho = a r0 / A <= J0 - 1): {_fmt(r0)}")
    if pressure == "constant" and r0 is not None and (J0 is not None or material != "varga"):
        if material == "varga":
            from membrane_cli.core.critical import pressure_maximum

            top, what = float(pressure_maximum(J0)[0]), f"J0 = {_fmt(J0)}"
        else:
            top, what = 7.0 ** (1.0 / 6.0), "the neo-Hookean membrane"
        if r0 >= top:
            raise SpecError(f"'fix' r0 must be < the inflation-pressure maximum r0 = {_fmt(top)} of {what} "
                            f"under constant pressure (beyond it the sphere inflates unstably): {_fmt(r0)}")


def load_fit_data(spec) -> tuple[CurveFile, FitData]:
    """The data file of a fit spec read and validated: ``(CurveFile, FitData)`` (data units, SI).

    ``spec`` is a :class:`~membrane_cli.specs.FitSpec`, or anything with its fields ``data``,
    ``d_column``, ``F_column``, ``length_unit``, ``force_unit``, ``indenter_radius``,
    ``inflated_radius``, ``material`` and ``fix`` (the spec's own validator passes itself, so
    bad data is rejected before a run folder exists).  At least one point with d > 0 per
    parameter the fit leaves free.
    """
    curve = read_curve(spec.data, spec.d_column, spec.F_column)
    n_free = len(PARAMETERS[spec.material]) - len(spec.fix)
    data = prepare_data(curve.d, curve.F, length_unit=spec.length_unit,
                        force_unit=spec.force_unit, indenter_radius=spec.indenter_radius,
                        inflated_radius=spec.inflated_radius, n_unknowns=max(n_free, 1),
                        d_name=spec.d_column, F_name=spec.F_column)
    return curve, data
