"""Tension-field (hoop-wrinkled) zone: relaxed materials, zone-model Jacobians, identities of
converged wrinkled states, an independent shooting check (docs/formulation.md, "Past wrinkling")."""

import math

import numpy as np
import pytest
from scipy.integrate._bvp import estimate_bc_jac, estimate_fun_jac

from membrane_cli.core.bvp import WRINKLED, regions_at, solve_state
from membrane_cli.core.measures import measure, profile
from membrane_cli.core.continuation import Continuation, full_params
from membrane_cli.core.sphere import sphere_guess
from membrane_cli.core.materials import NeoHookean, Varga
from membrane_cli.core.model import LAYOUT3, LAYOUT4, Problem
from membrane_cli.core.wrinkling import zone_guess

MATERIALS = [Varga(5.0), Varga(15.0), Varga(1.3), NeoHookean()]
#: the issue's example: wrinkles at d/(2 r0) = 0.2488857 next to the indenter (volume control)
EX = dict(J0=5.0, rho=0.2, r0=1.05)
D_ONSET = 0.2488857
TOL_FD = 1e-8


def _fd(f, x, h=1e-6):
    return (f(x + h) - f(x - h)) / (2 * h)


@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: f"{m.name}")
def test_natural_width_zeroes_the_hoop_tension(mat):
    """mu*(lam) solves w_mu(lam, mu*) = 0 (closed forms: Varga J0/(J0-1+lam), neo-Hookean lam^-1/2)."""
    lam = np.array([0.7, 1.0, 1.3, 2.2, 4.0])
    m = mat.mu_star(lam)
    w_m = mat.tensions(lam, m)[1]
    assert np.max(np.abs(w_m)) < 1e-13
    expected = mat.J0 / (mat.J0 - 1 + lam) if isinstance(mat, Varga) else lam**-0.5
    np.testing.assert_allclose(m, expected, rtol=1e-15)
    # the hoop tension is compressive exactly below the natural width (w_mm > 0)
    assert np.all(mat.tensions(lam, 0.99 * m)[1] < 0) and np.all(mat.tensions(lam, 1.01 * m)[1] > 0)


@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: f"{m.name}")
def test_relaxed_tensions_match_finite_differences(mat):
    """N1 = dw*/dlam, N1', N1'' and mu*', mu*'' agree with central differences."""
    lam = np.array([0.8, 1.2, 1.7, 3.0])
    N1, N1p, N1pp = mat.relaxed(lam)
    np.testing.assert_allclose(N1, _fd(mat.w_relaxed, lam), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(N1p, _fd(lambda x: mat.relaxed(x)[0], lam), rtol=1e-7)
    np.testing.assert_allclose(N1pp, _fd(lambda x: mat.relaxed(x)[1], lam), rtol=1e-6)
    m, m1, m2 = mat.mu_star_derivatives(lam)
    np.testing.assert_allclose(m1, _fd(mat.mu_star, lam), rtol=1e-8)
    np.testing.assert_allclose(m2, _fd(lambda x: mat.mu_star_derivatives(x)[1], lam), rtol=1e-6)
    # N1 is the taut meridional tension at the natural width
    np.testing.assert_allclose(N1, mat.tensions(lam, m)[0], rtol=1e-14)


@pytest.mark.parametrize("mat", MATERIALS, ids=lambda m: f"{m.name}")
def test_relaxed_energy_is_the_minimum_over_the_hoop_stretch(mat):
    """w*(lam) = min over mu of w(lam, mu) (Pipkin's relaxation never raises the energy)."""
    lam = np.linspace(0.7, 3.0, 9)[:, None]
    mu = np.linspace(0.3, 3.0, 4000)[None, :]
    w = mat.w(lam, mu)
    assert np.all(w >= mat.w_relaxed(lam) - 1e-13)
    assert np.max(np.abs(w.min(axis=1) - mat.w_relaxed(lam[:, 0]))) < 1e-5  # grid resolution


def _random_wrinkled_guess(pr, seed=1, m=23):
    """A perturbed guess of the wrinkled layout: taut states copied into zone and outer part."""
    base = Problem(pr.material, pr.r0, pr.rho, shank=pr.shank)
    rng = np.random.default_rng(seed)
    s = np.concatenate([[0.0], np.sort(rng.random(m - 2)), [1.0]])
    _, y3 = sphere_guess(pr.r0, pr.rho, 0.4, math.pi - 0.6, 2 * pr.r0 - 0.3, m=m)
    y3 = y3 * (1.0 + 0.05 * rng.standard_normal(y3.shape))
    lw = pr.layout
    y = np.empty((lw.n, m))
    for src, dst in ((LAYOUT3.cap, lw.cap), (LAYOUT3.free, lw.free), (LAYOUT3.base, lw.base)):
        y[list(dst)] = y3[list(src)]
    for reg in (lw.zone, lw.outer):
        y[list(reg)] = y3[list(LAYOUT3.free)] * (1 + 0.03 * rng.standard_normal((5, m)))
    if pr.shank:
        y[list(lw.shank)] = np.array([1.6, 2.9, 0.01])[:, None] * (1 + 0.01 * s)
    a, b = (0.45, math.pi - 0.6)
    p = 1.1 * float(pr.material.inflation_pressure(pr.r0))
    return s, y, pr.pack(a, b, p, 2.5, phi_s=0.3 if pr.shank else None,
                         phi_w=(a + 0.3 * (b - a), a + 0.55 * (b - a)))


@pytest.mark.parametrize("pressure", ["volume", "constant"])
@pytest.mark.parametrize("control, shank", [("d", False), ("d", True), ("lambda_0", False),
                                            ("lambda_0", True), ("cap_equator", False)])
@pytest.mark.parametrize("mat", [Varga(15.0), NeoHookean()], ids=lambda m: m.name)
def test_wrinkled_jacobians_match_finite_differences(pressure, control, mat, shank):
    """Analytic ODE and boundary Jacobians of the zone layouts agree with scipy's differences."""
    pr = Problem(mat, 1.5, 0.5, pressure, control, h_d=2.6, lam0=1.45,
                 p_fixed=float(mat.inflation_pressure(1.5)), shank=shank, wrinkled=True)
    assert pr.layout.n == (LAYOUT4 if shank else LAYOUT3).n + 10
    s, y, p = _random_wrinkled_guess(pr)
    J, P = pr.jac(s, y, p)
    Jf, Pf = estimate_fun_jac(pr.fun, s, y, p)
    assert np.max(np.abs(J - Jf)) <= 1e-5 * max(1.0, np.max(np.abs(Jf)))
    assert np.max(np.abs(P - Pf)) <= 1e-5 * max(1.0, np.max(np.abs(Pf)))
    A, B, Pb = pr.bc_jac(y[:, 0], y[:, -1], p)
    Af, Bf, Pbf = estimate_bc_jac(pr.bc, y[:, 0], y[:, -1], p)
    np.testing.assert_allclose(A, Af, atol=1e-7)
    np.testing.assert_allclose(B, Bf, atol=1e-7)
    np.testing.assert_allclose(Pb, Pbf, atol=1e-7)
    assert pr.bc(y[:, 0], y[:, -1], p).shape == (pr.n_states + pr.n_params,)


def test_zone_parameters_round_trip_and_keep_their_order():
    """pack/zone_edges invert each other, and every z1, z2 gives phi_c1 < phi_w1 < phi_w2 < phi_c2."""
    pr = Problem(Varga(5.0), 1.05, 0.2, wrinkled=True)
    prm = pr.pack(0.13, 2.7, 0.9, 1.6, phi_w=(0.24, 0.2401))
    w1, w2 = pr.zone_edges(prm)
    assert abs(w1 - 0.24) < 1e-15 and abs(w2 - 0.2401) < 1e-14
    for z in ([-30.0, -30.0], [30.0, 30.0], [0.0, -40.0]):
        prm[2:4] = z
        w1, w2 = pr.zone_edges(prm)
        assert 0.13 <= w1 <= w2 <= 2.7


# ------------------------------------------------------------------------------------------
# converged wrinkled states of the example


@pytest.fixture(scope="module")
def onset_path():
    """The example's taut path from first contact to just before onset (tol 1e-6)."""
    mat = Varga(EX["J0"])
    P = Continuation(mat, EX["r0"], EX["rho"], "volume", 1e-6, 50000)
    pt = P.first_contact(1e-3)
    for d in list(np.linspace(0.01, 0.24, 24)) + [D_ONSET - 1e-4]:
        pt = P.solve("d", float(d), pt.state.x, pt.state.y, full_params(pt))
    assert pt.row["min_tension"] > 0.0
    return P, pt


def _wrinkled_at(P, pt, d, tol=1e-9):
    """Zone-model state at d: taut solve at d, its negative-hoop interval as the zone guess."""
    q = P.solve("d", d, pt.state.x, pt.state.y, full_params(pt))
    assert q.row["min_tension"] < 0.0  # past onset the taut model has a compressed hoop
    x, y, (w1, w2) = zone_guess(q.state)
    phs, a, b, p, h_d = q.state.problem.edges(q.state.params)
    pw = Problem(P.material, P.r0, P.rho, "volume", "d", h_d=2 * P.r0 * (1 - d), wrinkled=True)
    st = solve_state(pw, x, y, pw.pack(a, b, p, h_d, phi_w=(w1, w2)), tol=tol, max_nodes=100000)
    row = measure(st, E_p=P.E_p, E_p_thesis=P.E_p_thesis, p0=P.p0, d_bar=d)
    return st, row, q


@pytest.fixture(scope="module")
def wrinkled(onset_path):
    P, pt = onset_path
    return _wrinkled_at(P, pt, 0.3)


def test_zone_state_meets_the_tension_field_conditions(wrinkled):
    """T2 >= 0 and T1 > 0 everywhere; u/sin(phi) <= mu*(lam) in the zone, = at its edges."""
    st, row, _ = wrinkled
    prof = profile(st, n=801)
    zone = prof["wrinkled"]
    assert zone.any() and np.all(prof["region"][zone] == WRINKLED)
    assert np.all(prof["T1"] > 0.0)
    assert np.min(prof["T2"]) >= -1e-10 and np.all(prof["T2"][zone] == 0.0)
    ratio = prof["mu"][zone] / prof["mu_star"][zone]
    assert np.max(ratio) <= 1.0 + 1e-10 and np.min(ratio) < 0.99  # wrinkled, not marginal
    assert abs(ratio[0] - 1.0) < 1e-10 and abs(ratio[-1] - 1.0) < 1e-10
    assert row["wrinkle_margin"] <= 1e-10
    # continuity at the edges: the taut sides end where the zone starts
    i = np.flatnonzero(zone)
    for k in ("u", "h", "lam", "mu"):
        for j_taut, j_zone in ((i[0] - 1, i[0]), (i[-1] + 1, i[-1])):
            assert prof["phi"][j_taut] == pytest.approx(prof["phi"][j_zone], abs=1e-15)
            assert abs(prof[k][j_taut] - prof[k][j_zone]) < 1e-9, k
    assert 0 < row["wrinkle_phi1_bar"] < row["wrinkle_phi2_bar"] < row["phi_c2_bar"]
    assert row["phi_c1_bar"] < row["wrinkle_phi1_bar"] and row["wrinkled_area_pct"] > 0.0


def test_first_integral_constant_through_the_zone(wrinkled):
    """pi p u^2 - 2 pi N1 sin(phi) sin(tau) is constant across taut and wrinkled free membrane,
    and N1 sin(phi) (tension rays) is constant inside the zone."""
    st, row, _ = wrinkled
    assert row["first_integral_spread"] < 1e-10
    zone = next(r for r in regions_at(st, st.x, st.y) if r["region"] == WRINKLED)
    c = st.problem.material.relaxed(zone["lam"])[0] * zone["sin"]
    assert (c.max() - c.min()) / c.mean() < 1e-10


def test_zone_state_agrees_with_independent_shooting(wrinkled):
    """The collocation zone state and a DOP853 shooting of the tension-field equations, started
    1e-3 away from it, agree to 1e-7."""
    from membrane_cli.baselines.tension_field import tension_field_state

    st, row, _ = wrinkled
    w1, w2 = st.problem.zone_edges(st.params)
    g = np.array([st.phi_c1, st.phi_c2, st.lam0, row["lambda_pi"], w1, w2, st.p])
    g *= 1 + 1e-3 * np.array([1, -1, 1, -1, 1, -1, 1])
    tf = tension_field_state(Varga(EX["J0"]), r0=EX["r0"], rho=EX["rho"], d_bar=0.3, guess=g)
    assert tf.n_iter >= 2  # it did its own solve
    for k, v in tf.row().items():
        assert abs(v - row[k]) <= 1e-7 * max(1.0, abs(row[k])), (k, v, row[k])


def test_zone_opens_like_the_square_root_of_the_step(onset_path):
    """The zone is born with zero width: its width at d_w + delta scales like sqrt(delta)."""
    P, pt = onset_path
    deltas = np.array([2e-4, 1e-3, 5e-3])
    widths = []
    for dl in deltas:
        st, row, _ = _wrinkled_at(P, pt, D_ONSET + dl, tol=1e-8)
        widths.append(row["wrinkle_phi2_bar"] - row["wrinkle_phi1_bar"])
    slope = np.polyfit(np.log(deltas), np.log(widths), 1)[0]
    assert 0.4 < slope < 0.6, (slope, widths)


def test_work_equals_energy_change_past_onset(onset_path):
    """dE/dd = F with the relaxed energy, by central differences at two wrinkled displacements."""
    P, pt = onset_path
    r0 = EX["r0"]
    for d in (0.27, 0.32):
        st, row, _ = _wrinkled_at(P, pt, d, tol=TOL_FD)
        E = []
        h = 1e-3
        for k in (-2, -1, 1, 2):
            pw = Problem(P.material, r0, EX["rho"], "volume", "d", h_d=2 * r0 * (1 - d - k * h),
                         wrinkled=True)
            q = solve_state(pw, st.x, st.y, st.params, tol=TOL_FD, max_nodes=100000,
                            two_pass=False)
            E.append(4 * np.pi * measure(q, E_p=None, E_p_thesis=None, p0=P.p0,
                                         d_bar=d + k * h)["E_over_AG"])
        dd = 2 * r0 * h
        dE = (E[0] - 8 * E[1] + 8 * E[2] - E[3]) / (12 * dd)
        F = row["F_bar"] * r0
        assert abs(dE - F) / F < 1e-6, (d, dE, F)
