"""Physical units: the scalings between the core's nondimensional variables and SI, and the
length and force units the CLI accepts.

The core works with R = 1 and G = 1 (README "Physical units"; docs/formulation.md).  With R
the reference (stress-free) radius and G the membrane modulus (shear modulus times thickness,
N/m):

==============================  ==========================================================
dimensional                     from the core's variables
==============================  ==========================================================
indentation d                   2 r0 R d_bar            (d_bar = d / (2 r0), Fig. 4.1)
force F                         G r0 R F_bar            (F_bar = F / (G r0) with R = 1, 4.13)
pressure (Pa)                   (G / R) p               (p: the core's p R / G)
indenter radius a               rho R
inflated radius A               r0 R                    (so R = A / r0 and rho = a r0 / A)
contact radius on the indenter  R u(phi_c1) = a sin(-tau_c1)   (the cap is a sphere of radius
                                rho, so u = rho sin(-tau) on it; a once on the shank)
contact radius on the support   R u(phi_c2) = a u_c2_over_rho
==============================  ==========================================================

Note that d / (2 A) = d_bar: the scaled indentation depends on the measured inflated radius only,
not on how far the membrane was inflated.  Nothing here imports the core or any plotting code.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from .errors import SpecError

#: metres per unit
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "nm": 1e-9}
#: newtons per unit
FORCE_UNITS: dict[str, float] = {"N": 1.0, "mN": 1e-3, "uN": 1e-6, "nN": 1e-9, "pN": 1e-12}
#: spellings accepted for the same unit (the micro sign and the Greek mu)
_ALIASES = {"\u00b5m": "um", "\u03bcm": "um", "\u00b5N": "uN", "\u03bcN": "uN"}
#: units of the dimensional outputs that have no choice
MODULUS_UNIT = "N/m"
PRESSURE_UNIT = "Pa"


def _unit(name: str, value: Any, table: Mapping[str, float], option: str) -> str:
    if value is None or (isinstance(value, str) and not value.strip()):
        raise SpecError(f"'{option}' is required: one of {', '.join(table)}")
    if not isinstance(value, str):
        raise SpecError(f"'{option}' must be one of {', '.join(table)}: {value!r}")
    key = _ALIASES.get(value.strip(), value.strip())
    if key not in table:
        raise SpecError(f"'{option}' must be one of {', '.join(table)}: {value!r}")
    return key


def length_unit(value: Any, option: str = "length_unit") -> str:
    """The canonical name of a length unit (``m``, ``mm``, ``um``, ``nm``); SpecError if unknown."""
    return _unit("length", value, LENGTH_UNITS, option)


def force_unit(value: Any, option: str = "force_unit") -> str:
    """The canonical name of a force unit (``N``, ``mN``, ``uN``, ``nN``, ``pN``)."""
    return _unit("force", value, FORCE_UNITS, option)


def length_to_si(x, unit: str):
    """Length in ``unit`` -> metres (scalars or numpy arrays)."""
    return x * LENGTH_UNITS[length_unit(unit)]


def length_from_si(x, unit: str):
    """Metres -> length in ``unit``."""
    return x / LENGTH_UNITS[length_unit(unit)]


def force_to_si(x, unit: str):
    """Force in ``unit`` -> newtons."""
    return x * FORCE_UNITS[force_unit(unit)]


def force_from_si(x, unit: str):
    """Newtons -> force in ``unit``."""
    return x / FORCE_UNITS[force_unit(unit)]


@dataclass(frozen=True)
class Scales:
    """The scalings of one case: reference radius ``R`` (m), inflation ``r0`` (r0/R) and,
    optionally, the modulus ``G`` (N/m).  Forces and pressures need G; lengths do not.

    Every ``*_from_bar`` method takes the core's scaled value and returns SI; the ``*_bar``
    methods invert them.  numpy arrays pass through elementwise.
    """

    R: float
    r0: float
    G: float | None = None

    @classmethod
    def from_inflated_radius(cls, A: float, r0: float, G: float | None = None) -> "Scales":
        """Scales from the measured inflated radius A = r0 R (m)."""
        return cls(R=A / r0, r0=r0, G=G)

    @property
    def A(self) -> float:
        """Inflated radius r0 R (m)."""
        return self.r0 * self.R

    def _needs_G(self) -> float:
        if self.G is None:
            raise ValueError("a force or pressure scale needs the modulus G")
        return self.G

    # --- core -> SI ---------------------------------------------------------------------------
    def d_from_bar(self, d_bar):
        """Indentation d = 2 r0 R d_bar (m)."""
        return 2.0 * self.r0 * self.R * d_bar

    def F_from_bar(self, F_bar):
        """Force F = G r0 R F_bar (N)."""
        return self._needs_G() * self.r0 * self.R * F_bar

    def p_from_scaled(self, p):
        """Pressure (Pa) from the core's p R / G."""
        return self._needs_G() / self.R * p

    def length_from_scaled(self, x):
        """A length of the core (R = 1), e.g. rho, u, h: x R (m)."""
        return x * self.R

    # --- SI -> core ---------------------------------------------------------------------------
    def d_bar(self, d):
        return d / (2.0 * self.r0 * self.R)

    def F_bar(self, F):
        return F / (self._needs_G() * self.r0 * self.R)

    def p_scaled(self, p):
        return p * self.R / self._needs_G()

    def length_scaled(self, x):
        return x / self.R


def contact_radius_bar(rho: float, tau_c1: float) -> float:
    """Radius of the contact on the indenter / R: u(phi_c1) = rho sin(-tau_c1) on the cap
    (tau = -angle along the cap from its tip); rho once the membrane is on the shank
    (tau_c1 = -pi/2).  0 for the inflated sphere (tau_c1 = 0)."""
    if tau_c1 is None or not math.isfinite(tau_c1):
        return math.nan
    return rho * math.sin(min(max(0.0, -tau_c1), math.pi / 2.0)) + 0.0  # (+ 0.0: no -0.0)


#: dimensional columns added to a case table, in order, with the unit each is expressed in.
#: The pressure is ``pressure`` (Pa): ``p`` is already a column of the case tables, the core's
#: scaled pressure p R / G.
DIMENSIONAL_COLUMNS = ("d", "F", "pressure", "contact_radius", "support_contact_radius")


def dimensional_units(length: str, force: str) -> dict[str, str]:
    """Unit of each dimensional column."""
    return {"d": length, "F": force, "pressure": PRESSURE_UNIT, "contact_radius": length,
            "support_contact_radius": length}


def dimensional_row(row: Mapping[str, Any], scales: Scales, rho: float, length: str,
                    force: str | None) -> dict[str, float]:
    """The dimensional columns of one table row (from ``d_bar``, ``F_bar``, ``p``, ``tau_c1``,
    ``u_c2_over_rho`` of the core) in the given units.  Without G (``scales.G is None``) or
    without a force unit, F and pressure are NaN (empty in a table)."""

    def get(key):
        v = row.get(key)
        try:
            v = float(v)
        except (TypeError, ValueError):
            return math.nan
        return v

    out = {"d": length_from_si(scales.d_from_bar(get("d_bar")), length)}
    if scales.G is not None and force is not None:
        out["F"] = force_from_si(scales.F_from_bar(get("F_bar")), force)
        out["pressure"] = scales.p_from_scaled(get("p"))
    else:
        out["F"] = out["pressure"] = math.nan
    out["contact_radius"] = length_from_si(
        scales.length_from_scaled(contact_radius_bar(rho, get("tau_c1"))), length)
    out["support_contact_radius"] = length_from_si(
        scales.length_from_scaled(rho * get("u_c2_over_rho")), length)
    return out
