"""Values at the edge: numbers, lists and ranges, field types, messages, spec files and validation.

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

Numbers for people: :func:`g` in messages (12 digits, as typed), :func:`fmt` in summaries and
progress lines (``"-"`` for a missing or non-finite value).
"""

from __future__ import annotations

import json
import math
import numbers
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Any

from pydantic import BaseModel, BeforeValidator, ValidationError

from membrane_cli.errors import SpecError

#: a range may not expand to more values than this (a typo like 0:1:1e-9 would eat the memory)
MAX_RANGE_VALUES = 1_000_000
#: relative slack for "stop is on the grid"
GRID_RTOL = 1e-9


# --------------------------------------------------------------------------------------------
# numbers as text
# --------------------------------------------------------------------------------------------


def clean(x: float) -> float:
    """Round to 12 significant digits: 0.1 + 2 * 0.1 prints as 0.3, as typed."""
    return float(f"{x:.12g}")


def g(x: float) -> str:
    """A number as a person would write it in a message (12 significant digits)."""
    return f"{x:.12g}"


#: significant digits of every number in a summary, a message of a result or a progress line
DIGITS = 6


def fmt(x: Any, spec: str = f".{DIGITS}g") -> str:
    """A number in a summary or progress line, all alike (6 significant digits); ``"-"`` when it
    is missing or not finite."""
    if x is None:
        return "-"
    if isinstance(x, bool) or not isinstance(x, (int, float)) and not hasattr(x, "__float__"):
        return str(x)
    v = float(x)
    if not math.isfinite(v):
        return "-"
    out = format(v, spec)
    return "0" if out == "-0" else out


# --------------------------------------------------------------------------------------------
# parsing numbers, lists and ranges
# --------------------------------------------------------------------------------------------


def parse_number(value: Any, name: str) -> float:
    """A finite float from a number (Python's, numpy's: any ``numbers.Real``) or numeric text;
    anything else is rejected naming ``name``."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":  # True must not pass as 1.0
        raise ValueError(f"'{name}' must be a number: {value!r}")
    if isinstance(value, numbers.Real):
        x = float(value)
    elif isinstance(value, str):
        text = value.strip()
        try:
            if "_" in text or not text.isascii():
                # Python's float() reads "1_0" as 10, and Arabic-Indic or fullwidth digits
                # ("١٥", "１５") as 15: not numbers as the options and files are written
                raise ValueError
            x = float(text)
        except ValueError:
            raise ValueError(f"'{name}' must be a number: {value!r}") from None
        if x == 0.0 and re.search(r"[1-9]", re.split(r"[eE]", text)[0]):
            # "1e-400" reads as 0.0: said as what was typed, not as "must be > 0: 0"
            raise ValueError(f"'{name}' is too small for a float (below 5e-324): {value!r}")
    else:
        raise ValueError(f"'{name}' must be a number: {value!r}")
    if not math.isfinite(x):
        raise ValueError(f"'{name}' must be a finite number: {value!r}")
    return x + 0.0  # -0 is 0: a table's rho column wrote "-0.0"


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
    values = [clean(start + i * step) for i in range(n + 1)]
    if hits_stop:
        values[-1] = stop
    return values


def parse_values(value: Any, name: str, *, allow_empty: bool = False) -> tuple[float, ...]:
    """A tuple of finite floats from a number, a list, or text with commas and ranges."""
    if isinstance(value, str):
        items: list[Any] = [s.strip() for s in value.split(",")]
        if value.strip() == "":
            items = []
    elif isinstance(value, (list, tuple, range)):
        items = list(value)
    elif hasattr(value, "tolist") and not isinstance(value, numbers.Real):
        # a numpy array or a pandas Series/Index (np.linspace(10, 15, 6), df["J0"]): its values;
        # a 2-D array's rows are rejected as items that are not numbers
        listed = value.tolist()
        items = listed if isinstance(listed, list) else [listed]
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


# --------------------------------------------------------------------------------------------
# field types and rules.  BeforeValidator runs our parser first, so "0.1,0.2", [0.1, "0.2"] and
# 0.1 all work and text or NaN gets a message naming the field.
# --------------------------------------------------------------------------------------------


def values_field(name: str, allow_empty: bool = False):
    """A tuple of floats: one number, a list, or text with commas and ranges."""
    return Annotated[tuple[float, ...], BeforeValidator(lambda v: parse_values(v, name, allow_empty=allow_empty))]


def number_field(name: str):
    """One finite float (a number or numeric text)."""
    return Annotated[float, BeforeValidator(lambda v: parse_number(v, name))]


def optional_number_field(name: str):
    """One finite float, or None."""
    return Annotated[float | None, BeforeValidator(lambda v: None if v is None else parse_number(v, name))]


def int_field(name: str):
    """A whole number (``2``, ``"2"``, ``2.0``), or None."""

    def parse(v):
        if v is None:
            return None
        x = parse_number(v, name)
        if x != int(x):
            raise ValueError(f"'{name}' must be a whole number: {v!r}")
        return int(x)

    return Annotated[int | None, BeforeValidator(parse)]


def _stripped_text(name: str, v, rule: str) -> str:
    """``v`` stripped if it is a non-empty string; otherwise ``'name' must be <rule>: <value>``."""
    if not isinstance(v, str) or not v.strip():
        raise ValueError(f"'{name}' must be {rule}: {v!r}")
    return v.strip()


def _stripped_text_field(name: str, rule: str):
    """A non-empty string, stripped, or None (:func:`_stripped_text`)."""
    return Annotated[str | None, BeforeValidator(lambda v: None if v is None else _stripped_text(name, v, rule))]


#: a scheduler address: [scheme://]host:port (Dask's own parser raised "missing port number"
#: only once the run had started)
_ADDRESS = re.compile(r"^(?:[a-z][a-z0-9+.-]*://)?(?:\[[0-9a-fA-F:.]+\]|[^\s/:\[\]]+):([0-9]{1,5})$")


def _address(name: str):
    def parse(v):
        if v is None:
            return None
        text = _stripped_text(name, v, "a non-empty address such as tcp://host:8786")
        m = _ADDRESS.match(text)
        if m is None or not 0 < int(m.group(1)) < 65536:
            raise ValueError(f"'{name}' must be an address [scheme://]host:port such as tcp://host:8786: {text!r}")
        return text
    return parse


def address_field(name: str):
    """A network address ``[scheme://]host:port`` such as ``tcp://host:8786``, or None."""
    return Annotated[str | None, BeforeValidator(_address(name))]


def text_field(name: str):
    """A non-empty string, or None."""
    return _stripped_text_field(name, "non-empty text")


def check_each(name: str, values, ok, rule: str) -> None:
    """Raise ``'name' must be <rule>: <value>`` for the first value that is not ``ok``."""
    for x in values:
        if not ok(x):
            raise ValueError(f"'{name}' must be {rule}: {g(x)}")


def no_repeats(name: str, values) -> None:
    """Each value of a case list makes a case, so a repeated one is an error; so are two values
    that the case ids (:func:`g`, 12 significant digits) write alike, since their tables and
    figures would share one file name (r0 1.5 and 1.5000000000001 wrote one table)."""
    seen: dict[str, float] = {}
    for x in values:
        key = g(x)
        if key in seen:
            if seen[key] == x:
                raise ValueError(f"'{name}' must not repeat a value (each is a case): {key}")
            raise ValueError(f"'{name}' values must differ in their first 12 significant digits (the "
                             f"case ids write them alike): {seen[key]!r} and {x!r}")
        seen[key] = x


# --------------------------------------------------------------------------------------------
# validation: pydantic's report as one line
# --------------------------------------------------------------------------------------------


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
    out: dict[str, Any] = {}
    spelt: dict[str, str] = {}
    for k, v in data.items():
        key = str(k).replace("-", "_")
        if key in out:
            msg = f"'{key}' is given twice (as '{spelt[key]}' and '{k}')"
            raise SpecError(f"{source}: {msg}" if source else msg)
        out[key], spelt[key] = v, str(k)
    return out


def validate(model: type[BaseModel], data: Mapping[str, Any], *, source: str = "",
             given: Iterable[str] = ()) -> BaseModel:
    """Validate ``data`` into ``model`` or raise :class:`SpecError` with a one-line message.

    Keys may be spelt with hyphens (``energy-formula``) as on the command line, but not both ways.
    ``source`` (a spec file) prefixes the message, unless the value at fault is one of ``given``
    (a flag given on the command line, which overrides the file's): the file is not to blame.
    """
    keys = normalise_keys(data, source=source)
    try:
        spec = model.model_validate(keys)
    except ValidationError as exc:
        errors = exc.errors()
        msg = _describe(errors[0])
        if errors[0].get("type") == "extra_forbidden":
            known = ", ".join(k for k in model.model_fields)
            msg += f" (known keys: {known})"
        if len(errors) > 1:
            msg += f" (and {len(errors) - 1} more problem(s))"
        loc = errors[0].get("loc") or ()
        named = re.match(r"'(\w+)'", msg)
        field = loc[0] if loc else (named.group(1) if named else None)
        if source and field in set(given):
            source = ""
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


def _toml_loads(text: str) -> dict:
    """tomllib (Python >= 3.11), else its backport tomli (declared for Python 3.10)."""
    try:
        import tomllib
    except ImportError:
        import tomli as tomllib
    return tomllib.loads(text)


def read_spec_file(path: str | Path) -> dict[str, Any]:
    """Parse a TOML, JSON or YAML spec file into a dict; malformed files give the parse location."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json", ".yaml", ".yml"):
        raise SpecError(f"spec file must end in .toml, .json, .yaml or .yml: {str(path)!r}")
    try:
        text = path.read_text(encoding="utf-8-sig")  # a byte-order mark (editors on Windows) is no key
    except FileNotFoundError:
        raise SpecError(f"spec file not found: {str(path)!r}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(f"spec file cannot be read: {str(path)!r}: {exc}") from None
    try:
        if suffix == ".toml":
            data = _toml_loads(text)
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
