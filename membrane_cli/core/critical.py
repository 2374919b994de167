r"""Inflated sphere, its pressure, and the critical inflation for immediate failure (Fig. 4.16).

Symbols (thesis numbering; R = 1, G = 1):

==========  =====================================================================
J0          Varga parameter, J0 > 1 (2.111)
b           J0 - 1 (2.226)
r0          inflated radius r0 / R; lam = mu = r0 (section 3.2)
w           strain energy (2.117); the inflated sphere stores E = A w(r0, r0), A = 4 pi R^2
p           inflation pressure p R / G (3.12)
J           areal dilation lam mu = r0^2; local failure at J = J0 (section 2.7)
E_p         penetration energy / (A G), :mod:`membrane_cli.core.penetration`
rho         indenter radius / R; the critical inflation for cavitation is rho -> 0
==========  =====================================================================

Immediate failure at d = 0 (section 4.0.4) happens at the smaller of two inflations:

* local: max J = r0^2 reaches J0, r0_local = sqrt(J0);
* energy: the inflated energy reaches the penetration energy, w(r0, r0) = E_p(J0, rho).

w(r0, r0) rises monotonically from 0 at r0 = 1, so the energy root is unique.  With the printed
penetration energy (E_p -> 1 as rho -> 0) the local mode governs below J0 = 2.1462 and the
energy mode above, as Fig. 4.16 shows (the thesis text says "approximately 2.05").  With the
corrected energy (E_p -> 0 as rho -> 0) any inflation of the uncut sphere already stores more than
E_p: r0_energy = 1 and the energy mode governs at every J0.
"""

from __future__ import annotations

import numpy as np

from .checks import checked_array, number_text
from .penetration import penetration_energy, x_minus_log1p

__all__ = [
    "critical_inflation",
    "critical_inflation_table",
    "crossover_J0",
    "inflated_energy",
    "inflation_pressure",
    "inflation_pressure_table",
    "pressure_maximum",
]

#: brentq tolerances for r0_energy (absolute in r0, relative at the floor brentq allows).
_R0_XTOL = 1e-14
_RTOL = 4.0 * np.finfo(float).eps
#: brentq tolerance for the crossover J0 (well below the 1e-8 asked for).
_J0_XTOL = 1e-12


def _as_J0(J0) -> np.ndarray:
    return checked_array("J0", J0, above=1.0)


def _as_r0(r0) -> np.ndarray:
    return checked_array("r0", r0, above=0.0)


def _out(values, scalar: bool):
    return float(values) if scalar else values


def inflated_energy(J0, r0):
    """E / (A G) of the sphere inflated to lam = mu = r0: w(r0, r0) of (2.117) with G = 1.

    Written as 4 g(r0 - 1) + 2 g(r0^2 - 1) / (J0 - 1) with g(e) = e - log1p(e) >= 0, which equals
    2 (2 r0 + (1 + r0^2 - 2 J0 - J0 ln r0^2) / (J0 - 1)) but keeps full relative accuracy near
    r0 = 1, where E = O((r0 - 1)^2).

    Parameters
    ----------
    J0 : float or array_like, J0 > 1
    r0 : float or array_like, r0 > 0 (broadcast against ``J0``)

    Returns
    -------
    float or ndarray; 0 at r0 = 1, increasing for r0 > 1.
    """
    J0, r0 = _as_J0(J0), _as_r0(r0)
    scalar = J0.ndim == 0 and r0.ndim == 0
    e = r0 - 1.0
    value = 4.0 * x_minus_log1p(e) + 2.0 * x_minus_log1p(e * (r0 + 1.0)) / (J0 - 1.0)
    return _out(value, scalar)


def inflation_pressure(J0, r0):
    """Inflation pressure p R / G (3.12): 4 / r0^2 (1 + (r0 - J0 / r0) / (J0 - 1)).

    Equals ``Varga(J0).inflation_pressure(r0)`` (2 w_lam / r0^2); vectorised over J0 and r0.
    """
    J0, r0 = _as_J0(J0), _as_r0(r0)
    scalar = J0.ndim == 0 and r0.ndim == 0
    value = 4.0 / r0**2 * (1.0 + (r0 - J0 / r0) / (J0 - 1.0))
    return _out(value, scalar)


def pressure_maximum(J0):
    """Limit point of pressure-controlled inflation: ``(r0_at_max, p_max)``.

    dp/dr0 = 0 of (3.12) gives r0^2 + 2 (J0 - 1) r0 - 3 J0 = 0, so
    r0 = -(J0 - 1) + sqrt((J0 - 1)^2 + 3 J0), evaluated as 3 J0 / ((J0 - 1) + sqrt(...)) to
    avoid cancellation at large J0.  The root exceeds 1 for every J0 > 1 (the quadratic is
    -(J0 + 1) < 0 at r0 = 1), and beyond it a pressure-controlled sphere inflates unstably.

    Parameters
    ----------
    J0 : float or array_like, J0 > 1

    Returns
    -------
    (r0_at_max, p_max) : floats, or ndarrays of the shape of ``J0``
    """
    J0 = _as_J0(J0)
    b = J0 - 1.0
    r = 3.0 * J0 / (b + np.sqrt(b * b + 3.0 * J0))
    p = 4.0 / r**2 * (1.0 + (r - J0 / r) / b)
    if J0.ndim == 0:
        return float(r), float(p)
    return r, p


def inflation_pressure_table(J0, r0_values) -> dict[str, np.ndarray]:
    """Pressure, dilation and energy of the inflated sphere along ``r0_values``.

    Returns
    -------
    dict of 1-d arrays, one entry per r0:
        ``J0``         J0 repeated
        ``r0``         r0 / R
        ``p``          p R / G (3.12)
        ``J_over_J0``  r0^2 / J0 (local failure at 1)
        ``E_over_AG``  inflated energy / (A G)
    """
    J0 = float(_as_J0(J0))
    r0 = np.atleast_1d(_as_r0(r0_values)).astype(float).ravel()
    return {
        "J0": np.full_like(r0, J0),
        "r0": r0,
        "p": np.asarray(inflation_pressure(J0, r0)),
        "J_over_J0": r0**2 / J0,
        "E_over_AG": np.asarray(inflated_energy(J0, r0)),
    }


def _brentq(f, xa: float, xb: float, xtol: float, rtol: float, maxiter: int = 100) -> float:
    """Root of f in [xa, xb] by Brent's method: the iterations of scipy's ``brentq``
    (scipy/optimize/Zeros/brentq.c) in Python, for the two scalar roots of this module without
    importing ``scipy.optimize`` (0.3 s of ``membrane critical-inflation``, which needs nothing
    else of scipy)."""
    xpre, xcur = float(xa), float(xb)
    xblk = fblk = spre = scur = 0.0
    fpre, fcur = f(xpre), f(xcur)
    if fpre == 0.0:
        return xpre
    if fcur == 0.0:
        return xcur
    if (fpre < 0.0) == (fcur < 0.0):
        raise ValueError("f(a) and f(b) must have different signs")
    for _ in range(maxiter):
        if fpre != 0.0 and fcur != 0.0 and (fpre < 0.0) != (fcur < 0.0):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2.0
        sbis = (xblk - xcur) / 2.0
        if fcur == 0.0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate (inverse quadratic)
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2.0 * abs(stry) < min(abs(spre), 3.0 * abs(sbis) - delta):
                spre, scur = scur, stry  # good short step
            else:
                spre = scur = sbis  # bisect
        else:
            spre = scur = sbis  # bisect
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0.0 else -delta)
        fcur = f(xcur)
    raise RuntimeError(f"brentq did not converge in {maxiter} iterations")


def _r0_energy(J0: float, E_p: float) -> float:
    """The r0 >= 1 with inflated_energy(J0, r0) = E_p (1.0 when E_p <= 0)."""
    if E_p <= 0.0:
        return 1.0

    def f(r):
        return inflated_energy(J0, r) - E_p

    hi = 2.0
    while f(hi) <= 0.0:  # w grows at least like 4 (r0 - 1 - ln r0): this ends
        hi *= 2.0
    return float(_brentq(f, 1.0, hi, xtol=_R0_XTOL, rtol=_RTOL))


def critical_inflation(J0: float, rho: float = 0.0, formula: str = "corrected") -> dict:
    """Critical inflation for immediate failure at zero indenter displacement (4.0.4, Fig. 4.16).

    Parameters
    ----------
    J0 : float, J0 > 1
    rho : float, 0 <= rho <= min(J0 - 1, 1); 0 (the default) is cavitation, rho -> 0
    formula : penetration energy, ``"corrected"`` (default), ``"thesis"`` or ``"quadrature"``

    Returns
    -------
    dict with keys
        ``J0``, ``rho``, ``formula``
        ``E_p``        penetration energy / (A G) used
        ``r0_local``   sqrt(J0): max J = r0^2 reaches J0
        ``r0_energy``  the r0 > 1 where inflated_energy(J0, r0) = E_p (brentq, ~1e-14).  When
                       E_p = 0 (the corrected formula at rho = 0) every inflation r0 > 1 already
                       stores more energy than the punctured state, and r0_energy = 1.0.
        ``r0_crit``    min(r0_local, r0_energy)
        ``mode``       ``"local"`` if r0_local <= r0_energy (local wins ties), else ``"energy"``
    """
    J0 = float(_as_J0(J0))
    E_p = float(penetration_energy(J0, rho, formula))
    r0_local = float(np.sqrt(J0))
    r0_energy = _r0_energy(J0, E_p)
    local = r0_local <= r0_energy
    return {
        "J0": J0,
        "rho": float(rho),
        "formula": formula,
        "E_p": E_p,
        "r0_local": r0_local,
        "r0_energy": r0_energy,
        "r0_crit": r0_local if local else r0_energy,
        "mode": "local" if local else "energy",
    }


def critical_inflation_table(J0_values, rho: float = 0.0, formula: str = "corrected") -> dict:
    """:func:`critical_inflation` along ``J0_values`` (the curve of Fig. 4.16).

    Returns
    -------
    dict: ``J0``, ``E_p``, ``r0_local``, ``r0_energy``, ``r0_crit`` as 1-d float arrays,
    ``mode`` as a list of str, and ``rho``, ``formula`` as given.
    """
    J0s = np.atleast_1d(_as_J0(J0_values)).astype(float).ravel()
    rows = [critical_inflation(J, rho, formula) for J in J0s]
    table: dict = {key: np.array([row[key] for row in rows], dtype=float)
                   for key in ("J0", "E_p", "r0_local", "r0_energy", "r0_crit")}
    table["mode"] = [row["mode"] for row in rows]
    table["rho"] = float(rho)
    table["formula"] = formula
    return table


def crossover_J0(rho: float = 0.0, formula: str = "thesis",
                 bracket: tuple[float, float] = (1.0 + 1e-9, 1000.0)) -> float | None:
    """The J0 at which the governing mode of the critical inflation changes (r0_local = r0_energy).

    The bracket's lower end is raised to 1 + rho when rho > 0 (the domain 2.232 needs
    J0 >= 1 + rho).  The difference r0_local - r0_energy is sampled on 64 points, log-spaced in
    J0 - 1, and the first sign change is refined with brentq (xtol 1e-12).

    Parameters
    ----------
    rho : float, 0 <= rho <= 1
    formula : as :func:`critical_inflation`; default ``"thesis"`` (the printed energy, Fig. 4.16)
    bracket : (J0_low, J0_high), 1 < J0_low < J0_high

    Returns
    -------
    float, the smallest crossover J0 in the bracket, or None when one mode governs throughout
    (e.g. the corrected formula at rho = 0, where the energy mode governs every J0).
    """
    lo, hi = float(bracket[0]), float(bracket[1])
    if not (1.0 < lo < hi and np.isfinite(hi)):
        raise ValueError(f"'bracket' must satisfy 1 < J0_low < J0_high < inf: {bracket!r}")
    if rho > 0.0:
        # 1 + rho rounded up, so that rho <= J0 - 1 also in floating point
        lo = max(lo, float(np.nextafter(1.0 + rho, np.inf)))
        if lo >= hi:
            raise ValueError(
                f"'bracket' upper end must exceed 1 + rho = {number_text(1.0 + rho)}: {bracket!r}"
            )

    def gap(J0: float) -> float:
        row = critical_inflation(J0, rho, formula)
        return row["r0_local"] - row["r0_energy"]

    grid = 1.0 + np.geomspace(lo - 1.0, hi - 1.0, 64)
    grid[0], grid[-1] = lo, hi
    values = [gap(J) for J in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if fa == 0.0:
            return float(a)
        if fa * fb < 0.0:
            return float(_brentq(gap, a, b, xtol=_J0_XTOL, rtol=_RTOL))
    if values[-1] == 0.0:
        return float(grid[-1])
    return None
