"""An independent integration of the tension-field equations, to check the core's zone model.

The core solves a wrinkled state as one stacked collocation problem (``Problem(wrinkled=True)``,
docs/tension_field.md).  This module solves the same state by two-halves shooting with adaptive
DOP853 integration (rtol 1e-12), as the unwrinkled DOP853 reference does, sharing nothing with
the core but the material functions (w, its derivatives, mu* and the relaxed tensions) and the
pole series of that reference.  Used by the tests: one state past onset computed both ways.

Symbols: phi, lam, mu = u / sin(phi), tau, u, h, p, rho, h_d = 2 r0 (1 - d_bar), phi_c1,
phi_c2 (contact edges), phi_w1, phi_w2 (zone edges), lam0 = lam(0), lampi = lam(pi), N1 the
relaxed meridional Piola tension, mu*(lam) the natural width (materials.py).

Regions and states
------------------
==============================  ===========================  =================================
region                          independent variable         states
==============================  ===========================  =================================
cap [0, phi_c1]                 phi from delta               lam, tau, V, E (u = -rho sin tau)
taut free [phi_c1, phi_w1]      phi                          lam, tau, u, h, V, E  (2.173-2.180)
zone [phi_w1, phi_w2]           phi                          lam, tau, u, h, V, E  (T2 = 0:
                                                             lam' = -N1 cos phi / (N1' sin phi),
                                                             tau' = lam mu p / N1, energy w*)
taut free [phi_w2, phi_m]       phi                          lam, tau, u, h, V, E
support [phi_c2, pi]            psi = pi - phi from delta    lam, mu, E
taut free [phi_m, phi_c2]       psi, from pi - phi_c2        lam, tau, u, h, V, E
==============================  ===========================  =================================

The halves meet at phi_m = pi/2 if the outer taut part [phi_w2, phi_c2] straddles it, else in
its middle.  Unknowns x = (phi_c1, phi_c2, lam0, lampi, phi_w1, phi_w2[, p]); residuals: the
mismatch of lam, u, tau, h at phi_m, the volume (V - V0) / V0 (volume mode), and the two edge
conditions u / sin(phi) - mu*(lam) = 0 at phi_w1 and phi_w2 (the hoop tension of the taut side
vanishes there).  Newton with a central-difference Jacobian (steps 1e-5 max(|x|, 0.05)), damped
by halving when the residual grows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from membrane_cli.baselines.dop853 import cap_start, support_start
from membrane_cli.core.materials import Material

PI = math.pi
HALF = 0.5 * PI


class TensionFieldError(RuntimeError):
    """The shooting Newton did not converge."""


@dataclass
class TensionFieldState:
    """A converged wrinkled state of the shooting formulation."""

    r0: float
    rho: float
    d_bar: float
    pressure: str
    phi_c1: float
    phi_c2: float
    phi_w1: float
    phi_w2: float
    lam0: float
    lampi: float
    p: float
    p0: float
    F: float
    E: float  # E / (A G) = E / (4 pi)
    V: float
    residual_norm: float
    n_iter: int

    def row(self) -> dict:
        """The core's scaled outputs (bvp.measure names) of this state."""
        return {
            "phi_c1_bar": self.phi_c1 / PI, "phi_c2_bar": self.phi_c2 / PI,
            "wrinkle_phi1_bar": self.phi_w1 / PI, "wrinkle_phi2_bar": self.phi_w2 / PI,
            "lambda_0_bar": self.lam0 / self.r0, "lambda_pi_bar": self.lampi / self.r0,
            "p_bar": self.p / self.p0, "F_bar": self.F / self.r0, "E_over_AG": self.E,
            "V_over_V0": self.V / (4.0 * PI * self.r0**3 / 3.0),
        }


def _rhs(material: Material, rho: float, p: float):
    second, wfun = material.second, material.w
    relaxed, w_star = material.relaxed, material.w_relaxed
    sin, cos = math.sin, math.cos
    two_pi = 2.0 * PI

    def cap(phi, y):
        lam, tau = float(y[0]), float(y[1])
        s, c = sin(phi), cos(phi)
        st = sin(tau)
        u = -rho * st
        mu = u / s
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        dl = ((w_m - lam * w_lm) * cos(tau) - (w_l - mu * w_lm) * c) / (w_ll * s)
        return [dl, -lam / rho, PI * u * u * lam * st, two_pi * wfun(lam, mu) * s]

    def taut(phi, y, sign=1.0):
        # sign = -1: integrated in psi = pi - phi (d/dpsi = -d/dphi), sin(phi) = sin(psi)
        lam, tau, u = float(y[0]), float(y[1]), float(y[2])
        if sign > 0:
            s, c = sin(phi), cos(phi)
        else:
            s, c = sin(phi), -cos(phi)
        mu = u / s
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        ct, st = cos(tau), sin(tau)
        d = [((w_m - lam * w_lm) * ct - (w_l - mu * w_lm) * c) / (w_ll * s),
             (lam * mu * p - w_m * st / s) / w_l, lam * ct, -lam * st]
        return [sign * v for v in d] + [PI * u * u * lam * st, two_pi * wfun(lam, mu) * s]

    def zone(phi, y):
        lam, tau, u = float(y[0]), float(y[1]), float(y[2])
        s, c = sin(phi), cos(phi)
        mu = u / s
        N1, N1p, _ = relaxed(lam)
        ct, st = cos(tau), sin(tau)
        return [-N1 * c / (N1p * s), lam * mu * p / N1, lam * ct, -lam * st,
                PI * u * u * lam * st, two_pi * float(w_star(lam)) * s]

    def support(psi, y):
        lam, mu = float(y[0]), float(y[1])
        s, c = sin(psi), cos(psi)
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        dl = ((w_m - lam * w_lm) - (w_l - mu * w_lm) * c) / (w_ll * s)
        return [dl, (lam - mu * c) / s, two_pi * wfun(lam, mu) * s]

    return cap, taut, zone, support


def _ivp(f, span, y0, rtol, atol):
    sol = solve_ivp(f, span, y0, method="DOP853", rtol=rtol, atol=atol)
    if sol.status != 0:
        raise FloatingPointError(sol.message)
    return sol.y[:, -1]


def _shoot(material, r0, rho, h_d, volume, p_fixed, x, rtol, atol):
    phi_c1, phi_c2, lam0, lampi, w1, w2 = (float(v) for v in x[:6])
    p = float(x[6]) if volume else p_fixed
    if not (0.0 < phi_c1 < w1 < w2 < phi_c2 < PI) or lam0 <= 0.0 or lampi <= 0.0:
        raise FloatingPointError("unknowns outside their domain")
    phi_m = HALF if w2 + 0.05 < HALF < phi_c2 - 0.05 else 0.5 * (w2 + phi_c2)
    cap, taut, zone, support = _rhs(material, rho, p)
    mu_star = material.mu_star

    # upper half: cap, taut, zone, taut
    d1 = min(1e-4, 0.01 * phi_c1)
    at_cap = [atol, atol * 1e-3, atol, atol]  # tau ~ phi near the pole
    lam, tau, V, E = _ivp(cap, (d1, phi_c1), cap_start(material, lam0, rho, d1), rtol, at_cap)
    y = [lam, tau, -rho * math.sin(tau), h_d + rho * (1.0 - math.cos(tau)), V, E]
    y = _ivp(taut, (phi_c1, w1), y, rtol, atol)
    r_w1 = y[2] / math.sin(w1) - float(mu_star(y[0]))
    y = _ivp(zone, (w1, w2), y, rtol, atol)
    r_w2 = y[2] / math.sin(w2) - float(mu_star(y[0]))
    up = _ivp(taut, (w2, phi_m), y, rtol, atol)

    # lower half from the pole phi = pi, in psi = pi - phi
    psi_c2, psi_m = PI - phi_c2, PI - phi_m
    d2 = min(1e-4, 0.01 * psi_c2)
    lam, mu, E3 = _ivp(support, (d2, psi_c2), support_start(material, lampi, d2), rtol, atol)
    u_c2 = mu * math.sin(psi_c2)
    lo = _ivp(lambda t, yy: taut(t, yy, -1.0), (psi_c2, psi_m), [lam, PI, u_c2, 0.0, 0.0, E3],
              rtol, atol)
    V = up[4] + lo[4]
    E = up[5] + lo[5]
    res = [up[0] - lo[0], up[2] - lo[2], up[1] - lo[1], up[3] - lo[3], r_w1, r_w2]
    V0 = 4.0 * PI * r0**3 / 3.0
    if volume:
        res.append((V - V0) / V0)
    return np.array(res), dict(p=p, F=p * PI * u_c2**2, E=E / (4.0 * PI), V=V)



def tension_field_state(material: Material, *, r0: float, rho: float, d_bar: float, guess,
                        pressure: str = "volume", rtol: float = 1e-12, atol: float = 1e-13,
                        tol: float = 1e-11, max_iter: int = 20) -> TensionFieldState:
    """Solve one wrinkled state by DOP853 shooting from ``guess``.

    ``guess`` = (phi_c1, phi_c2, lam0, lampi, phi_w1, phi_w2, p): e.g. a converged core state's
    values (the Newton here then needs a few iterations).  ``tol`` bounds max |residual|.
    Raises :class:`TensionFieldError`.
    """
    volume = pressure == "volume"
    p0 = float(material.inflation_pressure(r0))
    h_d = 2.0 * r0 * (1.0 - d_bar)
    g = np.asarray(guess, dtype=float)
    x = g if volume else g[:6]

    def fun(xx):
        try:
            with np.errstate(all="raise"):
                R, ex = _shoot(material, r0, rho, h_d, volume, p0, xx, rtol, atol)
        except (FloatingPointError, ZeroDivisionError, ValueError, OverflowError):
            return None, None
        return (R, ex) if np.all(np.isfinite(R)) else (None, None)

    R, ex = fun(x)
    if R is None:
        raise TensionFieldError("the guess gives no solution of the initial-value problems")
    for it in range(max_iter + 1):
        norm = float(np.max(np.abs(R)))
        if norm <= tol:
            phi_c1, phi_c2, lam0, lampi, w1, w2 = (float(v) for v in x[:6])
            return TensionFieldState(r0, rho, d_bar, pressure, phi_c1, phi_c2, w1, w2, lam0,
                                     lampi, ex["p"], p0, ex["F"], ex["E"], ex["V"], norm, it)
        if it == max_iter:
            break
        hs = 1e-5 * np.maximum(np.abs(x), 0.05)
        J = np.empty((R.size, x.size))
        for j in range(x.size):
            e = np.zeros_like(x)
            e[j] = hs[j]
            Rp, _ = fun(x + e)
            Rm, _ = fun(x - e)
            if Rp is None or Rm is None:
                raise TensionFieldError(f"residual undefined next to x = {x.tolist()}")
            J[:, j] = (Rp - Rm) / (2.0 * hs[j])
        dx = np.linalg.solve(J, -R)
        t = 1.0
        while t > 1e-4:
            Rn, exn = fun(x + t * dx)
            if Rn is not None and np.max(np.abs(Rn)) < norm:
                break
            t *= 0.5
        else:
            raise TensionFieldError(f"Newton stalled at max |R| = {norm:.3g}")
        x, R, ex = x + t * dx, Rn, exn
    raise TensionFieldError(f"no convergence in {max_iter} iterations (max |R| = {norm:.3g})")
