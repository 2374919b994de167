"""Validation at the edge: one frozen pydantic model per command, and the values they are made of.

:mod:`~membrane_cli.specs.values`  numbers, lists and ranges, field types, one-line messages,
                                   spec files (TOML, JSON, YAML) and :func:`validate`
:mod:`~membrane_cli.specs.models`  :class:`RunSpec` and the command models, :data:`SPECS`,
                                   case names and hashes, :func:`spec_from_file`

The names below are the package's public surface; import them from ``membrane_cli.specs``.
"""

from membrane_cli.specs.models import (
    SPECS,
    CriticalInflationSpec,
    FailureMapSpec,
    FitSpec,
    IndentSpec,
    PenetrationEnergySpec,
    RunSpec,
    auto_r0,
    case_name,
    dump_spec,
    spec_from_file,
    spec_hash,
)
from membrane_cli.specs.values import (
    fmt,
    g,
    parse_number,
    parse_range,
    parse_values,
    read_spec_file,
    validate,
)

__all__ = [
    "SPECS", "CriticalInflationSpec", "FailureMapSpec", "FitSpec", "IndentSpec", "PenetrationEnergySpec", "RunSpec",
    "auto_r0", "case_name", "dump_spec", "spec_from_file", "spec_hash",
    "fmt", "g", "parse_number", "parse_range", "parse_values", "read_spec_file", "validate",
]
