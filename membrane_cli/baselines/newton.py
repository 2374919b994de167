"""Newton-Raphson with a finite-difference Jacobian (thesis 3.27), for the shooting baselines.

Shared by the RK4 baseline (:mod:`membrane_cli.baselines.shooting`) and the DOP853 reference
(:mod:`membrane_cli.baselines.dop853`): both shoot over the unknowns x = (phi_c1, phi_c2, lam0,
lampi[, p]) and differ only in the integrator behind ``fun``.  The tension-field reference
(:mod:`membrane_cli.baselines.tension_field`), with the zone edges among its unknowns, keeps its
own damping but takes :func:`evaluate` and :func:`fd_jacobian` from here.
"""

from __future__ import annotations

import math

import numpy as np

from membrane_cli.errors import SolverError

PI = math.pi


def damp_step(x, dx) -> float:
    """Largest t <= 1 keeping 0 < phi_c1 < phi_c2 < pi, each at most halfway to its bound."""
    t = 1.0
    a, b = x[0], x[1]
    if dx[0] < 0.0:
        t = min(t, 0.5 * a / -dx[0])
    if dx[1] > 0.0:
        t = min(t, 0.5 * (PI - b) / dx[1])
    gap_rate = dx[0] - dx[1]
    if gap_rate > 0.0:
        t = min(t, 0.5 * (b - a) / gap_rate)
    for i in (2, 3):  # stretches stay positive
        if dx[i] < 0.0:
            t = min(t, 0.5 * x[i] / -dx[i])
    return t


def evaluate(fun, x):
    """(R, extras) of ``fun`` at x, or (None, None) where the residual is undefined."""
    try:
        with np.errstate(all="raise"):
            R, ex = fun(x)
    except (FloatingPointError, ZeroDivisionError, ValueError, OverflowError):
        return None, None
    if not np.all(np.isfinite(R)):
        return None, None
    return R, ex


def fd_jacobian(fun, x, R, fd_step, *, central: bool, what: str) -> np.ndarray:
    """Finite-difference Jacobian of ``fun`` at x (residual R there): central or forward
    differences, one-sided the other way next to a bound where the residual is undefined."""
    hs = fd_step(x)
    J = np.empty((R.size, x.size))
    for j in range(x.size):
        xp = x.copy()
        xp[j] += hs[j]
        Rp, _ = evaluate(fun, xp)
        if central:
            xm = x.copy()
            xm[j] -= hs[j]
            Rm, _ = evaluate(fun, xm)
            if Rp is None or Rm is None:
                raise SolverError(f"{what}: residual undefined next to x = {x.tolist()}")
            J[:, j] = (Rp - Rm) / (2.0 * hs[j])
        elif Rp is None:
            xp[j] -= 2.0 * hs[j]  # one-sided the other way near a bound
            Rp, _ = evaluate(fun, xp)
            if Rp is None:
                raise SolverError(f"{what}: residual undefined next to x = {x.tolist()}")
            J[:, j] = (R - Rp) / hs[j]
        else:
            J[:, j] = (Rp - R) / hs[j]
    return J


def _line_search(fun, x, dx, norm: float, tol: float):
    """Damped step along dx, halved until the residual is defined and smaller (12 tries).
    Returns (x, R, extras, max |R|, t), or None when no step reduces the residual."""
    t = damp_step(x, dx)
    for _ in range(12):
        xn = x + t * dx
        Rn, exn = evaluate(fun, xn)
        if Rn is not None:
            nn = float(np.max(np.abs(Rn)))
            if nn < norm or nn <= tol:
                return xn, Rn, exn, nn, t
        t *= 0.5
    return None


def newton_fd(fun, x0, *, tol: float, max_iter: int, fd_step, central: bool = False,
              jac0: np.ndarray | None = None, what: str = "shooting"):
    """Damped Newton with a finite-difference Jacobian, kept while it contracts well.

    ``fun(x) -> (residual array, extras)``; it may raise ``FloatingPointError`` / return
    non-finite values for infeasible x (the step is then halved).  ``fd_step(x) -> array`` of
    difference steps.  Returns (x, R, extras, n_iter, J).  Raises SolverError.
    """
    x = np.array(x0, dtype=float)
    R, ex = evaluate(fun, x)
    if R is None:
        raise SolverError(f"{what}: the starting guess gives no solution of the initial-value problems "
                          f"(x = {x.tolist()}); start closer, e.g. by continuation in d")
    norm = float(np.max(np.abs(R)))
    J = jac0 if (jac0 is not None and jac0.shape == (R.size, x.size)) else None
    fresh = False
    n_iter = 0
    while norm > tol:
        if n_iter >= max_iter:
            raise SolverError(f"{what}: Newton did not converge in {max_iter} iterations "
                              f"(max |residual| = {norm:.3e} > tol = {tol:.1e}); "
                              "reduce the displacement step or improve the guess")
        if J is None:
            J = fd_jacobian(fun, x, R, fd_step, central=central, what=what)
            fresh = True
        try:
            dx = np.linalg.solve(J, -R)
        except np.linalg.LinAlgError:
            raise SolverError(f"{what}: singular Jacobian at x = {x.tolist()}") from None
        step = _line_search(fun, x, dx, norm, tol)
        n_iter += 1
        if step is None:
            if not fresh:  # a stale Jacobian: refresh and try again
                J = None
                continue
            raise SolverError(f"{what}: Newton stalled at max |residual| = {norm:.3e} "
                              f"(x = {x.tolist()}); no step reduces it")
        xn, Rn, exn, nn, t = step
        contraction = nn / norm if norm > 0 else 0.0
        x, R, ex, norm = xn, Rn, exn, nn
        if contraction > 0.1 or t < 1.0:
            J = None  # slow progress: recompute the Jacobian (plain Newton)
        fresh = False
    if J is None:
        J = fd_jacobian(fun, x, R, fd_step, central=central, what=what)
    return x, R, ex, n_iter, J
