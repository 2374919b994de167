"""An independent integration of the tension-field equations, to check the core's zone model.

The core solves a wrinkled state as one stacked collocation problem (``Problem(wrinkled=True)``,
docs/formulation.md).  This module solves the same state by two-halves shooting with adaptive
DOP853 integration (rtol 1e-12), as the unwrinkled DOP853 reference does, sharing nothing with
the core but the material functions (w, its derivatives, mu* and the relaxed tensions); the
taut regions' equations, the pole series and the state record are that reference's.  Used by
the tests: one state past onset computed both ways.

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

from membrane_cli.baselines.dop853 import cap_start, rhs, support_start
from membrane_cli.baselines.newton import evaluate, fd_jacobian
from membrane_cli.baselines.shooting import ShootingState
from membrane_cli.core.materials import Material
from membrane_cli.errors import SolverError

PI = math.pi
HALF = 0.5 * PI


class TensionFieldError(RuntimeError):
    """The shooting Newton did not converge."""


@dataclass
class TensionFieldState(ShootingState):
    """A converged wrinkled state of the shooting formulation: a :class:`ShootingState` (same
    fields, units and scaled row) with the zone's edges ``phi_w1``, ``phi_w2`` (radians)."""

    phi_w1: float = math.nan
    phi_w2: float = math.nan
    method: str = "tension_field"

    @property
    def x(self) -> np.ndarray:
        """The shooting unknowns (phi_c1, phi_c2, lam0, lampi, phi_w1, phi_w2[, p])."""
        xs = [self.phi_c1, self.phi_c2, self.lam0, self.lampi, self.phi_w1, self.phi_w2]
        if self.pressure == "volume":
            xs.append(self.p)
        return np.array(xs)

    def row(self) -> dict[str, float]:
        """The core's scaled outputs (measures.measure names) of this state, zone edges included."""
        return {**super().row(), "wrinkle_phi1_bar": self.phi_w1 / PI,
                "wrinkle_phi2_bar": self.phi_w2 / PI}


def _zone_rhs(material: Material, p: float):
    """The zone's equations (T2 = 0, module docstring); the cap, taut and support regions are
    the unwrinkled reference's (:func:`membrane_cli.baselines.dop853.rhs`)."""
    relaxed, w_star = material.relaxed, material.w_relaxed
    sin, cos = math.sin, math.cos
    two_pi = 2.0 * PI

    def zone(phi, y):
        lam, tau, u = float(y[0]), float(y[1]), float(y[2])
        s, c = sin(phi), cos(phi)
        mu = u / s
        N1, N1p, _ = relaxed(lam)
        ct, st = cos(tau), sin(tau)
        return [-N1 * c / (N1p * s), lam * mu * p / N1, lam * ct, -lam * st,
                PI * u * u * lam * st, two_pi * float(w_star(lam)) * s]

    return zone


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
    cap, taut, support, taut_psi = rhs(material, rho, p)
    zone = _zone_rhs(material, p)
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
    lo = _ivp(taut_psi, (psi_c2, psi_m), [lam, PI, u_c2, 0.0, 0.0, E3],
              rtol, atol)
    V = up[4] + lo[4]
    E = up[5] + lo[5]
    res = [up[0] - lo[0], up[2] - lo[2], up[1] - lo[1], up[3] - lo[3], r_w1, r_w2]
    V0 = 4.0 * PI * r0**3 / 3.0
    if volume:
        res.append((V - V0) / V0)
    return np.array(res), dict(p=p, F=p * PI * u_c2**2, E=E / (4.0 * PI), V=V, u_c2=u_c2)



def _fd_step(x):
    """Central-difference steps 1e-5 max(|x_j|, 0.05) (module docstring)."""
    return 1e-5 * np.maximum(np.abs(x), 0.05)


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

    def shoot(xx):
        return _shoot(material, r0, rho, h_d, volume, p0, xx, rtol, atol)

    R, ex = evaluate(shoot, x)
    if R is None:
        raise TensionFieldError("the guess gives no solution of the initial-value problems")
    for it in range(max_iter + 1):
        norm = float(np.max(np.abs(R)))
        if norm <= tol:
            phi_c1, phi_c2, lam0, lampi, w1, w2 = (float(v) for v in x[:6])
            return TensionFieldState(
                r0=r0, rho=rho, d_bar=d_bar, pressure=pressure, phi_c1=phi_c1, phi_c2=phi_c2,
                lam0=lam0, lampi=lampi, p=ex["p"], F=ex["F"], E=ex["E"], V=ex["V"], p0=p0,
                n_iter=it, residual_norm=norm, u_c2=ex["u_c2"], phi_w1=w1, phi_w2=w2)
        if it == max_iter:
            break
        try:
            J = fd_jacobian(shoot, x, R, _fd_step, central=True, what="tension-field shooting")
        except SolverError as exc:
            raise TensionFieldError(str(exc)) from None
        dx = np.linalg.solve(J, -R)
        t = 1.0
        while t > 1e-4:
            Rn, exn = evaluate(shoot, x + t * dx)
            if Rn is not None and np.max(np.abs(Rn)) < norm:
                break
            t *= 0.5
        else:
            raise TensionFieldError(f"Newton stalled at max |R| = {norm:.3g}")
        x, R, ex = x + t * dx, Rn, exn
    raise TensionFieldError(f"no convergence in {max_iter} iterations (max |R| = {norm:.3g})")
