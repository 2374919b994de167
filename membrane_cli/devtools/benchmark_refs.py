"""References of the work-precision study: what the errors of :mod:`.benchmark` are measured against.

Single states: the DOP853 shooting of :mod:`membrane_cli.baselines.dop853` (rtol 1e-12, Newton to
max |R| <= 1e-11), started from the tightest collocation state perturbed by 1e-6, and confirmed
by that collocation state and by the baseline at its finest n_div.  Scene b_shank: the shank
contact displacement of the core's reference run, confirmed by a DOP853 secant location from
the finest baseline run's bracket.
"""

from __future__ import annotations

import math

import numpy as np

from membrane_cli.devtools.benchmark_points import QUANTITIES, SHOOT_NDIV, Point, Scene, errors


def x_of(row: dict, pressure: str) -> np.ndarray:
    """Shooting unknowns (phi_c1, phi_c2, lam0, lampi[, p]) of a table row."""
    x = [row["phi_c1_bar"] * math.pi, row["phi_c2_bar"] * math.pi, row["lambda_0"], row["lambda_pi"]]
    if pressure == "volume":
        x.append(row["p"])
    return np.array(x)


def single_reference(scene: Scene, tight: Point, log) -> tuple[dict, list[dict]]:
    """Reference row: the DOP853 shooting (rtol 1e-12, Newton to max |R| <= 1e-11), started from the tightest collocation state with its unknowns perturbed by 1e-6 so
    that Newton has to converge on its own; confirmation rows: that collocation state and the
    baseline at its finest n_div against the reference."""
    from membrane_cli.baselines.dop853 import ivp_state
    from membrane_cli.baselines.shooting import shooting_state

    m = scene.material()
    kw = dict(r0=scene.r0, rho=scene.rho, d_bar=scene.d_bar, pressure=scene.pressure)
    x0 = x_of(tight.row, scene.pressure)
    iv = ivp_state(m, guess=x0 * (1.0 + 1e-6), **kw)
    ref = iv.row()
    confirm = [{"scene": scene.key, "check": f"collocation tol {tight.value:g}",
                **errors(tight.row, ref)}]
    n = SHOOT_NDIV[-1]
    try:
        st = shooting_state(m, n_div=n, guess=x0, **kw)
        confirm.append({"scene": scene.key, "check": f"shooting n_div {n}", **errors(st.row(), ref)})
    except Exception as exc:
        confirm.append({"scene": scene.key, "check": f"shooting n_div {n} failed: {exc}"[:120]})
    for c in confirm:
        log(f"  reference (DOP853) {scene.key} vs {c['check']}: "
            + ", ".join(f"{q} {c[q]:.1e}" for q in QUANTITIES if q in c))
    return ref, confirm



def ivp_locate_shank(scene: Scene, d_lo: float, d_hi: float, x_lo, x_hi, log) -> float:
    """Shank contact (tau_c1 = -pi/2) located by the secant method with DOP853 shooting states."""
    from membrane_cli.baselines.dop853 import ivp_profile, ivp_state

    m = scene.material()

    def g(d, x):
        st = ivp_state(m, r0=scene.r0, rho=scene.rho, d_bar=d, pressure=scene.pressure, guess=x)
        prof = ivp_profile(m, st, n=3)
        tau_c1 = prof["tau"][prof["region"] == 1][-1]
        return tau_c1 + math.pi / 2.0, st.x

    ga, xa = g(d_lo, x_lo)
    gb, xb = g(d_hi, x_hi)
    a, b = d_lo, d_hi
    for _ in range(30):
        if gb == ga:
            break
        c = b - gb * (b - a) / (gb - ga)
        xc = xb + (c - b) / (b - a) * (xb - xa)
        gc, xc = g(c, xc)
        a, ga, xa, b, gb, xb = b, gb, xb, c, gc, xc
        if abs(gc) < 1e-13 or abs(b - a) < 1e-14:
            break
    return b



def confirm_shank(scene: Scene, ref: Point, pts: list[Point], log) -> list[dict]:
    """The shank-contact displacement by DOP853 secant from the finest baseline run's bracket."""
    from membrane_cli.baselines.shooting_path import run_indentation_shooting

    base = [p for p in pts if p.method == "shooting" and p.stop == "shank_contact"]
    if not base:
        return [{"scene": scene.key, "check": "ivp: no baseline run reached shank contact"}]
    n = int(max(p.value for p in base))
    res = run_indentation_shooting(scene.material(), r0=scene.r0, rho=scene.rho,
                                   pressure=scene.pressure, n_div=n)
    rows = [r for r in res.rows if r.get("continuation") == "shooting"]
    hi = rows[-1]
    lo = max((r for r in rows if r["d_bar"] < hi["d_bar"] - 1e-4), key=lambda r: r["d_bar"])
    try:
        d = ivp_locate_shank(scene, lo["d_bar"], hi["d_bar"], x_of(lo, scene.pressure),
                             x_of(hi, scene.pressure), log)
    except Exception as exc:
        return [{"scene": scene.key, "check": f"ivp shank location failed: {exc}"[:120]}]
    log(f"  shank contact by DOP853 secant: {d!r} (reference {ref.d_stop!r}, "
        f"difference {abs(d - ref.d_stop):.1e})")
    return [{"scene": scene.key, "check": "ivp DOP853 secant on tau_c1 = -pi/2",
             "stop": "shank_contact", "d_stop": d}]
