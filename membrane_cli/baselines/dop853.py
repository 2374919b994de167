"""An independent high-accuracy integration of the shooting formulation, to check the cores.

The same two-halves shooting problem as :mod:`membrane_cli.baselines.shooting` (section 3.4 of the
thesis), but each region is integrated adaptively with ``scipy.integrate.solve_ivp`` (DOP853,
rtol 1e-12, atol 1e-13), the poles are started from a Taylor series, and volume and energy are
quadrature states of the integration rather than trapezoidal sums.  Nothing here is shared with
the ``solve_bvp`` core (:mod:`membrane_cli.core.model`) except the material functions.

Symbols are those of :mod:`membrane_cli.core` (lam, mu, tau, u, h, p, rho, h_d, phi_c1, phi_c2,
lam0, lampi; equations 2.173, 2.174, 2.179, 2.180, 2.187).

Regions and states
------------------
=========================  ===========================  ========================================
region                     independent variable         states
=========================  ===========================  ========================================
cap [0, phi_c1]            phi from delta               lam, tau, V, E  (u = -rho sin tau,
                                                        h = h_d + rho (1 - cos tau), exact)
free, upper                phi, phi_c1 -> phi_m         lam, tau, u, h, V, E
support [phi_c2, pi]       psi = pi - phi from delta    lam, mu, E  (tau = pi, h = 0, V' = 0)
free, lower                psi, pi - phi_c2 -> pi-phi_m lam, tau, u, h, V, E
=========================  ===========================  ========================================

The lower half runs in psi = pi - phi, so sin(phi) = sin(psi) is exact near the pole (docs/formulation.md),
and carries mu (not u) on the support, dmu/dpsi = (lam - mu cos psi) / sin psi (2.172 with
cos tau = -1), because u = mu sin(psi) would divide the absolute error of u by a small number.
On the cap mu = -rho sin(tau) / sin(phi) has the relative accuracy of tau; tau gets a tiny atol.
V' = pi u^2 lam sin(tau), E' = 2 pi w sin(phi) (per unit psi on the lower half, both positive).

Pole series (derived here; the thesis's 3.1 keeps only the first-order terms)
-----------------------------------------------------------------------------
Near a pole where tau = t1 phi + t3 phi^3 (t1 = -lam0 / rho on the cap; at phi = pi in psi the
membrane is flat, t1 = 0) write lam = l0 + a phi^2, mu = l0 + m phi^2.  Integrating
u' = lam cos tau gives u = l0 phi + (a - l0 t1^2 / 2) phi^3 / 3, hence

    m = a / 3 + l0 (1 - t1^2) / 6.

Expanding 2.173 to O(phi^2) at lam = mu = l0 (where w_m = w_l, w_mm = w_ll for an isotropic w)
gives 2 a w_ll = -a w_ll + m w_ll + (w_l - l0 w_lm)(1 - t1^2) / 2, i.e.

    a = (1 - t1^2) (3 (w_l - l0 w_lm) + l0 w_ll) / (16 w_ll),

evaluated at (l0, l0).  (The inflated sphere, t1 = 1, gives a = 0 as it must.)  On the cap
tau' = -lam / rho gives t3 = -a / (3 rho).  The series are even in phi for lam, mu and odd for
tau, u, so truncating them leaves O(delta^4) errors in lam, mu and O(delta^5) in tau, u.
Integrals: V(delta) = pi l0^3 t1 delta^4 / 4 (+ O(delta^6)) and
E(delta) = 2 pi (w0 delta^2 / 2 + (w_l (a + m) - w0 / 6) delta^4 / 4) (+ O(delta^6)).
The integration starts at delta = min(1e-4, phi_c1 / 100) (and the same in psi); the start error
is then ~1e-16.  ``tests/test_shooting.py`` checks that starting at delta = 1e-3 agrees with a
start at 1e-4 integrated to 1e-3 to better than 1e-10.

Newton
------
Unknowns and residuals (lam, u, tau, h mismatch at the meeting point, (V - V0)/V0) are those of
the baseline; only the starting x is taken from a guess.  The Jacobian is this module's own,
by central differences with steps 1e-4 max(|x_j|, 0.1): that balances the O(h^2) truncation
against the ~1e-13 noise of the adaptive integration (both ~1e-8 relative), plenty for Newton.
One residual evaluation takes ~10 ms, so the 10 extra evaluations cost nothing worth saving.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from membrane_cli.core.materials import Material
from .newton import newton_fd
from .shooting import (
    PI,
    Scene,
    ShootingState,
    meeting_mode,
    meeting_point,
    pressure_mode,
    shooting_state,
    state_from,
)

HALF_PI = 0.5 * PI


def pole_series(material: Material, l0: float, t1: float, rho: float | None = None):
    """Second-order pole coefficients: returns (a, m, t3) of lam = l0 + a phi^2,
    mu = l0 + m phi^2, tau = t1 phi + t3 phi^3 (t3 only on the cap, else 0)."""
    w_l, w_m, w_ll, w_lm, w_mm = material.second(l0, l0)
    q = 1.0 - t1 * t1
    a = q * (3.0 * (w_l - l0 * w_lm) + l0 * w_ll) / (16.0 * w_ll)
    m = a / 3.0 + l0 * q / 6.0
    t3 = -a / (3.0 * rho) if rho is not None else 0.0
    return float(a), float(m), float(t3)


def _energy_start(material, l0, a, m, delta):
    w0 = float(material.w(l0, l0))
    w_l = float(material.second(l0, l0)[0])
    return 2.0 * PI * (0.5 * w0 * delta**2 + 0.25 * (w_l * (a + m) - w0 / 6.0) * delta**4)


def cap_start(material, lam0, rho, delta):
    """(lam, tau, V, E) at phi = delta on the cap from the pole series."""
    t1 = -lam0 / rho
    a, m, t3 = pole_series(material, lam0, t1, rho)
    lam = lam0 + a * delta**2
    tau = t1 * delta + t3 * delta**3
    V = PI * lam0**3 * t1 * delta**4 / 4.0
    return [lam, tau, V, _energy_start(material, lam0, a, m, delta)]


def support_start(material, lampi, delta):
    """(lam, mu, E) at psi = pi - phi = delta on the support from the pole series."""
    a, m, _ = pole_series(material, lampi, 0.0)
    return [lampi + a * delta**2, lampi + m * delta**2, _energy_start(material, lampi, a, m, delta)]


def rhs(material: Material, rho: float, p: float):
    """Right-hand sides of the four regions' initial-value problems at pressure ``p``:
    ``(cap, free, support_psi, free_psi)`` (table in the module docstring).  Also used by
    :mod:`membrane_cli.baselines.tension_field` for its taut regions."""
    second = material.second
    wfun = material.w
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

    def free(phi, y):
        lam, tau, u = float(y[0]), float(y[1]), float(y[2])
        s, c = sin(phi), cos(phi)
        mu = u / s
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        ct, st = cos(tau), sin(tau)
        return [
            ((w_m - lam * w_lm) * ct - (w_l - mu * w_lm) * c) / (w_ll * s),
            (lam * mu * p - w_m * st / s) / w_l,
            lam * ct,
            -lam * st,
            PI * u * u * lam * st,
            two_pi * wfun(lam, mu) * s,
        ]

    def support_psi(psi, y):
        lam, mu = float(y[0]), float(y[1])
        s, c = sin(psi), cos(psi)  # sin(phi) = sin(psi), cos(phi) = -cos(psi)
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        dl = ((w_m - lam * w_lm) - (w_l - mu * w_lm) * c) / (w_ll * s)
        return [dl, (lam - mu * c) / s, two_pi * wfun(lam, mu) * s]

    def free_psi(psi, y):
        lam, tau, u = float(y[0]), float(y[1]), float(y[2])
        s, c = sin(psi), -cos(psi)  # c = cos(phi)
        mu = u / s
        w_l, w_m, w_ll, w_lm, _ = second(lam, mu)
        ct, st = cos(tau), sin(tau)
        return [
            -((w_m - lam * w_lm) * ct - (w_l - mu * w_lm) * c) / (w_ll * s),
            -(lam * mu * p - w_m * st / s) / w_l,
            -lam * ct,
            lam * st,
            PI * u * u * lam * st,
            two_pi * wfun(lam, mu) * s,
        ]

    return cap, free, support_psi, free_psi


def _solve(f, span, y0, rtol, atol, dense):
    sol = solve_ivp(f, span, y0, method="DOP853", rtol=rtol, atol=atol, dense_output=dense)
    if sol.status != 0:
        raise FloatingPointError(sol.message)
    return sol


def _ivp_shoot(scene: Scene, x, mode: str, rtol: float, atol: float, dense: bool = False):
    """Integrate both halves adaptively; return (residuals, extras)."""
    mat = scene.material
    rho = scene.rho
    phi_c1, phi_c2, lam0, lampi, p = scene.unpack(x)
    if mode == "half" and not (phi_c1 < HALF_PI < phi_c2):
        mode = "mid"
    phi_m = meeting_point(mode, phi_c1, phi_c2)
    if not (0.0 < phi_c1 < phi_m < phi_c2 < PI) or lam0 <= 0.0 or lampi <= 0.0:
        raise FloatingPointError("unknowns outside their domain")
    cap, free, support_psi, free_psi = rhs(mat, rho, p)
    psi_c2, psi_m = PI - phi_c2, PI - phi_m

    # upper half
    d1 = min(1e-4, 0.01 * phi_c1)
    at_cap = [atol, atol * 1e-3, atol, atol]  # tau ~ phi near the pole: keep its relative accuracy
    s1 = _solve(cap, (d1, phi_c1), cap_start(mat, lam0, rho, d1), rtol, at_cap, dense)
    lam, tau, V1, E1 = s1.y[:, -1]
    u = -rho * math.sin(tau)
    h = scene.h_d + rho * (1.0 - math.cos(tau))
    s2 = _solve(free, (phi_c1, phi_m), [lam, tau, u, h, V1, E1], rtol, atol, dense)
    lam_u, tau_u, u_u, h_u, V_u, E_u = s2.y[:, -1]

    # lower half, in psi = pi - phi
    d2 = min(1e-4, 0.01 * psi_c2)
    s3 = _solve(support_psi, (d2, psi_c2), support_start(mat, lampi, d2), rtol, atol, dense)
    lam, mu, E3 = s3.y[:, -1]
    u_c2 = mu * math.sin(psi_c2)
    s4 = _solve(free_psi, (psi_c2, psi_m), [lam, PI, u_c2, 0.0, 0.0, E3], rtol, atol, dense)
    lam_l, tau_l, u_l, h_l, V_l, E_l = s4.y[:, -1]

    V = V_u + V_l
    E = E_u + E_l
    res = [lam_u - lam_l, u_u - u_l, tau_u - tau_l, h_u - h_l]
    if scene.volume:
        res.append((V - scene.V0) / scene.V0)
    extras = {"V": V, "E": E / (4.0 * PI), "F": p * PI * u_c2**2, "u_c2": u_c2, "p": p,
              "phi_match": phi_m}
    if dense:
        extras["solutions"] = (s1, s2, s3, s4)
    return np.array(res), extras


def _fd_step_central(x):
    return 1e-4 * np.maximum(np.abs(x), 0.1)


def ivp_state(
    material: Material,
    *,
    r0: float,
    rho: float,
    d_bar: float,
    pressure: str = "volume",
    guess=None,
    rtol: float = 1e-12,
    atol: float = 1e-13,
    tol: float = 1e-11,
    max_iter: int = 30,
) -> ShootingState:
    """Solve one state by adaptive (DOP853) two-halves shooting; ``method == "ivp"``.

    ``guess``: None (a baseline :func:`shooting_state` at n_div = 2000 is solved first), an array
    x = (phi_c1, phi_c2, lam0, lampi[, p]) or a ShootingState (only its x is used).
    ``tol`` bounds max |R_i| as in the baseline; the residual noise of the integration at
    rtol = 1e-12 is ~1e-13.  ``n_div`` of the result is None.  Raises SolverError.
    """
    pressure = pressure_mode(pressure)
    scene = Scene(material, float(r0), float(rho), float(d_bar), pressure == "volume")
    if guess is None:
        guess = shooting_state(material, r0=r0, rho=rho, d_bar=d_bar, pressure=pressure,
                               n_div=2000)
    if isinstance(guess, ShootingState):
        x0 = guess.x
    else:
        x0 = np.asarray(guess, dtype=float)
    mode = meeting_mode(float(x0[0]), float(x0[1]))
    fun = lambda xx: _ivp_shoot(scene, xx, mode, rtol, atol)  # noqa: E731
    x, R, ex, n_iter, J = newton_fd(fun, x0, tol=tol, max_iter=max_iter, fd_step=_fd_step_central,
                                    central=True, jac0=None, what="DOP853 shooting")
    return state_from(scene, pressure, x, R, ex, n_iter, J, "ivp", None)


def ivp_profile(material: Material, state: ShootingState, *, n: int = 200, rtol: float = 1e-12,
                atol: float = 1e-13) -> dict[str, np.ndarray]:
    """Meridian of a state on ``n`` points per region (dense output of the same integration).

    Returns arrays ``phi, lam, mu, tau, u, h`` and ``region`` (1 cap, 2 free, 3 support), in
    increasing phi; the free region appears twice (upper and lower half) only at the meeting point.
    """
    scene = Scene(material, state.r0, state.rho, state.d_bar, state.pressure == "volume")
    mode = "half" if state.phi_match == HALF_PI else "mid"
    _, ex = _ivp_shoot(scene, state.x, mode, rtol, atol, dense=True)
    s1, s2, s3, s4 = ex["solutions"]
    rho, h_d = state.rho, state.h_d
    out = {k: [] for k in ("phi", "lam", "mu", "tau", "u", "h", "region")}

    def put(phi, lam, mu, tau, u, h, reg):
        for k, v in zip(("phi", "lam", "mu", "tau", "u", "h"), (phi, lam, mu, tau, u, h)):
            out[k].append(np.asarray(v, float) * np.ones_like(phi))
        out["region"].append(np.full(phi.shape, reg))

    phi = np.linspace(s1.t[0], s1.t[-1], n)
    lam, tau = s1.sol(phi)[:2]
    u = -rho * np.sin(tau)
    put(phi, lam, u / np.sin(phi), tau, u, h_d + rho * (1.0 - np.cos(tau)), 1)
    phi = np.linspace(s2.t[0], s2.t[-1], n)
    lam, tau, u, h = s2.sol(phi)[:4]
    put(phi, lam, u / np.sin(phi), tau, u, h, 2)
    psi = np.linspace(s4.t[-1], s4.t[0], n)
    lam, tau, u, h = s4.sol(psi)[:4]
    put(PI - psi, lam, u / np.sin(psi), tau, u, h, 2)
    psi = np.linspace(s3.t[-1], s3.t[0], n)
    lam, mu = s3.sol(psi)[:2]
    put(PI - psi, lam, mu, PI, mu * np.sin(psi), 0.0, 3)
    return {k: np.concatenate(v) for k, v in out.items()}
