"""The thesis's own method (section 3.4) as a baseline backend: RK4 multiple shooting.

Symbols: the table of :mod:`membrane_cli.core` (thesis numbering; nondimensional, R = 1,
G = 1).  Here p0 = 2 w_l(r0, r0) / r0^2 (3.12), the contact pressure p_c follows from 2.174 on
the cap (0 when free, p on the support), V = int_0^pi pi u^2 lam sin(tau) dphi (= 3.13) is a
trapezoidal sum, and E is reported as E / (A G) = E / (4 pi).

Equations: lam' (2.173), tau' (2.174), u' = lam cos(tau) (2.179), h' = -lam sin(tau) (2.180).

On the cap [0, phi_c1]: tau' = -lam / rho, u = -rho sin(tau), h = h_d + rho (1 - cos(tau)) (the
membrane wraps the rigid sphere), lam from 2.173 (frictionless contact).  Only (lam, tau) are
integrated there; u and h are exact functions of tau.
Free [phi_c1, phi_c2]: p_c = 0, all four ODEs.
On the support [phi_c2, pi]: tau = pi, h = 0, u' = -lam, lam from 2.173 with cos(tau) = -1; only
(lam, u) are integrated.

What is faithful to section 3.4
-------------------------------
* two shooting halves, the upper from phi = 0 and the lower from phi = pi, meeting at pi/2;
* the classical RK4 formulas 3.17-3.21 with ``n_div`` fixed divisions per half (5000 in the thesis);
* unknowns x = (phi_c1, phi_c2, lam0, lampi, p) (3.14) and residuals R1-R4 = mismatch of
  lam, u, tau, h at the meeting point (3.22-3.25) and R5 = V - V0 (3.26), the volume by the
  trapezoidal rule (3.3) on the integration grid;
* Newton-Raphson with a forward finite-difference Jacobian (3.27);
* continuation in the indenter displacement from the inflated sphere (3.28-3.31), the tip height
  being the prescribed control.

What had to be decided (the thesis does not say)
------------------------------------------------
* Pole starts (section 3.1).  The integration starts one step away from each pole with the
  first-order Taylor values: on the cap lam = lam0, tau = tau'(0) dphi = -lam0 dphi / rho (u and h
  then follow from tau); on the support lam = lampi, u = lampi sin(dphi), tau = pi, h = 0.
  Equation 3.8 read literally sets tau(dphi) = tau(0) = 0, which is off by O(dphi) and, on the
  cap where u = -rho sin(tau), gives u = mu = 0 and an undefined Varga energy (log J); the
  first-order value keeps 3.6 and the cap geometry consistent.  The start error in lam is
  O(dphi^2) (the true solution is lam0 + a phi^2, see :mod:`membrane_cli.baselines.dop853`), so the
  converged lam0 is biased by O(a dphi^2), a proportional to 1 - (lam0 / rho)^2, large for small
  indenters (measured: 0.67 a dphi^2 at J0 = 10, rho = 0.1), and the baseline is second order
  overall, not fourth; the trapezoidal volume is second order as well and, through R5, makes
  F, p and the contact angles second order in the volume-controlled case (at constant pressure
  they converge at ~n_div^-3.7).  ``tests/test_shooting.py`` measures the orders.
* Grid.  Each half is split at phi_c1 (upper) or phi_c2 (lower) into two uniform sub-grids whose
  step counts are proportional to the sub-interval lengths, so the right-hand side switches exactly
  on a node.  The counts are fixed for a whole Newton solve (chosen from the starting guess), so
  the residual is a smooth function of x and the finite-difference Jacobian is clean; if the
  converged contact angles would call for other counts, the solve is repeated once with them.
* Meeting point.  pi/2 as in the thesis while phi_c1 < pi/2 < phi_c2 with a margin; for states
  whose free region does not straddle pi/2 (deep indentation with phi_c1 > pi/2, or phi_c2 < pi/2)
  the halves meet at the middle of the free region, (phi_c1 + phi_c2)/2, instead.
* R5 is scaled, (V - V0) / V0, so that all residuals are O(1); it has the same root.
* Newton is damped when a step would put phi_c1 below 0, phi_c2 above pi or phi_c1 above phi_c2
  (the step is cut so each stays at most halfway to its bound), and backtracks (halving) when a
  step makes the residual non-finite or larger.  The Jacobian is kept while Newton contracts well
  (|R| falls by 10x per step) and recomputed otherwise; a ``guess`` that is a converged state
  passes its Jacobian along.  This saves most of the cost and changes no converged value.
* sin(phi) in the lower half is computed from the distance to the pole, sin(pi - phi)
  (docs/formulation.md), which costs nothing.
* The stored energy uses the trapezoidal rule on the same grid as the volume.
* First contact.  At d = 0 the inflated sphere touches in points (phi_c1 = 0, phi_c2 = pi), a
  singular guess.  For small d the first guess uses contact angles that scale like
  sqrt(d / ln(C / d)) (fitted, see :func:`first_contact_guess`; Newton converges from it in 2-7
  iterations for d_bar = 1e-4 ... 1e-2); continuation then predicts each state by linear
  extrapolation of x from the last two, halving the step on failure.  Near local failure lam0
  rises almost vertically in d (Fig. 4.6) and the d-controlled path ends with a SolverError, as
  it did for the thesis.

The loops use math-module scalars: one RK4 stage (right-hand side plus state update) measured
1.8 us against 3.8 us with numpy arrays for the same arithmetic (numpy's per-call overhead
dominates for 4 states).  One residual evaluation at n_div = 5000 takes about 0.04 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from membrane_cli.errors import SolverError
from membrane_cli.core.materials import Material
from membrane_cli.core.sphere import first_contact_edges

from .newton import newton_fd

PI = math.pi
HALF_PI = 0.5 * math.pi

#: pressure modes: volume-controlled (p unknown) or permeable membrane (p = p0)
PRESSURE_MODES = ("volume", "constant")


def pressure_mode(pressure: str) -> str:
    if pressure == "permeable":
        return "constant"
    if pressure not in PRESSURE_MODES:
        raise ValueError(f"'pressure' must be one of {PRESSURE_MODES}: {pressure!r}")
    return pressure


@dataclass
class ShootingState:
    """One converged state of a shooting solve (a solve that does not converge raises).

    Angles in radians, stretches and pressure unscaled (R = 1, G = 1).  ``E`` is the stored
    energy over A G = 4 pi R^2 G; ``V`` the enclosed volume (unscaled).  ``method`` is ``"rk4"``
    (this module), ``"ivp"`` (:mod:`membrane_cli.baselines.dop853`) or ``"tension_field"``
    (the wrinkled :class:`~membrane_cli.baselines.tension_field.TensionFieldState`).
    """

    r0: float
    rho: float
    d_bar: float
    pressure: str
    phi_c1: float
    phi_c2: float
    lam0: float
    lampi: float
    p: float
    F: float
    E: float
    V: float
    p0: float
    n_iter: int
    residual_norm: float
    u_c2: float = float("nan")
    phi_match: float = HALF_PI
    method: str = "rk4"
    n_div: int | None = None
    jac: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def V0(self) -> float:
        return 4.0 * PI * self.r0**3 / 3.0

    @property
    def h_d(self) -> float:
        return 2.0 * self.r0 * (1.0 - self.d_bar)

    @property
    def x(self) -> np.ndarray:
        """The shooting unknowns (phi_c1, phi_c2, lam0, lampi[, p])."""
        xs = [self.phi_c1, self.phi_c2, self.lam0, self.lampi]
        if self.pressure == "volume":
            xs.append(self.p)
        return np.array(xs)

    def row(self) -> dict[str, float]:
        """Scaled outputs with the table's column names (results.STATE_COLUMNS)."""
        return {
            "d_bar": self.d_bar,
            "phi_c1_bar": self.phi_c1 / PI,
            "phi_c2_bar": self.phi_c2 / PI,
            "lambda_0_bar": self.lam0 / self.r0,
            "lambda_pi_bar": self.lampi / self.r0,
            "p_bar": self.p / self.p0,
            "F_bar": self.F / self.r0,
            "E_over_AG": self.E,
            "V_over_V0": self.V / self.V0,
        }


# ------------------------------------------------------------------------------------------
# the scene and the shooting plan
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scene:
    material: Material
    r0: float
    rho: float
    d_bar: float
    volume: bool  # True: V = V0 and p unknown; False: p = p0

    @property
    def h_d(self) -> float:
        return 2.0 * self.r0 * (1.0 - self.d_bar)

    @property
    def p0(self) -> float:
        return float(self.material.inflation_pressure(self.r0))

    @property
    def V0(self) -> float:
        return 4.0 * PI * self.r0**3 / 3.0

    def unpack(self, x):
        p = float(x[4]) if self.volume else self.p0
        return float(x[0]), float(x[1]), float(x[2]), float(x[3]), p


#: the free part of each half must be at least this fraction of the half to meet at pi/2
_MATCH_MARGIN = 0.05


def meeting_mode(phi_c1: float, phi_c2: float) -> str:
    """``"half"`` (meet at pi/2, the thesis) or ``"mid"`` (middle of the free region)."""
    m = _MATCH_MARGIN * HALF_PI
    return "half" if (phi_c1 < HALF_PI - m and phi_c2 > HALF_PI + m) else "mid"


def meeting_point(mode: str, phi_c1: float, phi_c2: float) -> float:
    return HALF_PI if mode == "half" else 0.5 * (phi_c1 + phi_c2)


def _plan(x, n_div: int) -> tuple[str, int, int]:
    """Meeting mode and the step counts (cap steps, support steps) for a whole Newton solve."""
    phi_c1, phi_c2 = float(x[0]), float(x[1])
    mode = meeting_mode(phi_c1, phi_c2)
    phi_m = meeting_point(mode, phi_c1, phi_c2)
    n_min = 4
    n_cap = int(round(n_div * phi_c1 / phi_m))
    n_sup = int(round(n_div * (PI - phi_c2) / (PI - phi_m)))
    n_cap = min(max(n_cap, n_min), n_div - n_min)
    n_sup = min(max(n_sup, n_min), n_div - n_min)
    return mode, n_cap, n_sup


# ------------------------------------------------------------------------------------------
# RK4 over the two halves
# ------------------------------------------------------------------------------------------


def _trig_grid(a: float, b: float, n: int, from_pi: bool = False):
    """sin and cos of phi at the nodes and mid-nodes of n uniform steps from a to b.

    Index 2k is node k, index 2k+1 the midpoint of step k.  With ``from_pi`` the arguments are
    distances psi = pi - phi to the pole phi = pi, and the returned cos is cos(phi) = -cos(psi).
    """
    t = np.linspace(a, b, 2 * n + 1)
    if from_pi:
        return np.sin(t).tolist(), (-np.cos(t)).tolist()
    return np.sin(t).tolist(), np.cos(t).tolist()


def _shoot(scene: Scene, x, n_div: int, plan):
    """Integrate both halves; return (residuals, extras) for unknowns x under a fixed plan."""
    mat = scene.material
    second = mat.second
    wfun = mat.w
    rho = scene.rho
    h_d = scene.h_d
    phi_c1, phi_c2, lam0, lampi, p = scene.unpack(x)
    mode, n_cap, n_sup = plan
    if mode == "half" and not (phi_c1 < HALF_PI < phi_c2):
        mode = "mid"  # an iterate left the plan; meet in the free region for this evaluation
    phi_m = meeting_point(mode, phi_c1, phi_c2)
    if not (0.0 < phi_c1 < phi_m < phi_c2 < PI) or lam0 <= 0.0 or lampi <= 0.0:
        raise FloatingPointError("unknowns outside their domain")

    # ---- upper half, cap [0, phi_c1]: states (lam, tau) -----------------------------------
    lam, tau, u, h, vol, ene = _cap(second, wfun, rho, h_d, phi_c1, n_cap, lam0)
    lam_c1, tau_c1 = lam, tau

    # ---- upper half, free [phi_c1, phi_m]: states (lam, tau, u, h) ------------------------
    lam_u, tau_u, u_u, h_u, vf, ef = _free(second, wfun, p, phi_c1, phi_m, n_div - n_cap,
                                           lam, tau, u, h)
    vol += vf
    ene += ef

    # ---- lower half, support [phi_c2, pi] from the pole: states (lam, u) ------------------
    lam, u, ene_s = _support(second, wfun, phi_c2, n_sup, lampi)
    ene += ene_s
    u_c2 = u
    # the volume integrand vanishes on the support (sin(tau) = 0)

    # ---- lower half, free [phi_m, phi_c2], integrated from phi_c2 down to phi_m -----------
    lam_l, tau_l, u_l, h_l, vf, ef = _free(second, wfun, p, phi_c2, phi_m, n_div - n_sup,
                                           lam, PI, u, 0.0)
    vol += vf
    ene += ef

    V = PI * vol
    E = 2.0 * PI * ene
    res = [lam_u - lam_l, u_u - u_l, tau_u - tau_l, h_u - h_l]
    if scene.volume:
        res.append((V - scene.V0) / scene.V0)
    extras = {
        "V": V,
        "E": E / (4.0 * PI),
        "F": p * PI * u_c2**2,
        "u_c2": u_c2,
        "p": p,
        "phi_match": phi_m,
        "lam_c1": lam_c1,
        "tau_c1": tau_c1,
    }
    return np.array(res), extras


def _cap(second, wfun, rho, h_d, phi_c1, n, lam0):
    """RK4 over the cap [0, phi_c1] from the pole: (lam, tau, u, h) at phi_c1 and the
    trapezoidal volume and energy sums there."""
    sin, cos = math.sin, math.cos
    inv_rho = 1.0 / rho
    vol = 0.0  # trapezoidal sums of pi u^2 lam sin(tau) and w sin(phi)
    ene = 0.0

    hs = phi_c1 / n
    S, C = _trig_grid(0.0, phi_c1, n)

    def f_cap(s, c, lam, tau):
        mu = -rho * sin(tau) / s
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        return ((w_m - lam * w_lm) * cos(tau) - (w_l - mu * w_lm) * c) / (w_ll * s), -lam * inv_rho

    # pole start (section 3.1): one step away from phi = 0, first-order Taylor values
    lam, tau = lam0, -lam0 * hs * inv_rho
    # The RK4 stages are written out in each region's loop rather than shared through a generic
    # stepper: with two math-module scalars per state a stepper over tuples or arrays costs
    # about twice as much per stage (module docstring), and this loop is the baseline's cost.
    # node 0 (the pole) contributes 0 to both integrals (sin(phi) = 0, u = 0)
    for k in range(1, n):
        s = S[2 * k]
        st = sin(tau)
        u = -rho * st
        vol += u * u * lam * st
        ene += wfun(lam, u / s) * s
        sm, cm, s1, c1 = S[2 * k + 1], C[2 * k + 1], S[2 * k + 2], C[2 * k + 2]
        hh = 0.5 * hs
        k1l, k1t = f_cap(s, C[2 * k], lam, tau)
        k2l, k2t = f_cap(sm, cm, lam + hh * k1l, tau + hh * k1t)
        k3l, k3t = f_cap(sm, cm, lam + hh * k2l, tau + hh * k2t)
        k4l, k4t = f_cap(s1, c1, lam + hs * k3l, tau + hs * k3t)
        lam += hs / 6.0 * (k1l + 2.0 * k2l + 2.0 * k3l + k4l)
        tau += hs / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
    st = sin(tau)
    u = -rho * st
    h = h_d + rho * (1.0 - cos(tau))
    end = 0.5 * (u * u * lam * st)
    vol = hs * (vol + end)
    ene = hs * (ene + 0.5 * wfun(lam, u / S[-1]) * S[-1])

    return lam, tau, u, h, vol, ene


def _support(second, wfun, phi_c2, n, lampi):
    """RK4 over the support [phi_c2, pi] from the pole: (lam, u) at phi_c2 and the energy sum."""
    sin = math.sin
    psi_c2 = PI - phi_c2
    hs = psi_c2 / n
    S, C = _trig_grid(0.0, psi_c2, n, from_pi=True)

    def f_sup(s, c, lam, u):
        mu = u / s
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        return (-(w_m - lam * w_lm) - (w_l - mu * w_lm) * c) / (w_ll * s), -lam

    lam, u = lampi, lampi * sin(hs)
    hn = -hs  # stepping in phi towards phi_c2
    ene_s = 0.0
    # RK4 stages written out as in _cap, for the same reason (the baseline's cost per stage)
    for k in range(1, n):
        s = S[2 * k]
        ene_s += wfun(lam, u / s) * s
        sm, cm, s1, c1 = S[2 * k + 1], C[2 * k + 1], S[2 * k + 2], C[2 * k + 2]
        hh = 0.5 * hn
        k1l, k1u = f_sup(s, C[2 * k], lam, u)
        k2l, k2u = f_sup(sm, cm, lam + hh * k1l, u + hh * k1u)
        k3l, k3u = f_sup(sm, cm, lam + hh * k2l, u + hh * k2u)
        k4l, k4u = f_sup(s1, c1, lam + hn * k3l, u + hn * k3u)
        lam += hn / 6.0 * (k1l + 2.0 * k2l + 2.0 * k3l + k4l)
        u += hn / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u)
    return lam, u, hs * (ene_s + 0.5 * wfun(lam, u / S[-1]) * S[-1])


def _free(second, wfun, p, a, b, n, lam, tau, u, h):
    """RK4 over the free region from a to b (b < a runs backward), n steps.

    Returns (lam, tau, u, h at b, volume sum, energy sum); the sums are the trapezoidal
    integrals over [min(a, b), max(a, b)] without the factors pi and 2 pi.
    """
    sin, cos = math.sin, math.cos
    hs = (b - a) / n
    S, C = _trig_grid(a, b, n)

    def f(s, c, lam, tau, u):
        mu = u / s
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        ct, st = cos(tau), sin(tau)
        return (
            ((w_m - lam * w_lm) * ct - (w_l - mu * w_lm) * c) / (w_ll * s),
            (lam * mu * p - w_m * st / s) / w_l,
            lam * ct,
            -lam * st,
        )

    vol = 0.0
    ene = 0.0
    hh = 0.5 * hs
    h6 = hs / 6.0
    for k in range(n):
        s = S[2 * k]
        st = sin(tau)
        wt = 0.5 if k == 0 else 1.0
        vol += wt * u * u * lam * st
        ene += wt * wfun(lam, u / s) * s
        sm, cm = S[2 * k + 1], C[2 * k + 1]
        k1l, k1t, k1u, k1h = f(s, C[2 * k], lam, tau, u)
        k2l, k2t, k2u, k2h = f(sm, cm, lam + hh * k1l, tau + hh * k1t, u + hh * k1u)
        k3l, k3t, k3u, k3h = f(sm, cm, lam + hh * k2l, tau + hh * k2t, u + hh * k2u)
        k4l, k4t, k4u, k4h = f(S[2 * k + 2], C[2 * k + 2], lam + hs * k3l, tau + hs * k3t, u + hs * k3u)
        lam += h6 * (k1l + 2.0 * k2l + 2.0 * k3l + k4l)
        tau += h6 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
        u += h6 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u)
        h += h6 * (k1h + 2.0 * k2h + 2.0 * k3h + k4h)
    st = sin(tau)
    s = S[-1]
    vol += 0.5 * u * u * lam * st
    ene += 0.5 * wfun(lam, u / s) * s
    step = abs(hs)
    return lam, tau, u, h, step * vol, step * ene


def _fd_step_forward(x):
    # forward differences of a smooth (fixed-grid) residual: h ~ sqrt(eps) relative
    return 1e-7 * np.maximum(np.abs(x), 0.1)


# ------------------------------------------------------------------------------------------
# public API
# ------------------------------------------------------------------------------------------


def first_contact_guess(material: Material, *, r0: float, rho: float, d_bar: float,
                        pressure: str = "volume") -> np.ndarray:
    """A starting guess for a small displacement d from the inflated sphere (3.28-3.31).

    The contact edges are the core's point-load guess
    (:func:`membrane_cli.core.sphere.first_contact_edges`), the pole stretches and the pressure
    those of the sphere.
    """
    phi_c1, phi_c2 = first_contact_edges(r0, rho, d_bar)
    x = [phi_c1, phi_c2, r0, r0]
    if pressure_mode(pressure) == "volume":
        x.append(float(material.inflation_pressure(r0)))
    return np.array(x)


def newton_solve(scene: Scene, x0, n_div, tol, max_iter, jac0):
    plan = _plan(x0, n_div)
    fun = lambda xx: _shoot(scene, xx, n_div, plan)  # noqa: E731
    x, R, ex, n_iter, J = newton_fd(fun, x0, tol=tol, max_iter=max_iter, fd_step=_fd_step_forward,
                                    jac0=jac0, what="RK4 shooting")
    plan2 = _plan(x, n_div)
    if plan2 != plan:  # step counts / meeting point drifted: once more with the right plan
        fun = lambda xx: _shoot(scene, xx, n_div, plan2)  # noqa: E731
        x, R, ex, n2, J = newton_fd(fun, x, tol=tol, max_iter=max_iter, fd_step=_fd_step_forward,
                                    jac0=J, what="RK4 shooting")
        n_iter += n2
    return x, R, ex, n_iter, J


def state_from(scene, pressure, x, R, ex, n_iter, J, method, n_div) -> ShootingState:
    phi_c1, phi_c2, lam0, lampi, p = scene.unpack(x)
    return ShootingState(
        r0=scene.r0, rho=scene.rho, d_bar=scene.d_bar, pressure=pressure,
        phi_c1=phi_c1, phi_c2=phi_c2, lam0=lam0, lampi=lampi, p=p,
        F=float(ex["F"]), E=float(ex["E"]), V=float(ex["V"]), p0=scene.p0,
        n_iter=n_iter, residual_norm=float(np.max(np.abs(R))),
        u_c2=float(ex["u_c2"]), phi_match=float(ex["phi_match"]), method=method, n_div=n_div,
        jac=J,
    )


#: largest d_bar solved directly from :func:`first_contact_guess`
_D_DIRECT = 0.02


def shooting_state(
    material: Material,
    *,
    r0: float,
    rho: float,
    d_bar: float,
    pressure: str = "volume",
    n_div: int = 5000,
    guess=None,
    tol: float = 1e-10,
    max_iter: int = 50,
) -> ShootingState:
    """Solve one indentation state by the thesis's RK4 multiple shooting (section 3.4).

    Parameters
    ----------
    material : Material
    r0, rho : float
        Inflated radius and indenter radius (R = 1).
    d_bar : float
        Indenter displacement d / (2 r0), 0 < d_bar < 1; the tip height is h_d = 2 r0 - d.
    pressure : ``"volume"`` (V = V0, p unknown) or ``"constant"`` (p = p0; alias ``"permeable"``)
    n_div : int
        RK4 divisions per half (the thesis used 5000).
    guess : None, array of x = (phi_c1, phi_c2, lam0, lampi[, p]) or a ShootingState
        None: :func:`first_contact_guess` for d_bar <= 0.02; beyond, a coarse continuation
        (:func:`shooting_path` at n_div <= 1000, steps <= 0.05) supplies the guess.  A state
        also passes its Jacobian to Newton.
    tol : float
        Newton stops when max |R_i| <= tol (R1-R4 absolute mismatches, R5 = (V - V0)/V0).

    Raises
    ------
    SolverError
        Newton did not converge.
    """
    pressure = pressure_mode(pressure)
    scene = Scene(material, float(r0), float(rho), float(d_bar), pressure == "volume")
    jac0 = None
    if guess is None and d_bar > _D_DIRECT:
        n_steps = max(2, int(math.ceil(d_bar / 0.05)))
        d_path = np.linspace(d_bar / n_steps, d_bar, n_steps)
        guess = shooting_path(material, r0=r0, rho=rho, d_bars=d_path, pressure=pressure,
                              n_div=min(int(n_div), 1000))[-1]  # its Jacobian serves at any n_div
    if guess is None:
        x0 = first_contact_guess(material, r0=r0, rho=rho, d_bar=d_bar, pressure=pressure)
    elif isinstance(guess, ShootingState):
        x0 = guess.x
        jac0 = guess.jac
        if x0.size != (5 if scene.volume else 4):
            x0 = x0[:4] if not scene.volume else np.append(x0, guess.p)
            jac0 = None
    else:
        x0 = np.asarray(guess, dtype=float)
    return _state_at(scene, pressure, x0, jac0, int(n_div), tol, max_iter)


def _state_at(scene, pressure, x0, jac0, n_div, tol, max_iter) -> ShootingState:
    x, R, ex, n_iter, J = newton_solve(scene, x0, n_div, tol, max_iter, jac0)
    return state_from(scene, pressure, x, R, ex, n_iter, J, "rk4", n_div)


def shooting_path(
    material: Material,
    *,
    r0: float,
    rho: float,
    d_bars: Sequence[float],
    pressure: str = "volume",
    n_div: int = 5000,
    tol: float = 1e-10,
    d_first: float = 2e-3,  # the first state is solved here (or at d_bars[0] if smaller)
    max_halvings: int = 8,
) -> list[ShootingState]:
    """Continuation in d from the inflated sphere (3.28-3.31); one state per requested d_bar.

    The first state is solved from :func:`first_contact_guess` at min(d_bars[0], d_first) and the
    path is marched through the requested values (ascending).  Each prediction is a linear
    extrapolation of x from the last two converged states (the first step from one state reuses
    its x).  A failed step is halved (at most ``max_halvings`` times in a row), as the thesis
    reduced the displacement step near failure.  Raises SolverError if a step cannot be made;
    its ``states`` attribute holds the requested states solved before the failure.
    """
    targets = [float(d) for d in d_bars]
    if any(b <= a for a, b in zip(targets, targets[1:])):
        raise ValueError(f"'d_bars' must be strictly increasing: {targets}")
    if not targets:
        return []
    pressure = pressure_mode(pressure)
    d0 = min(targets[0], d_first)
    hist: list[ShootingState] = [
        shooting_state(material, r0=r0, rho=rho, d_bar=d0, pressure=pressure, n_div=n_div, tol=tol)
    ]
    out: list[ShootingState] = []
    if targets[0] == d0:
        out.append(hist[0])
        targets = targets[1:]

    def predict(d):
        last = hist[-1]
        if len(hist) < 2:
            return last.x
        prev = hist[-2]
        return last.x + (d - last.d_bar) / (last.d_bar - prev.d_bar) * (last.x - prev.x)

    for target in targets:
        halvings = 0
        while hist[-1].d_bar < target:
            step_to = target
            while True:
                scene = Scene(material, float(r0), float(rho), float(step_to),
                               pressure == "volume")
                try:  # the last Jacobian is a good one for the next state
                    st = _state_at(scene, pressure, predict(step_to), hist[-1].jac, int(n_div),
                                   tol, 50)
                    break
                except SolverError as err:
                    halvings += 1
                    if halvings > max_halvings:
                        exc = SolverError(
                            f"continuation stopped at d_bar = {hist[-1].d_bar:.6g}: no state at "
                            f"d_bar = {step_to:.6g} after {max_halvings} step halvings ({err}); "
                            "near local failure lam0 rises almost vertically in d (Fig. 4.6)"
                        )
                        exc.states = out  # the requested states solved so far
                        raise exc from None
                    step_to = 0.5 * (hist[-1].d_bar + step_to)
            hist.append(st)
            halvings = 0
        out.append(hist[-1])
    return out


def contact_pressure_cap(material: Material, lam, mu, tau, phi, p, rho):
    """Contact pressure on the cap from 2.174 with tau' = -lam / rho (>= 0 in contact)."""
    w_l, w_m, *_ = material.second(lam, mu)
    return p - (w_m * np.sin(tau) / np.sin(phi) + w_l * (-lam / rho)) / (lam * mu)
