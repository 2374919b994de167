"""Argument checks of the core's array functions (penetration energy, critical inflation).

The CLI validates every input before any work starts (:mod:`membrane_cli.specs`); these checks
guard the library functions called directly, with the same message form: name, rule, value.
"""

from __future__ import annotations

import numpy as np

#: rho above min(J0 - 1, 1) by at most this times J0 (times 1 at the bound 1) is admitted and
#: taken as the bound: J0 - 1 rounds by ~eps J0 (1.9 - 1 < 0.9; 1.0001 - 1 < 1e-4 by 1e-13
#: relative), so rho = 0.9 must pass for J0 = 1.9, and rho = 1e-4 for J0 = 1.0001
RHO_SLACK = 4.0 * np.finfo(float).eps
#: largest J0 and r0/R admitted: far beyond any membrane (a million-fold area, a thousand-fold
#: radius), and far below where the closed forms overflow (J0^2, lam^2 beyond 1.3e154)
J0_MAX, R0_MAX = 1e6, 1e3


def number_text(x) -> str:
    """Shortest text that reads back equal, without a trailing '.0' (0.7, 1, nan)."""
    text = repr(float(x))
    return text[:-2] if text.endswith(".0") else text


def checked_array(name: str, values, *, above: float) -> np.ndarray:
    """``values`` as a float array, every entry finite and > ``above`` (ValueError otherwise)."""
    values = np.asarray(values, dtype=float)
    bad = ~np.isfinite(values)
    if np.any(bad):
        raise ValueError(f"'{name}' must be a finite number: {number_text(values[bad].flat[0])}")
    bad = values <= above
    if np.any(bad):
        raise ValueError(f"'{name}' must be > {number_text(above)}: "
                         f"{number_text(values[bad].flat[0])}")
    return values


def rho_max(J0):
    """Largest admissible indenter radius, min(J0 - 1, 1) (2.232), for J0 > 1.

    float or ndarray, the shape of ``J0``.
    """
    top = np.minimum(checked_array("J0", J0, above=1.0) - 1.0, 1.0)
    return float(top) if top.ndim == 0 else top


def rho_admitted(J0):
    """The largest rho admitted for ``J0``: min(J0 - 1, 1) with the rounding slack :data:`RHO_SLACK`."""
    J0 = np.asarray(J0, dtype=float)
    return np.minimum(J0 - 1.0 + RHO_SLACK * J0, 1.0 + RHO_SLACK)


def in_domain(rho, J0) -> bool:
    """rho <= min(J0 - 1, 1) (2.232), with the rounding slack :data:`RHO_SLACK`."""
    return bool(np.all(np.asarray(rho) <= rho_admitted(J0)))
