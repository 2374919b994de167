r"""Penetration energy E_p / (A G) of the punctured Varga membrane (thesis section 2.6).

Symbols (thesis numbering; R = 1, G = 1, so ``rho`` is rho/R):

==========  =====================================================================
J0          Varga parameter, J0 > 1 (2.111)
b           J0 - 1 (2.226)
k           J0 / (J0 - 1), the factor in front of the logarithms (2.209)
rho         indenter radius over R (2.199); domain 0 < rho <= min(J0 - 1, 1) (2.232)
phi_bar     arcsin(rho), the end of the contact with the shank (2.198)
mu          hoop stretch on the shank, mu = rho / sin(phi) (2.211)
w_hat       uniaxial energy on the shank, w_hat(mu) / 2G =
            mu - 1 - k (ln mu - ln(b + mu) + ln J0) (2.209)
t           sqrt(1 - rho^2) (2.224)
s           sqrt(b^2 - rho^2) (2.225)
Q1, Q2, Q3  the three integrals (2.214)-(2.216); the closed forms (2.228)-(2.230) are
            rho^2 times them
A           4 pi R^2, the reference area (2.231)
E_p         stored energy of the punctured state (2.200), (2.210), (2.212), (2.227)
==========  =====================================================================

Three evaluations, selected by ``formula``:

``"corrected"`` (default)
    The value of the integral (2.212) in closed form.  It tends to 0 as rho -> 0.
``"thesis"``
    The printed closed form (2.227)-(2.230), evaluated as printed (with arctan(rho/t) written
    as arcsin(rho), equal on the domain and finite at t = 0).  It tends to 1 as rho -> 0 (2.233).
``"quadrature"``
    Adaptive quadrature of the phi-integral (2.210), an independent check of both.

The correction
--------------
Integration by parts (2.217) uses v = sqrt(mu^2 - rho^2) / (rho^2 mu); both the boundary term
v (mu - 1) and the remaining integral of v grow like mu / rho^2 as mu -> inf.  Taken together at
the upper limit M they give::

    [v (mu - 1) - (sqrt(mu^2 - rho^2) + rho arctan(rho / sqrt(mu^2 - rho^2))) / rho^2]_{mu=M}
        = -sqrt(M^2 - rho^2) / (rho^2 M) - arctan(...) / rho  ->  -1 / rho^2,

a finite remainder that (2.218) -> (2.219) drops.  Hence rho^2 Q1 = t + rho arcsin(rho) - 1
(the integral), not t + rho arcsin(rho) (2.228), and E_p / (A G) is too large by exactly 1 in the
printed form, for every J0 and rho.  Q2 and Q3 as printed agree with quadrature (the boundary
terms of (2.220) and (2.222) do vanish at infinity).

Numerics of the corrected form
------------------------------
Substituting sin(phi) = rho x and integrating ln J0 (1 - t) by parts cancels the logarithms::

    E_p / (A G) = rho arcsin(rho) - (1 - t) - J0 C,
    C = int_0^phi_bar (1 - cos phi) cos phi / (rho + b sin phi) dphi
      = int_0^1 (1 - sqrt(1 - rho^2 x^2)) / (1 + b x) dx
      = ln(J0) / b + (1 - t) / b - (s^2 H + rho arcsin(rho)) / b^2,
    H = int_0^phi_bar dphi / (rho + b sin phi) = ln(1 + 2 s (b + s) / ((1 + t)(1 - t + b + s))) / s.

E_p = O(rho^2) (E_p / rho^2 -> 1/2 - J0 P_2 / 2, between 1/4 and 1/3), while ln(J0) - b H = O(rho^2)
is a difference of O(1) terms.  That difference is evaluated through
ln(ratio / J0) = log1p(delta) with delta = O(rho^2) in closed form (the ``_C_closed`` docstring);
for b < 1/4 (where 1/b^2 factors would amplify rounding) the series in rho^2 is used instead,
with P_m = int_0^1 x^m / (1 + b x) dx:

    E_p / (A G) = sum_{n>=1} rho^(2n) c_{n-1} / (2n) (1 / (2n - 1) - J0 P_{2n}(b)),
    c_n = binom(2n, n) / 4^n.

All square roots are taken of products, t = sqrt((1 - rho)(1 + rho)), s = sqrt((b - rho)(b + rho)),
so that rho = 1 (t = 0) and rho = b (s = 0) give the formula's limit without 0/0.  Measured
agreement with quadrature (and with 30-digit quadrature): 2e-14 relative or better for
1e-6 <= rho <= min(J0 - 1, 1), 1 + 1e-6 <= J0 <= 1e5.  The printed form, evaluated as printed,
loses about eps J0 / (J0 - 1) absolutely (3e-10 at J0 = 1 + 1e-6, 3e-14 at J0 >= 1.01).
"""

from __future__ import annotations

import numpy as np

from .checks import checked_array, in_domain, number_text, rho_admitted, rho_max

__all__ = [
    "FORMULAS",
    "penetration_energy",
    "penetration_energy_corrected",
    "penetration_energy_quadrature",
    "penetration_energy_thesis",
    "in_domain",
    "rho_max",
]

#: Accepted values of ``formula``.
FORMULAS: tuple[str, ...] = ("corrected", "thesis", "quadrature")

#: Below this b = J0 - 1 the corrected form uses its rho^2 series (rho <= b, so rho^2 <= 1/16).
_B_SERIES = 0.25
#: Terms of that series: rho^2 <= 1/16 and the coefficients fall, so 1/16^14 < 1e-16.
_N_SERIES = 14
#: Terms of the series P_m(b) = sum_j (-b)^j / (m + j + 1) for b < 1/4: 0.25^28 < 1e-16.
_J_SERIES = 28


# --------------------------------------------------------------------------- validation


def _validated(J0, rho) -> tuple[np.ndarray, np.ndarray, bool]:
    """Broadcast, check the domain (2.232) and clip rounding-level excess of rho."""
    J0 = np.asarray(J0, dtype=float)
    rho = np.asarray(rho, dtype=float)
    scalar = J0.ndim == 0 and rho.ndim == 0
    J0, rho = np.broadcast_arrays(J0, rho)
    checked_array("J0", J0, above=1.0)
    if not np.all(np.isfinite(rho)):
        raise ValueError(f"'rho' must be a finite number: {number_text(rho[~np.isfinite(rho)].flat[0])}")
    if np.any(rho < 0.0):
        raise ValueError(f"'rho' must be >= 0: {number_text(rho[rho < 0.0].flat[0])}")
    top = np.minimum(J0 - 1.0, 1.0)
    over = rho > rho_admitted(J0)
    if np.any(over):
        i = np.flatnonzero(over.ravel())[0]
        raise ValueError(
            f"'rho' must be <= min(J0 - 1, 1) = {number_text(top.ravel()[i])} for J0 = "
            f"{number_text(J0.ravel()[i])}: {number_text(rho.ravel()[i])}"
        )
    # Copy: broadcast views are read-only and may alias the caller's arrays.
    return np.array(J0), np.minimum(rho, top), scalar


def _out(values: np.ndarray, scalar: bool):
    return float(values) if scalar else values


# --------------------------------------------------------------------------- helpers


def x_minus_log1p(z):
    """z - log1p(z) for z > -1 without cancellation at small |z| (always >= 0).

    With u = z / (2 + z), log1p(z) = 2 atanh(u) and z = 2u / (1 - u), so
    z - log1p(z) = 2 u^2 / (1 - u) - 2 sum_{k>=1} u^(2k+1) / (2k+1); for |z| < 1/2, |u| < 1/3
    and 13 terms reach 1e-17.  Elsewhere the direct difference loses at most a factor 6.
    """
    z = np.asarray(z, dtype=float)
    small = np.abs(z) < 0.5
    zs = np.where(small, z, 0.0)
    u = zs / (2.0 + zs)
    u2 = u * u
    tail = np.zeros_like(u)
    for k in range(13, 0, -1):  # Horner in u^2: sum_k u^(2k+1) / (2k+1)
        tail = tail * u2 + 1.0 / (2 * k + 1)
    series = 2.0 * u2 / (1.0 - u) - 2.0 * u * u2 * tail
    with np.errstate(invalid="ignore", divide="ignore"):
        direct = z - np.log1p(z)
    return np.where(small, series, direct)


def _log1p_over(z):
    """log1p(z) / z with its limit 1 at z = 0 (z >= 0)."""
    z = np.asarray(z, dtype=float)
    small = z < 1e-4
    zs = np.where(small, 1.0, z)  # placeholder where the series is used
    # log1p(z)/z = 1 - z/2 + z^2/3 - z^3/4 + ..., error < z^4/5 < 2e-17 for z < 1e-4
    series = 1.0 - z * (0.5 - z * (1.0 / 3.0 - 0.25 * z))
    return np.where(small, series, np.log1p(zs) / zs)


def _geometry(J0: np.ndarray, rho: np.ndarray):
    """b, t, s, arcsin(rho), with t and s from products (exact zeros at the domain's edges)."""
    b = J0 - 1.0
    t = np.sqrt((1.0 - rho) * (1.0 + rho))
    # rho <= b on the domain; clip guards against the last ulp.
    s = np.sqrt(np.maximum((b - rho) * (b + rho), 0.0))
    phi_bar = np.arctan2(rho, t)  # = arcsin(rho), exactly pi/2 at t = 0
    return b, t, s, phi_bar


# --------------------------------------------------------------------------- corrected


def _P_series(m: int, b: np.ndarray) -> np.ndarray:
    """P_m(b) = int_0^1 x^m / (1 + b x) dx = sum_j (-b)^j / (m + j + 1), for 0 < b < 1/4."""
    total = np.zeros_like(b)
    for j in range(_J_SERIES, -1, -1):  # Horner in (-b), smallest terms first
        total = total * (-b) + 1.0 / (m + j + 1)
    return total


def _E_series(J0: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Corrected E_p / (A G) by its rho^2 series (accurate for b < 1/4, where rho <= b)."""
    b = J0 - 1.0
    r2 = rho * rho
    total = np.zeros_like(rho)
    c_prev = 1.0  # c_{n-1}, starting at c_0 = 1
    power = np.ones_like(rho)
    terms = []
    for n in range(1, _N_SERIES + 1):
        power = power * r2
        coef = c_prev / (2 * n) * (1.0 / (2 * n - 1) - J0 * _P_series(2 * n, b))
        terms.append(power * coef)
        c_prev = c_prev * (2 * n - 1) / (2 * n)
    for term in reversed(terms):  # smallest first
        total = total + term
    return total


def _C_closed(J0: np.ndarray, rho: np.ndarray) -> np.ndarray:
    r"""C = int_0^1 (1 - sqrt(1 - rho^2 x^2)) / (1 + b x) dx in closed form, for b >= 1/4.

    C = (ln J0 - b H) / b + (1 - t) / b + rho (rho H - arcsin rho) / b^2 with H of the module
    docstring.  When s > b/2 (so 1/s is harmless), ln J0 - b H is computed without cancellation:
    b H = (b / s) (ln J0 + log1p(delta)), hence

        ln J0 - b H = -(b - s) / s ln J0 - (b / s) log1p(delta),   b - s = rho^2 / (b + s),
        delta = rho^2 ((b + s)(b - 1) - s - b t) / ((s + b t)(1 + t)(1 - t + b + s)).

    Otherwise (rho >= 0.866 b, which here means rho > 0.2) H = q log1p(q s) / (q s) with
    q = 2 (b + s) / ((1 + t)(1 - t + b + s)), finite at s = 0 (H = 2 / (b + 1 + t)).
    """
    b, t, s, phi_bar = _geometry(J0, rho)
    r2 = rho * rho
    lnJ0 = np.log(J0)
    one_minus_t = r2 / (1.0 + t)
    q = 2.0 * (b + s) / ((1.0 + t) * (one_minus_t + b + s))
    H_plain = q * _log1p_over(q * s)
    far = s > 0.5 * b
    s_far = np.where(far, s, 1.0)  # placeholder where unused: keeps the divisions finite
    with np.errstate(invalid="ignore", divide="ignore"):
        delta = r2 * ((b + s) * (b - 1.0) - s - b * t) / (
            (s + b * t) * (1.0 + t) * (one_minus_t + b + s)
        )
        delta = np.where(far, delta, 0.0)
    log1p_delta = np.log1p(delta)
    lnJ0_minus_bH_far = -(r2 / (b + s)) / s_far * lnJ0 - (b / s_far) * log1p_delta
    H_far = (lnJ0 + log1p_delta) / s_far
    H = np.where(far, H_far, H_plain)
    lnJ0_minus_bH = np.where(far, lnJ0_minus_bH_far, lnJ0 - b * H_plain)
    return lnJ0_minus_bH / b + one_minus_t / b + rho * (rho * H - phi_bar) / (b * b)


def penetration_energy_corrected(J0, rho):
    """E_p / (A G) from the integral (2.212): the printed form (2.227) minus exactly 1.

    Parameters
    ----------
    J0 : float or array_like, J0 > 1
    rho : float or array_like, 0 <= rho <= min(J0 - 1, 1); broadcast against ``J0``

    Returns
    -------
    float or ndarray of the broadcast shape; 0 at rho = 0 (the limit), > 0 otherwise.
    """
    J0, rho, scalar = _validated(J0, rho)
    out = np.zeros_like(rho)
    series = (J0 - 1.0) < _B_SERIES
    closed = ~series & (rho > 0.0)
    series &= rho > 0.0
    if np.any(series):
        out[series] = _E_series(J0[series], rho[series])
    if np.any(closed):
        Jc, rc = J0[closed], rho[closed]
        _, t, _, phi_bar = _geometry(Jc, rc)
        out[closed] = rc * phi_bar - rc * rc / (1.0 + t) - Jc * _C_closed(Jc, rc)
    return _out(out, scalar)


# --------------------------------------------------------------------------- thesis


def penetration_energy_thesis(J0, rho):
    """E_p / (A G) as printed in (2.227)-(2.230); its limit at rho -> 0 is 1 (2.233).

    Q1 = t + rho arctan(rho/t), Q2 = 1 - t,
    Q3 = ln(J0) t + (s ln((b - s)(b + 1) / (rho^2 + b - s t)) + b (1 - t) - rho arctan(rho/t)) / b.

    The logarithm's argument is 0/0 at rho = 0; it is evaluated from the equal, cancellation-free
    J0 (b + s t) / ((b + s)(1 + b + s t + s^2)), using b - s = rho^2 / (b + s) and
    b - s t = rho^2 (1 + s^2) / (b + s t).  This is the printed expression, only computed stably;
    it equals :func:`penetration_energy_corrected` + 1.

    Parameters and returns as :func:`penetration_energy_corrected`.
    """
    J0, rho, scalar = _validated(J0, rho)
    b, t, s, phi_bar = _geometry(J0, rho)
    k = J0 / b
    lnJ0 = np.log(J0)
    X = J0 * (b + s * t) / ((b + s) * (1.0 + b + s * t + s * s))
    one_minus_t = rho * rho / (1.0 + t)
    Q1 = t + rho * phi_bar
    Q2 = one_minus_t
    Q3 = lnJ0 * t + (s * np.log(X) + b * one_minus_t - rho * phi_bar) / b
    out = Q1 - k * (lnJ0 * Q2 + Q3)
    out = np.where(rho == 0.0, 1.0, out)
    return _out(out, scalar)


# --------------------------------------------------------------------------- quadrature


def _integrand(theta: float, psi_of: float, rho: float, t: float, b: float, k: float) -> float:
    r"""w_hat(rho / sin theta) sin theta / 2G, the integrand of (2.210), free of cancellation.

    With x = sin(theta) / rho = 1/mu, y = 1 - x and z = b y / (1 + b x),
    w_hat / 2G = y / x - k log1p(z), and since k b = J0 the O(y) parts cancel exactly:

        sin(theta) w_hat / 2G = rho (y^2 / (1 + b x) + k x (z - log1p z)),  both terms >= 0.

    y is taken from psi = phi_bar - theta: rho y = 2 rho sin^2(psi/2) + t sin(psi).
    """
    psi = psi_of - theta
    x = np.sin(theta) / rho
    h = np.sin(0.5 * psi)
    y = 2.0 * h * h + (t / rho) * np.sin(psi)
    bx1 = 1.0 + b * x
    z = b * y / bx1
    return rho * (y * y / bx1 + k * x * float(x_minus_log1p(z)))


def penetration_energy_quadrature(J0, rho, *, epsrel: float = 1e-13):
    """E_p / (A G) by adaptive quadrature of (2.210), the integral over phi in [0, arcsin rho].

    The phi-form is used because its integrand is analytic on the closed interval (in mu, 2.212,
    the range is infinite and 1/sqrt(mu^2 - rho^2) is singular at mu = 1 when rho = 1); it is
    written as a sum of two non-negative terms (see ``_integrand``), so rounding stays relative
    even where E_p = O(rho^2).  A near-singularity at sin(phi) = -rho/b, just outside phi = 0
    for large J0, is left to the adaptive subdivision.

    Parameters
    ----------
    J0, rho : as :func:`penetration_energy_corrected`
    epsrel : relative tolerance passed to :func:`scipy.integrate.quad`

    Returns
    -------
    float or ndarray of the broadcast shape (0 at rho = 0).
    """
    J0, rho, scalar = _validated(J0, rho)
    out = np.zeros_like(rho)
    for idx in np.ndindex(rho.shape):
        r = float(rho[idx])
        if r * r == 0.0:
            # E_p / (A G) < 0.32 rho^2 (its small-indenter limit), which underflows to 0 where
            # rho^2 does (rho < 2.2e-162); quad's subnormal limits gave NaN at rho 1e-310
            continue
        J = float(J0[idx])
        b = J - 1.0
        t = float(np.sqrt((1.0 - r) * (1.0 + r)))
        phi_bar = float(np.arctan2(r, t))
        from scipy.integrate import quad  # only this formula needs it: keep imports cheap

        value, _ = quad(
            _integrand, 0.0, phi_bar, args=(phi_bar, r, t, b, J / b),
            epsabs=0.0, epsrel=epsrel, limit=200,
        )
        out[idx] = value
    return _out(out, scalar)


# --------------------------------------------------------------------------- dispatch


def penetration_energy(J0, rho, formula: str = "corrected"):
    """Penetration energy E_p / (A G), A = 4 pi R^2 (2.212, 2.227), vectorised over J0 and rho.

    Parameters
    ----------
    J0 : float or array_like, J0 > 1
    rho : float or array_like, 0 <= rho <= min(J0 - 1, 1) (2.232); rho = 0 gives the limit
        (0 corrected and quadrature, 1 thesis)
    formula : ``"corrected"`` (the integral, default), ``"thesis"`` (as printed, 2.227-2.230,
        larger by exactly 1) or ``"quadrature"`` (numerical check)

    Returns
    -------
    float for scalar inputs, else ndarray of the broadcast shape.

    Raises
    ------
    ValueError
        naming the parameter, the rule and the value, outside the domain.
    """
    if formula == "corrected":
        return penetration_energy_corrected(J0, rho)
    if formula == "thesis":
        return penetration_energy_thesis(J0, rho)
    if formula == "quadrature":
        return penetration_energy_quadrature(J0, rho)
    raise ValueError(f"'formula' must be one of {', '.join(map(repr, FORMULAS))}: {formula!r}")
