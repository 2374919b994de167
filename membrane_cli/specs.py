"""Run specifications: one frozen pydantic model per command, validated once, at the edge.

Every command's options are one model (:class:`IndentSpec`, :class:`PenetrationEnergySpec`,
:class:`CriticalInflationSpec`); the CLI flags, a spec file (``membrane run``, ``--spec``) and the
Python API (:mod:`membrane_cli.api`) all go through the same model, so a value is checked by one
rule whichever way it arrives.  The core trusts what passes.

Symbols (thesis numbering): ``J0`` the Varga parameter (2.111), ``rho`` = rho/R the indenter
radius, ``r0`` = r0/R the inflation (3.2), ``d_bar`` = d/(2 r0) the indenter displacement
(Fig. 4.1), E_p the penetration energy (2.212, domain 2.232: rho/R <= min(J0 - 1, 1)).

Lists and ranges
----------------
Wherever a list of numbers goes, ``"0.1,0.2,0.5"`` and ``"start:stop:step"`` (inclusive of
``stop``) are accepted, and may be mixed: ``"0.01,0.1:0.5:0.1"``.  A range includes ``stop`` when
``(stop - start) / step`` is within 1e-9 (relative) of an integer, so ``0:1:0.1`` has 11 values
although ``1 / 0.1`` is not exactly 10 in binary; values are rounded to 12 significant digits so
they print as typed.  A zero or negative step, or ``stop < start``, is rejected.

Messages
--------
Rejections are one line naming the parameter, the rule and the value, e.g.
``'rho' must be <= min(J0 - 1, 1) = 0.5 for J0 = 1.5: 0.7``; :func:`validate` turns pydantic's
error report into a :class:`~membrane_cli.errors.SpecError` with that line.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, StrictBool, ValidationError, model_validator

from membrane_cli.errors import SpecError

#: a range may not expand to more values than this (a typo like 0:1:1e-9 would eat the memory)
MAX_RANGE_VALUES = 1_000_000
#: relative slack for "stop is on the grid"
GRID_RTOL = 1e-9
#: rho above min(J0 - 1, 1) by at most this (rounding of J0 - 1, e.g. 1.9 - 1 < 0.9) is admitted;
#: the same 4 eps the core's penetration energy clips
DOMAIN_RTOL = 4.0 * 2.220446049250313e-16


# --------------------------------------------------------------------------------------------
# parsing numbers, lists and ranges
# --------------------------------------------------------------------------------------------


def _clean(x: float) -> float:
    """Round to 12 significant digits: 0.1 + 2 * 0.1 prints as 0.3, as typed."""
    return float(f"{x:.12g}")


def parse_number(value: Any, name: str) -> float:
    """A finite float from a number or numeric text; anything else is rejected naming ``name``."""
    if isinstance(value, bool):  # bool is an int subclass: True must not pass as 1.0
        raise ValueError(f"'{name}' must be a number: {value!r}")
    if isinstance(value, (int, float)):
        x = float(value)
    elif isinstance(value, str):
        text = value.strip()
        try:
            x = float(text)
        except ValueError:
            raise ValueError(f"'{name}' must be a number: {value!r}") from None
    else:
        raise ValueError(f"'{name}' must be a number: {value!r}")
    if not math.isfinite(x):
        raise ValueError(f"'{name}' must be a finite number: {value!r}")
    return x


def parse_range(text: str, name: str) -> list[float]:
    """Expand ``"start:stop:step"`` inclusive of ``stop`` (see the module docstring)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"'{name}' range must be start:stop:step: {text!r}")
    start, stop, step = (parse_number(p, name) for p in parts)
    if step <= 0:
        raise ValueError(f"'{name}' range step must be > 0: {text!r}")
    if stop < start:
        raise ValueError(f"'{name}' range must have stop >= start: {text!r}")
    n_float = (stop - start) / step
    if not n_float < MAX_RANGE_VALUES:  # also inf: 0:1e308:1e-308 would overflow round()
        raise ValueError(f"'{name}' range must have at most {MAX_RANGE_VALUES} values: {text!r}")
    n = round(n_float)
    if abs(n_float - n) > GRID_RTOL * max(1.0, abs(n_float)):
        n = math.floor(n_float)  # stop is not on the grid: the last value is below it
        hits_stop = False
    else:
        hits_stop = True
    if n + 1 > MAX_RANGE_VALUES:
        raise ValueError(f"'{name}' range must have at most {MAX_RANGE_VALUES} values: {text!r}")
    values = [_clean(start + i * step) for i in range(n + 1)]
    if hits_stop:
        values[-1] = stop
    return values


def parse_values(value: Any, name: str, *, allow_empty: bool = False) -> tuple[float, ...]:
    """A tuple of finite floats from a number, a list, or text with commas and ranges."""
    if isinstance(value, str):
        items: list[Any] = [s.strip() for s in value.split(",")]
        if value.strip() == "":
            items = []
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        items = [value]
    out: list[float] = []
    for item in items:
        if isinstance(item, str) and ":" in item:
            out.extend(parse_range(item.strip(), name))
        elif isinstance(item, str) and item == "":
            raise ValueError(f"'{name}' has an empty item: {value!r}")
        else:
            out.append(parse_number(item, name))
    if not out and not allow_empty:
        raise ValueError(f"'{name}' must not be empty: {value!r}")
    return tuple(out)


def _g(x: float) -> str:
    """A number as a person would write it in a message."""
    return f"{x:.12g}"


def rho_max(J0: float) -> float:
    """Domain 2.232 of the penetration energy: rho/R <= min(J0 - 1, 1)."""
    return min(J0 - 1.0, 1.0)


def _in_domain(rho: float, J0: float) -> bool:
    """rho within 2.232, with rounding-level slack so rho = 0.9 is admitted for J0 = 1.9."""
    return rho <= rho_max(J0) * (1.0 + DOMAIN_RTOL)


# Field types.  BeforeValidator runs our parser first, so "0.1,0.2", [0.1, "0.2"] and 0.1 all work
# and text or NaN gets a message naming the field (the name is filled in by _named below).
def _values_field(name: str, allow_empty: bool = False):
    return Annotated[tuple[float, ...], BeforeValidator(lambda v: parse_values(v, name, allow_empty=allow_empty))]


def _number_field(name: str):
    return Annotated[float, BeforeValidator(lambda v: parse_number(v, name))]


def _optional_number_field(name: str):
    return Annotated[float | None, BeforeValidator(lambda v: None if v is None else parse_number(v, name))]


def _check_each(name: str, values, ok, rule: str) -> None:
    for x in values:
        if not ok(x):
            raise ValueError(f"'{name}' must be {rule}: {_g(x)}")


def _no_repeats(name: str, values) -> None:
    seen = set()
    for x in values:
        if x in seen:
            raise ValueError(f"'{name}' must not repeat a value (each is a case): {_g(x)}")
        seen.add(x)


# --------------------------------------------------------------------------------------------
# models
# --------------------------------------------------------------------------------------------


class RunSpec(BaseModel):
    """Options every command shares: where the run folder goes and which figures it gets."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: CLI command name, also the ``command`` key of a spec file
    command: str
    out: str = "runs"
    figures: StrictBool = True
    format: Literal["png", "pdf", "svg"] = "png"

    #: the command's one-line description (CLI help, README)
    title: ClassVar[str] = ""

    def notes(self) -> list[str]:
        """Warnings about admissible but questionable input (printed, stored in the manifest)."""
        return []

    def case_id(self) -> str:
        """Short id of the run's cases for the run-folder name."""
        return "run"


class IndentSpec(RunSpec):
    """``membrane indent``: continuation from first contact to the first terminal stop."""

    title: ClassVar[str] = "Indent the inflated membrane from first contact to failure."

    command: Literal["indent"] = "indent"
    J0: _values_field("J0") = (15.0,)
    rho: _values_field("rho") = (0.5,)
    r0: _values_field("r0") = (1.5,)
    pressure: Literal["volume", "constant"] = "volume"
    material: Literal["varga", "neo-hookean"] = "varga"
    until: _optional_number_field("until") = None
    stop_on_energy: StrictBool = False
    stop_at_shank: StrictBool = False
    energy_formula: Literal["corrected", "thesis"] = "corrected"
    profiles_at: _values_field("profiles_at", allow_empty=True) = ()
    tol: _number_field("tol") = 1e-6
    method: Literal["collocation", "shooting"] = "collocation"

    @model_validator(mode="after")
    def _rules(self):
        _check_each("J0", self.J0, lambda x: x > 1.0, "> 1")
        _check_each("rho", self.rho, lambda x: x > 0.0, "> 0")
        _check_each("r0", self.r0, lambda x: x > 1.0, "> 1 (an uninflated membrane is slack)")
        for name in ("J0", "rho", "r0"):
            _no_repeats(name, getattr(self, name))
        if self.until is not None and not 0.0 < self.until < 1.0:
            raise ValueError(f"'until' must be in (0, 1) (it is d/(2 r0)): {_g(self.until)}")
        _check_each("profiles_at", self.profiles_at, lambda x: 0.0 < x < 1.0, "in (0, 1) (it is d/(2 r0))")
        if not 0.0 < self.tol <= 0.1:
            raise ValueError(f"'tol' must be in (0, 0.1]: {_g(self.tol)}")
        if self.material == "varga":
            # the Varga energy always needs E_p (energy failure, E/E_p columns): domain 2.232
            for J0, rho in itertools.product(self.J0, self.rho):
                if not _in_domain(rho, J0):
                    raise ValueError(
                        f"'rho' must be <= min(J0 - 1, 1) = {_g(rho_max(J0))} for J0 = {_g(J0)}: {_g(rho)}"
                    )
        return self

    def notes(self) -> list[str]:
        out = []
        if self.until is not None:
            late = [d for d in self.profiles_at if d > self.until]
            if late:
                out.append(
                    f"'profiles_at' values beyond 'until' = {_g(self.until)} will not be reached: "
                    + ", ".join(_g(d) for d in late)
                )
        if self.material != "varga" and self.J0 != (15.0,):
            out.append(f"'J0' is not used by the {self.material} material")
        if self.material == "varga":
            out += self._inflation_notes()
        return out

    def _inflation_notes(self) -> list[str]:
        """r0 already at local failure, or (constant pressure) at or past the pressure maximum."""
        from membrane_cli.core.critical import pressure_maximum  # the one formula (3.12)

        out = []
        for J0 in self.J0:
            failed = [r for r in self.r0 if r * r >= J0]
            if failed:
                out.append(f"'r0' >= sqrt(J0) = {math.sqrt(J0):.6g} for J0 = {_g(J0)}: "
                           + ", ".join(_g(r) for r in failed)
                           + " (the inflated sphere already meets local failure: the case stops at d = 0)")
            if self.pressure == "constant":
                r_max = pressure_maximum(J0)[0]
                past = [r for r in self.r0 if r >= r_max * (1 - 1e-9) and r * r < J0]
                if past:
                    out.append(f"'r0' at or beyond the inflation-pressure maximum r0 = {r_max:.6g} for J0 = {_g(J0)}: "
                               + ", ".join(_g(r) for r in past)
                               + " (under constant pressure the inflated sphere is unstable there; first contact "
                               "may not converge)")
        return out

    def cases(self) -> list[tuple[float, float, float]]:
        """Every combination (J0, rho, r0), J0 slowest; one J0 only for materials without it."""
        J0s = self.J0 if self.material == "varga" else self.J0[:1]
        return list(itertools.product(J0s, self.rho, self.r0))

    def case_id(self) -> str:
        cases = self.cases()
        if len(cases) == 1:
            return case_name(*cases[0], material=self.material)
        return f"{len(cases)}cases-{spec_hash(self)}"


class PenetrationEnergySpec(RunSpec):
    """``membrane penetration-energy``: E_p/(A G) against rho/R and J0 (section 2.6, Fig. 2.8)."""

    title: ClassVar[str] = "Tabulate the penetration energy E_p/(A G) (thesis 2.6, Fig. 2.8)."

    command: Literal["penetration-energy"] = "penetration-energy"
    # Fig. 2.8's caption does not list its J0; 2, 5, 10, 15 is the thesis's J0 set (4.9, 4.16, 4.18).
    J0: _values_field("J0") = (2.0, 5.0, 10.0, 15.0)
    # rho = 0 is the limit rho -> 0 (2.233); each J0 keeps the part of the range in its domain 2.232
    rho: _values_field("rho") = tuple(parse_range("0:1:0.01", "rho"))
    formula: Literal["corrected", "thesis", "quadrature"] = "corrected"

    @model_validator(mode="after")
    def _rules(self):
        _check_each("J0", self.J0, lambda x: x > 1.0, "> 1")
        _check_each("rho", self.rho, lambda x: x >= 0.0, ">= 0 (0 is the limit rho -> 0)")
        _no_repeats("J0", self.J0)
        _no_repeats("rho", self.rho)
        _check_rho_domain(self.J0, self.rho)
        return self

    def pairs(self) -> list[tuple[float, float]]:
        """(J0, rho) pairs inside the domain 2.232, J0 slowest."""
        return [(J0, rho) for J0, rho in itertools.product(self.J0, self.rho) if _in_domain(rho, J0)]

    def notes(self) -> list[str]:
        return _clipped_note(self.J0, self.rho)

    def case_id(self) -> str:
        return f"{self.formula}-{spec_hash(self)}"


class CriticalInflationSpec(RunSpec):
    """``membrane critical-inflation``: the inflation at which failure is immediate (4.0.4)."""

    title: ClassVar[str] = "Critical inflation for immediate failure against J0 (thesis 4.0.4, Fig. 4.16)."

    command: Literal["critical-inflation"] = "critical-inflation"
    J0: _values_field("J0") = tuple(parse_range("1.1:20:0.01", "J0"))
    #: rho = 0 is the limit rho -> 0 of section 4.0.4
    rho: _values_field("rho") = (0.0,)
    formula: Literal["corrected", "thesis"] = "corrected"
    #: r0 values of the inflation-pressure table; None: a grid 1:3:0.01 and no warnings
    r0: _values_field("r0") | None = None
    #: J0 values of the inflation-pressure table (the thesis's J0 set, 4.18)
    pressure_J0: _values_field("pressure_J0") = (2.0, 5.0, 10.0, 15.0)

    DEFAULT_R0_GRID: ClassVar[str] = "1:3:0.01"

    @model_validator(mode="after")
    def _rules(self):
        _check_each("J0", self.J0, lambda x: x > 1.0, "> 1")
        _check_each("pressure_J0", self.pressure_J0, lambda x: x > 1.0, "> 1")
        _check_each("rho", self.rho, lambda x: x >= 0.0, ">= 0 (0 is the limit rho -> 0)")
        if self.r0 is not None:
            _check_each("r0", self.r0, lambda x: x >= 1.0, ">= 1")
        for name in ("J0", "rho", "pressure_J0"):
            _no_repeats(name, getattr(self, name))
        _check_rho_domain(self.J0, self.rho)
        return self

    def pairs(self) -> list[tuple[float, float]]:
        return [(J0, rho) for J0, rho in itertools.product(self.J0, self.rho) if _in_domain(rho, J0)]

    def r0_grid(self) -> tuple[float, ...]:
        return self.r0 if self.r0 is not None else tuple(parse_range(self.DEFAULT_R0_GRID, "r0"))

    def notes(self) -> list[str]:
        return _clipped_note(self.J0, self.rho)

    def case_id(self) -> str:
        return f"{self.formula}-{spec_hash(self)}"


def _check_rho_domain(J0s, rhos) -> None:
    """Each rho must lie in the domain 2.232 of at least one J0; other pairs are skipped."""
    widest = max(rho_max(J0) for J0 in J0s)
    for rho in rhos:
        if not _in_domain(rho, max(J0s)):
            raise ValueError(
                f"'rho' must be <= min(J0 - 1, 1) = {_g(widest)} for J0 = {_g(max(J0s))}: {_g(rho)}"
            )


def _clipped_note(J0s, rhos) -> list[str]:
    out = []
    for J0 in J0s:
        n = sum(1 for rho in rhos if not _in_domain(rho, J0))
        if n:
            out.append(f"J0 = {_g(J0)}: {n} rho value(s) above min(J0 - 1, 1) = {_g(rho_max(J0))} skipped")
    if len(out) > 5:  # a long J0 grid would print a wall; the count says enough
        out = out[:3] + [f"... and {len(out) - 3} more J0 values with skipped rho"]
    return out


#: command name -> spec model; ``membrane run`` dispatches through this (failure-map adds itself)
SPECS: dict[str, type[RunSpec]] = {
    "indent": IndentSpec,
    "penetration-energy": PenetrationEnergySpec,
    "critical-inflation": CriticalInflationSpec,
}


def register(model: type[RunSpec]) -> type[RunSpec]:
    """Make a new command's spec known to ``membrane run`` and ``membrane reproduce``."""
    SPECS[model.model_fields["command"].default] = model
    return model


# --------------------------------------------------------------------------------------------
# names, hashes, messages
# --------------------------------------------------------------------------------------------


def case_name(J0: float | None, rho: float, r0: float, material: str = "varga") -> str:
    """File-name-safe case id, e.g. ``J15_rho0.5_r1.5`` (``nh_rho0.5_r1.5`` for neo-Hookean)."""
    head = f"J{_g(J0)}" if material == "varga" else "nh"
    return f"{head}_rho{_g(rho)}_r{_g(r0)}"


def spec_hash(spec: BaseModel) -> str:
    """8 hex digits identifying a spec's physics (output options excluded)."""
    import hashlib

    data = spec.model_dump(mode="json", exclude={"out", "figures", "format"})
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:8]


def _describe(err: dict) -> str:
    """One pydantic error as 'name', rule, value."""
    loc = ".".join(str(p) for p in err.get("loc", ()))
    kind = err.get("type", "")
    value = err.get("input")
    if kind == "value_error":  # our own rules: the message already names the field
        return str(err["msg"]).removeprefix("Value error, ")
    if kind == "extra_forbidden":
        return f"unknown key '{loc}'"
    if kind == "missing":
        return f"'{loc}' is required"
    if kind == "literal_error":
        expected = err.get("ctx", {}).get("expected", "")
        return f"'{loc}' must be one of {expected}: {value!r}"
    if kind.startswith("bool"):
        return f"'{loc}' must be true or false: {value!r}"
    if kind.startswith("string"):
        return f"'{loc}' must be text: {value!r}"
    return f"'{loc}' {err.get('msg', 'is invalid').lower()}: {value!r}"


def normalise_keys(data: Mapping[str, Any], *, source: str = "") -> dict[str, Any]:
    """Keys with hyphens as underscores; a key given both ways (``energy-formula`` and
    ``energy_formula``) is rejected rather than one value silently winning."""
    clean: dict[str, Any] = {}
    spelt: dict[str, str] = {}
    for k, v in data.items():
        key = str(k).replace("-", "_")
        if key in clean:
            msg = f"'{key}' is given twice (as '{spelt[key]}' and '{k}')"
            raise SpecError(f"{source}: {msg}" if source else msg)
        clean[key], spelt[key] = v, str(k)
    return clean


def validate(model: type[RunSpec], data: Mapping[str, Any], *, source: str = "") -> RunSpec:
    """Validate ``data`` into ``model`` or raise :class:`SpecError` with a one-line message.

    Keys may be spelt with hyphens (``energy-formula``) as on the command line, but not both ways.
    """
    clean = normalise_keys(data, source=source)
    try:
        spec = model.model_validate(clean)
    except ValidationError as exc:
        errors = exc.errors()
        msg = _describe(errors[0])
        if errors[0].get("type") == "extra_forbidden":
            known = ", ".join(k for k in model.model_fields)
            msg += f" (known keys: {known})"
        if len(errors) > 1:
            msg += f" (and {len(errors) - 1} more problem(s))"
        raise SpecError(f"{source}: {msg}" if source else msg) from None
    return spec


# --------------------------------------------------------------------------------------------
# spec files
# --------------------------------------------------------------------------------------------


def _no_duplicate_pairs(pairs):
    """JSON objects without repeated keys (json.loads would silently keep the last one)."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {k!r}")
        out[k] = v
    return out


def _yaml_load(text: str):
    """yaml.safe_load, but a repeated key is an error (TOML's rule) instead of the last one winning."""
    import yaml

    class Loader(yaml.SafeLoader):
        pass

    def mapping(loader, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = loader.construct_object(key_node, deep=deep)
            try:
                repeated = key in seen
            except TypeError:  # an unhashable key: construct_mapping reports it with its place
                continue
            if repeated:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping", node.start_mark, f"found duplicate key {key!r}",
                    key_node.start_mark)
            seen.add(key)
        return loader.construct_mapping(node, deep=deep)

    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, mapping)
    return yaml.load(text, Loader=Loader)  # noqa: S506 - a SafeLoader subclass


def read_spec_file(path: str | Path) -> dict[str, Any]:
    """Parse a TOML, JSON or YAML spec file into a dict; malformed files give the parse location."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json", ".yaml", ".yml"):
        raise SpecError(f"spec file must end in .toml, .json, .yaml or .yml: {str(path)!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(f"spec file not found: {str(path)!r}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"spec file cannot be read: {str(path)!r}: {exc}") from None
    try:
        if suffix == ".toml":
            import tomllib

            data = tomllib.loads(text)
        elif suffix == ".json":
            data = json.loads(text, object_pairs_hook=_no_duplicate_pairs)
        else:
            data = _yaml_load(text)
    except Exception as exc:  # each parser has its own error type; all carry a location
        kind = {".toml": "TOML", ".json": "JSON"}.get(suffix, "YAML")
        detail = " ".join(str(exc).split())  # YAML messages span lines; keep one
        raise SpecError(f"{path}: malformed {kind}: {detail}") from None
    if not isinstance(data, dict):
        raise SpecError(f"{path}: a spec file must hold a table of keys, not {type(data).__name__}")
    return data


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
    data = {**data, **normalise_keys(dict(overrides)), "command": command}
    return validate(SPECS[command], data, source=str(path))


def dump_spec(spec: RunSpec) -> dict[str, Any]:
    """The spec as plain JSON data (tuples as lists), the content of ``spec.json``."""
    return spec.model_dump(mode="json")
