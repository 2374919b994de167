"""The thesis's RK4 shooting baseline and the independent DOP853 check (baselines/shooting, baselines/dop853)."""

from __future__ import annotations

import numpy as np
import pytest

from membrane_cli.baselines import dop853 as ic
from membrane_cli.core.materials import Varga
from membrane_cli.baselines.shooting import Scene, contact_pressure_cap, shooting_path, shooting_state
from membrane_cli.errors import SolverError

R0 = 1.5
KEYS = ("phi_c1_bar", "phi_c2_bar", "lambda_0_bar", "lambda_pi_bar", "p_bar", "F_bar",
        "E_over_AG", "V_over_V0")
# the two scenes of the brief: (J0, rho, d_bar, pressure)
SCENES = {"volume": (15.0, 0.5, 0.3, "volume"), "constant": (10.0, 0.1, 0.2, "constant")}


@pytest.fixture(scope="module")
def solved():
    """Baseline at n_div = 2000 reached by continuation, and the DOP853 state, per scene."""
    out = {}
    for name, (J0, rho, d_bar, pressure) in SCENES.items():
        m = Varga(J0)
        path = shooting_path(m, r0=R0, rho=rho, d_bars=np.linspace(0.05, d_bar, 4),
                             pressure=pressure, n_div=2000)
        base = path[-1]
        ref = ic.ivp_state(m, r0=R0, rho=rho, d_bar=d_bar, pressure=pressure, guess=base)
        out[name] = (m, base, ref)
    return out


def _diff(a, b):
    ra, rb = a.row(), b.row()
    return {k: ra[k] - rb[k] for k in KEYS}


def test_small_indentation_is_near_the_inflated_sphere():
    """At d_bar = 1e-3 both methods converge from the first-contact guess to a near-sphere."""
    m = Varga(15.0)
    base = shooting_state(m, r0=R0, rho=0.5, d_bar=1e-3)
    ref = ic.ivp_state(m, r0=R0, rho=0.5, d_bar=1e-3)
    w_sphere = float(m.w(R0, R0))  # E / (A G) of the inflated sphere
    for st in (base, ref):
        r = st.row()
        assert st.residual_norm <= 1e-10 and st.phi_match == pytest.approx(np.pi / 2)
        assert abs(r["p_bar"] - 1.0) < 1e-3
        assert abs(r["lambda_0_bar"] - 1.0) < 2e-3 and abs(r["lambda_pi_bar"] - 1.0) < 2e-3
        assert 0.0 < r["phi_c1_bar"] < 0.01 and 0.99 < r["phi_c2_bar"] < 1.0
        assert 0.0 < r["F_bar"] < 2e-3
        assert abs(r["E_over_AG"] / w_sphere - 1.0) < 1e-3
        assert abs(r["V_over_V0"] - 1.0) < 1e-10
    assert max(abs(v) for v in _diff(base, ref).values()) < 1e-7


def test_baseline_converges_at_second_order(solved):
    """RK4 + first-order pole start + trapezoidal volume: log error vs log n_div has slope 2."""
    m, base, ref = solved["volume"]
    J0, rho, d_bar, pressure = SCENES["volume"]
    ns = np.array([500, 1000, 2000, 4000])
    errs = {k: [] for k in ("lambda_0_bar", "p_bar", "F_bar", "E_over_AG")}
    for n in ns:
        st = shooting_state(m, r0=R0, rho=rho, d_bar=d_bar, n_div=int(n), guess=base)
        d = _diff(st, ref)
        for k in errs:
            errs[k].append(abs(d[k]))
    for k, e in errs.items():
        order = -np.polyfit(np.log(ns), np.log(e), 1)[0]
        # measured 2.00 for all four: the thesis's start lam(dphi) = lam0 is off by a dphi^2
        # and the trapezoidal V is O(dphi^2), so RK4's fourth order is not seen
        assert 1.8 < order < 2.3, (k, order, e)


# Leading error constants C of |baseline - ivp| = C / n_div^2, measured on n_div = 500 ... 20000
# (the slopes are 2.00; at constant pressure phi_c1, phi_c2 and F converge faster, ~n^-3.7, so
# their C over-estimate).  Tolerance at n_div = 20000: 3 C / n^2 plus 2e-11 for the Newton
# tolerances and the DOP853 reference's own error (~1e-11, from rtol 1e-10 ... 1e-13 runs).
C_ERR = {
    "volume": {"phi_c1_bar": 2.2e-3, "phi_c2_bar": 6.6e-3, "lambda_0_bar": 2.06, "lambda_pi_bar": 0.39,
               "p_bar": 9.8e-3, "F_bar": 9.6e-2, "E_over_AG": 3.5e-3, "V_over_V0": 0.0},
    "constant": {"phi_c1_bar": 5.9e-4, "phi_c2_bar": 1.4e-3, "lambda_0_bar": 95.8, "lambda_pi_bar": 0.33,
                 "p_bar": 0.0, "F_bar": 5.1e-3, "E_over_AG": 0.125, "V_over_V0": 2.7e-2},
}


@pytest.mark.parametrize("name", ["volume", "constant"])
def test_baseline_at_20000_agrees_with_ivp(solved, name):
    """n_div = 20000 baseline matches DOP853 within 3 C / n^2 + 2e-11 per output (C measured)."""
    m, base, ref = solved[name]
    J0, rho, d_bar, pressure = SCENES[name]
    n = 20000
    st = shooting_state(m, r0=R0, rho=rho, d_bar=d_bar, pressure=pressure, n_div=n, guess=base)
    d = _diff(st, ref)
    for k in KEYS:
        tol = 3.0 * C_ERR[name][k] / n**2 + 2e-11
        assert abs(d[k]) < tol, (k, d[k], tol)
    if name == "volume":  # and the values a reader would quote agree to 1e-9
        assert abs(d["F_bar"]) < 1e-9 and abs(d["p_bar"]) < 1e-9


@pytest.mark.parametrize("name", ["volume", "constant"])
def test_first_integral_on_ivp_solution(solved, name):
    """pi p u^2 - 2 pi w_l sin(phi) sin(tau) is constant = F in the free region (docs/formulation.md)."""
    m, base, ref = solved[name]
    prof = ic.ivp_profile(m, ref)
    free = prof["region"] == 2
    lam, mu, phi, tau, u = (prof[k][free] for k in ("lam", "mu", "phi", "tau", "u"))
    w_l = m.second(lam, mu)[0]
    first = np.pi * ref.p * u**2 - 2.0 * np.pi * w_l * np.sin(phi) * np.sin(tau)
    assert np.max(np.abs(first - ref.F)) / ref.F < 1e-9


@pytest.mark.parametrize("name", ["volume", "constant"])
def test_cap_contact_pressure_is_positive(solved, name):
    """The contact pressure on the cap (2.174 with tau' = -lam/rho) is > 0: the cap pushes."""
    m, base, ref = solved[name]
    prof = ic.ivp_profile(m, ref)
    cap = prof["region"] == 1
    p_c = contact_pressure_cap(m, prof["lam"][cap], prof["mu"][cap], prof["tau"][cap],
                               prof["phi"][cap], ref.p, ref.rho)
    assert np.all(p_c > 0.0) and np.all(prof["tau"][cap] < 0.0)


def test_volume_constraint_on_ivp_state(solved):
    """The volume-controlled DOP853 state keeps V = V0 to 1e-10; the permeable one loses volume."""
    assert abs(solved["volume"][2].V / solved["volume"][2].V0 - 1.0) < 1e-10
    assert solved["constant"][2].V / solved["constant"][2].V0 < 0.9
    assert solved["constant"][2].p == solved["constant"][2].p0


def test_pole_series_start_error():
    """The second-order pole series: start error ~ delta^4, below 1e-10 at delta = 1e-3."""
    from scipy.integrate import solve_ivp

    m = Varga(15.0)
    lam0, lampi, rho, p = 1.6, 1.3, 0.5, 0.75
    cap, _, sup, _ = ic.rhs(m, rho, p)
    deltas = np.array([1e-2, 3e-3, 1e-3])
    errs = []
    for delta in deltas:
        a = solve_ivp(cap, (1e-4, delta), ic.cap_start(m, lam0, rho, 1e-4), method="DOP853",
                      rtol=1e-13, atol=1e-16).y[:, -1]
        b = solve_ivp(sup, (1e-4, delta), ic.support_start(m, lampi, 1e-4), method="DOP853",
                      rtol=1e-13, atol=1e-16).y[:, -1]
        errs.append(max(np.max(np.abs(a - ic.cap_start(m, lam0, rho, delta))),
                        np.max(np.abs(b - ic.support_start(m, lampi, delta)))))
    assert errs[-1] < 1e-10
    order = np.polyfit(np.log(deltas), np.log(errs), 1)[0]
    assert order > 3.5, (order, errs)  # a wrong phi^2 coefficient would leave delta^2


def test_meeting_point_does_not_change_the_solution(solved):
    """Matching at the middle of the free region instead of pi/2 leaves the DOP853 root a root."""
    m, base, ref = solved["volume"]
    J0, rho, d_bar, _ = SCENES["volume"]
    scene = Scene(m, R0, rho, d_bar, True)
    R_half, ex_half = ic._ivp_shoot(scene, ref.x, "half", 1e-12, 1e-13)
    R_mid, ex_mid = ic._ivp_shoot(scene, ref.x, "mid", 1e-12, 1e-13)
    assert ex_mid["phi_match"] != ex_half["phi_match"]
    assert np.max(np.abs(R_mid)) < 1e-10


def test_newton_failure_raises_solver_error():
    """A hopeless guess or too few iterations raise SolverError with a message, not a traceback."""
    m = Varga(15.0)
    with pytest.raises(SolverError, match="did not converge"):
        shooting_state(m, r0=R0, rho=0.5, d_bar=1e-2, n_div=500, max_iter=1)
    with pytest.raises(SolverError, match="starting guess"):
        shooting_state(m, r0=R0, rho=0.5, d_bar=0.3, n_div=500, guess=[-0.1, 2.0, 1.5, 1.5, 0.7])
