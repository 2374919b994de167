"""The fit of G, J0 and r0 to a force-indentation curve (issue 15), against the library function.

Synthetic data are made by the core at known parameters: exact states at each data point
(``fitting.synthetic_curve``, ``profiles_at`` on one path at tol 1e-6), independent of the fit's
interpolation, with seeded 1% multiplicative noise.  The case is the thesis's J0 = 10, rho = 0.5,
r0 = 1.5 with an inflated radius A = 10 um (R = 6.67 um, a = 3.33 um) and G = 0.05 N/m, indented
to d/(2 r0) = 0.6 (local failure at 0.665 under volume control; at constant pressure wrinkling
begins at 0.797, past the data).

G and J0 are nearly interchangeable in F(d) (to first order in the strain the Varga tension is
2 G (J0 + 1)/(J0 - 1) times the strain), so with J0 free their correlation is above 0.97 and the
95% interval of G is +-24% or wider at 1% noise on 25 points in every case measured (Fisher
information, benchmarks/fit_speed.py --identifiability; here +-26%): the three-parameter test
checks that the intervals cover the truth; "G within 3%" is checked with J0 fixed (seed 1, as
for the other tests, chosen before the first run).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from membrane_cli import fitting, units
from membrane_cli.errors import SpecError

TRUTH = {"G": 0.05, "J0": 10.0, "r0": 1.5}
RHO = 0.5
A_UM = 10.0
A_SI = A_UM * 1e-6
a_UM = RHO * A_UM / TRUTH["r0"]
D_BAR_MAX = 0.6


def _d_bar(n, top=D_BAR_MAX):
    return np.linspace(top / n, top, n)


_EXACT: dict = {}


def exact_F_nN(pressure, n=50, top=D_BAR_MAX):
    """Force (nN) of the core's exact states at the data's d_bar, cached per module."""
    key = (pressure, n, top)
    if key not in _EXACT:
        F_bar = fitting.synthetic_curve(_d_bar(n, top), J0=TRUTH["J0"], r0=TRUTH["r0"], rho=RHO,
                                        pressure=pressure, tol=1e-6)
        _EXACT[key] = TRUTH["G"] * A_SI * F_bar * 1e9
    return _EXACT[key]


def noisy(F, seed, level=0.01):
    return F * (1.0 + level * np.random.default_rng(seed).standard_normal(F.size))


def data_um_nN(d_bar, F_nN):
    return fitting.prepare_data(2 * A_UM * d_bar, F_nN, length_unit="um", force_unit="nN",
                                indenter_radius=a_UM, inflated_radius=A_UM)


def inside(res, name):
    lo, hi = res.ci95(name)
    return lo <= TRUTH[name] <= hi


# --------------------------------------------------------------------------------------------
# forward model
# --------------------------------------------------------------------------------------------


def test_forward_model_matches_exact_states():
    """Spline on the path's rows at the fit's tolerance = exact states at the data's d to 1e-4."""
    d_bar = _d_bar(25)
    exact = fitting.synthetic_curve(d_bar, J0=10.0, r0=1.5, rho=RHO, tol=1e-7)
    model = fitting.ForwardModel(d_bar, RHO / 1.5)
    cur = model(10.0, 1.5)
    assert not cur.beyond.any()
    assert np.max(np.abs(cur.F_bar / exact - 1)) < 1e-4


def test_forward_model_reports_points_beyond_the_stop():
    """Data past the model's local failure are flagged and extrapolated, not dropped."""
    d_bar = np.array([0.1, 0.3, 0.5, 0.7, 0.8])  # local failure at 0.665
    cur = fitting.ForwardModel(d_bar, RHO / 1.5)(10.0, 1.5)
    assert cur.stop.reason == "local_failure"
    assert list(cur.beyond) == [False, False, False, True, True]
    assert np.all(np.isfinite(cur.F_bar)) and np.all(cur.F_bar > 0)
    # beyond: the straight line through the path's last two states (continuous at the stop)
    (x1, y1), (x2, y2) = [(r["d_bar"], r["F_bar"]) for r in cur.rows[-2:]]
    assert x2 == pytest.approx(cur.reach) and cur.reach == pytest.approx(0.664, abs=2e-3)
    line = y2 + (y2 - y1) / (x2 - x1) * (d_bar[3:] - x2)
    assert np.allclose(cur.F_bar[3:], line, rtol=1e-12)


def test_forward_model_outside_domain_is_zero_force():
    """r0^2 >= J0 (the sphere already fails): no path, the model force is 0 (residual -1)."""
    cur = fitting.ForwardModel(_d_bar(5), 0.1)(2.0, 1.5)
    assert not cur.defined and "already fails" in cur.message
    assert np.all(cur.F_bar == 0) and cur.beyond.all()


# --------------------------------------------------------------------------------------------
# fits
# --------------------------------------------------------------------------------------------


def test_noise_free_data_give_the_parameters_back():
    """Data of the fit's own model at known parameters: G, J0, r0 back to 1e-5 from the grid
    start, and the predicted failure is the core's at the true parameters."""
    d_bar = _d_bar(25)
    model = fitting.ForwardModel(d_bar, RHO / TRUTH["r0"])
    F = TRUTH["G"] * A_SI * model(TRUTH["J0"], TRUTH["r0"]).F_bar
    data = fitting.prepare_data(2 * A_SI * d_bar, F, length_unit="m", force_unit="N",
                                indenter_radius=RHO * A_SI / TRUTH["r0"], inflated_radius=A_SI)
    res = fitting.fit(data)
    for k, v in TRUTH.items():
        assert res.value(k) == pytest.approx(v, rel=1e-5), k
    assert res.rms_relative_residual < 1e-6
    assert res.parameters["R"]["value"] == pytest.approx(A_SI / 1.5, rel=1e-5)
    assert res.parameters["R"]["unit"] == "m"
    # the printed formula's energy failure comes after local failure here: local failure, where
    # the core puts it at the true parameters (its path at tol 1e-6; the fit's at 1e-4)
    from membrane_cli.core.continuation import run_indentation
    from membrane_cli.core.materials import make_material

    ref = run_indentation(make_material("varga", 10.0), r0=1.5, rho=RHO, tol=1e-6, dense=False,
                          path_tol=1e-3)
    assert ref.stop.reason == "local_failure"
    pf = res.predicted_failure
    assert pf["thesis"]["mode"] == "local"
    assert pf["thesis"]["d_bar"] == pytest.approx(ref.stop.d_bar, rel=1e-4)
    assert pf["thesis"]["d"] == pytest.approx(2 * A_SI * pf["thesis"]["d_bar"])
    assert pf["thesis"]["F"] == pytest.approx(0.05 * A_SI * ref.stop.row["F_bar"], rel=1e-3)
    # corrected E_p/(A G) = 0.07 is below the inflated sphere's energy: failure before indentation
    assert pf["corrected"]["mode"] == "energy"
    assert pf["corrected"]["before_indentation"] and pf["corrected"]["d"] == 0.0
    assert any("corrected E_p" in w and "before indentation" in w for w in res.warnings)


@pytest.mark.parametrize("pressure", ["volume", "constant"])
def test_noisy_three_parameter_fit_covers_the_truth(pressure):
    """1% noise, G, J0, r0 free: the truth lies inside the 95% intervals; G and J0 are
    reported as not separated (correlation > 0.99) or J0 as not identified."""
    d_bar = _d_bar(50)
    data = data_um_nN(d_bar, noisy(exact_F_nN(pressure), seed=1))
    res = fitting.fit(data, pressure=pressure, predict=False)
    for k in TRUTH:
        assert inside(res, k), (k, res.value(k), res.ci95(k))
    assert res.rms_relative_residual == pytest.approx(0.01, rel=0.3)
    assert any("J0" in w and ("not separated" in w or "not identified" in w)
               for w in res.warnings)
    assert set(res.correlation) == {"G", "J0", "r0"}
    assert res.correlation["G"]["J0"] == pytest.approx(res.correlation["J0"]["G"])


@pytest.mark.parametrize("pressure, n", [("volume", 100), ("constant", 50)])
def test_noisy_fit_with_J0_fixed_gives_G_within_3_percent(pressure, n):
    """1% noise, J0 held at its value: G within 3% of the truth, G and r0 inside their 95%
    intervals (G's 95% half-width is 2.9% with 100 points under volume control, 0.4% with 50 at
    constant pressure: the Fisher information at the truth)."""
    d_bar = _d_bar(n)
    data = data_um_nN(d_bar, noisy(exact_F_nN(pressure, n=n), seed=1))
    res = fitting.fit(data, pressure=pressure, fix={"J0": TRUTH["J0"]}, predict=False)
    assert res.value("G") == pytest.approx(TRUTH["G"], rel=0.03)
    assert inside(res, "G") and inside(res, "r0")
    assert res.parameters["J0"]["fixed"] and res.value("J0") == TRUTH["J0"]
    assert "J0" not in res.correlation


def test_units_do_not_change_the_fit():
    """The same curve in um/nN and in m/N gives the same parameters (R in the data's unit)."""
    d_bar = _d_bar(20)
    F_nN = noisy(exact_F_nN("volume", n=20), seed=2)
    start = {"r0": 1.5}  # (G is projected out; a start near the optimum keeps this short)
    a = data_um_nN(d_bar, F_nN)
    b = fitting.prepare_data(2 * A_SI * d_bar, F_nN * 1e-9, length_unit="m", force_unit="N",
                             indenter_radius=a_UM * 1e-6, inflated_radius=A_SI)
    ra = fitting.fit(a, fix={"J0": 10.0}, start=start, predict=False)
    rb = fitting.fit(b, fix={"J0": 10.0}, start=start, predict=False)
    for k in ("G", "r0"):
        assert ra.value(k) == pytest.approx(rb.value(k), rel=1e-9)
        assert np.allclose(ra.ci95(k), rb.ci95(k), rtol=1e-7)
    assert ra.parameters["R"]["value"] == pytest.approx(rb.parameters["R"]["value"] * 1e6, rel=1e-9)
    assert ra.parameters["R"]["unit"] == "um" and rb.parameters["R"]["unit"] == "m"
    assert np.allclose(ra.points["F_model"], rb.points["F_model"] * 1e9, rtol=1e-9)


def test_shallow_indentation_says_J0_is_not_identified():
    """Data to d/(2 r0) = 0.04 only: the fit warns that J0 is not identified."""
    d_bar = _d_bar(15, top=0.04)
    data = data_um_nN(d_bar, noisy(exact_F_nN("volume", n=15, top=0.04), seed=3))
    res = fitting.fit(data, predict=False)
    assert any(w.startswith("J0 is not identified") for w in res.warnings), res.warnings
    assert inside(res, "r0") or any(w.startswith("r0 is not identified") for w in res.warnings)


def test_data_beyond_the_models_stop_are_reported():
    """J0 and r0 fixed where the model fails before the data end: G in closed form, the points
    beyond the stop flagged and named in a warning."""
    d_bar = _d_bar(10)
    data = data_um_nN(d_bar, exact_F_nN("volume", n=10))
    # J0 = 3 with r0 = 1.5 fails locally well before d/(2 r0) = 0.6
    res = fitting.fit(data, fix={"J0": 3.0, "r0": 1.5}, predict=True)
    assert res.optimizer["n_paths"] <= 2 and res.optimizer["nfev"] == 0
    beyond = res.points["beyond_stop"]
    assert beyond.any() and not beyond[0]
    assert any("beyond the fitted model's reach" in w and "local_failure" in w
               for w in res.warnings)
    assert res.stop["reason"] == "local_failure"
    assert res.predicted_failure["thesis"]["d"] < res.points["d"][-1]


# --------------------------------------------------------------------------------------------
# bad data: one line, SpecError (exit 2), before any solve
# --------------------------------------------------------------------------------------------

GOOD = dict(length_unit="um", force_unit="nN", indenter_radius=1.0, inflated_radius=10.0)


@pytest.mark.parametrize("d, F, kw, match", [
    ([1, 2], [1, 2], {}, r"at least as many points with d > 0 as unknowns \(3\): 2"),
    ([0, 1, 2], [0, 1, 2], {}, r"at least as many points .*: 2$"),
    ([1, 2, 3], [1, math.nan, 3], {}, r"'F' must be a finite number: nan in row 2"),
    ([1, math.inf, 3], [1, 2, 3], {}, r"'d' must be a finite number: inf in row 2"),
    ([-1, 2, 3], [1, 2, 3], {}, r"'d' \(indentation\) must be >= 0: -1 in row 1"),
    ([1, 3, 2], [1, 2, 3], {}, r"strictly increasing: 2 in row 3 after 3"),
    ([1, 2, 2], [1, 2, 3], {}, r"strictly increasing: 2 in row 3 after 2"),
    ([1, 2, 3], [1, -2, 3], {}, r"'F' \(force\) must be > 0 .*: -2 in row 2"),
    ([1, 2, 20], [1, 2, 3], {}, r"must be < 2 x inflated_radius = 20 um: 20 in row 3"),
    ([1, 2, 3], [1, 2, 3], {"length_unit": None}, r"'length_unit' is required: one of m, mm, um, nm"),
    ([1, 2, 3], [1, 2, 3], {"force_unit": "kN"}, r"'force_unit' must be one of N, mN, uN, nN, pN: 'kN'"),
    ([1, 2, 3], [1, 2, 3], {"indenter_radius": 10.0}, r"'indenter_radius' must be < 'inflated_radius'"),
    ([1, 2, 3], [1, 2, 3], {"indenter_radius": 12.0}, r"smaller than the membrane\): 12 >= 10 um"),
    ([1, 2, 3], [1, 2, 3], {"inflated_radius": None}, r"'inflated_radius' is required"),
    ([1, 2, 3], [1, 2, 3], {"indenter_radius": -1}, r"'indenter_radius' must be a finite number > 0"),
    ([1, 2], [1, 2, 3], {}, r"same length: 2 != 3"),
    # a curve ending at d/(2 A) 1.5e-8 (fit: undefined forces, an SVD that did not converge)
    ([1e-7, 2e-7, 3e-7], [1e-9, 2e-9, 3e-9], {}, r"must reach at least 1e-05 x 2 x inflated_radius = "
                                                  r"0.0002 um .*: its largest is 3e-07"),
    # forces no modulus in [1e-30, 1e30] N/m gives (a curve scaled by 1e300 went to the search and
    # ended as "no start point", exit 3): F / (r0 R) is G F_bar
    ([1, 2, 3], [1e300, 2e300, 3e300], {}, r"'F' \(force\) over the inflated radius is 3e\+296 N/m, which "
                                           r"no modulus G in \[1e-30, 1e\+30\] N/m gives .*check the force "
                                           r"unit \(nN\)"),
    ([1, 2, 3], [1e-300, 2e-300, 3e-300], {}, r"over the inflated radius is 1e-304 N/m, which no modulus"),
])
def test_bad_data_is_rejected_with_one_line(d, F, kw, match):
    """Each bad-data rule raises SpecError (exit code 2) with one line."""
    with pytest.raises(SpecError, match=match) as exc:
        fitting.prepare_data(d, F, **{**GOOD, **kw})
    assert "\n" not in str(exc.value)
    assert exc.value.exit_code == 2


def test_forces_of_any_real_membrane_pass_the_scale_check():
    """The scale check rejects only what no modulus gives: a soft vesicle (pN on 10 um, F over
    the inflated radius 3e-7 N/m) and a stiff capsule (mN on 1 mm, 3 N/m) pass."""
    for F, unit, A, lu in (([1, 2, 3], "pN", 10.0, "um"), ([1, 2, 3], "mN", 1.0, "mm")):
        data = fitting.prepare_data([1e-3 * A, 2e-3 * A, 3e-3 * A], F, length_unit=lu, force_unit=unit,
                                    indenter_radius=0.1 * A, inflated_radius=A)
        assert data.F.size == 3


def test_fewer_points_than_unknowns_depends_on_fix():
    """Two points suffice for two unknowns (J0 fixed), not for three."""
    data = fitting.prepare_data([1, 2], [1, 2], n_unknowns=2, **GOOD)
    with pytest.raises(SpecError, match=r"as unknowns \(3\): 2"):
        fitting.fit(data)


@pytest.mark.parametrize("fix, match", [
    ({"E": 1.0}, r"'fix' names a parameter of the varga fit \(G, J0, r0\): 'E'"),
    ({"J0": 1.0}, r"'fix' J0 must be > 1: 1"),
    ({"G": -1.0}, r"'fix' G must be > 0"),
    ({"G": 1e40}, r"'fix' G must be in \[1e-30, 1e\+30\] \(N/m\): 1e\+40"),
    ({"G": 1e-31}, r"'fix' G must be in \[1e-30, 1e\+30\]"),
    ({"r0": 20.0}, r"'fix' r0 must be <= inflated_radius / indenter_radius = 10"),
    ({"G": 1.0, "J0": 5.0, "r0": 1.2}, r"at least one parameter free"),
    ({"J0": "x"}, r"'fix' J0 must be a number"),
])
def test_bad_fix_is_rejected(fix, match):
    """--fix names a parameter of the material and a value in its domain."""
    with pytest.raises(SpecError, match=match):
        fitting.check_fix(fix, "varga", 0.1)


@pytest.mark.parametrize("fix, material, pressure, match", [
    # a / A = 0.2 (the fuzzed cases: indenter 2, inflated radius 10)
    ({"J0": 1.1}, "varga", "volume", r"'fix' J0 must be > 1 \+ indenter_radius / inflated_radius = 1.2"),
    ({"J0": 1.2}, "varga", "volume", r"'fix' J0 must be > 1 \+ indenter_radius / inflated_radius = 1.2"),
    ({"J0": 2.0, "r0": 1.5}, "varga", "volume", r"'fix' r0 must be < sqrt\(J0\) = 1.41421"),
    ({"J0": 1.3, "r0": 1.6}, "varga", "volume", r"'fix' r0 must be < sqrt\(J0\)"),
    ({"J0": 1.21, "r0": 1.08}, "varga", "volume", r"'fix' r0 must be <= \(J0 - 1\) x inflated_radius / "
                                                   r"indenter_radius = 1.05 \(rho = a r0 / A <= J0 - 1\)"),
    ({"J0": 10.0, "r0": 1.6}, "varga", "constant", r"'fix' r0 must be < the inflation-pressure maximum r0 = 1.5"),
    ({"r0": 1.4}, "neo-hookean", "constant", r"inflation-pressure maximum r0 = 1.38309 of the neo-Hookean"),
])
def test_fixed_values_outside_the_model_domain_are_rejected(fix, material, pressure, match):
    """Each of these passed and then failed inside the search (a math domain error, an SVD of a
    degenerate fit); each is a case the model cannot solve, named before any work."""
    with pytest.raises(SpecError, match=match):
        fitting.check_fix(fix, material, 0.2, pressure)


def test_fixed_values_inside_the_model_domain_pass():
    assert fitting.check_fix({"J0": 1.3}, "varga", 0.2) == {"J0": 1.3}  # r0 up to 1.14 is left
    assert fitting.check_fix({"J0": 10.0, "r0": 1.4}, "varga", 0.2, "constant") == {"J0": 10.0, "r0": 1.4}
    assert fitting.check_fix({"r0": 1.3}, "neo-hookean", 0.2, "constant") == {"r0": 1.3}


def test_neo_hookean_has_no_J0():
    """The neo-Hookean fit's unknowns are G and r0; J0 cannot be fixed."""
    assert fitting.PARAMETERS["neo-hookean"] == ("G", "r0")
    with pytest.raises(SpecError, match=r"neo-hookean fit \(G, r0\): 'J0'"):
        fitting.check_fix({"J0": 5}, "neo-hookean", 0.1)


def test_internal_variables_round_trip():
    """ln G, c = 2/(J0 - 1), ln(r0 - 1) and back; unbounded intervals map to the domain's
    edge (c <= 0 is J0 = infinity)."""
    for name, v in (("G", 0.05), ("J0", 10.0), ("r0", 1.5)):
        assert fitting.from_internal(name, fitting.to_internal(name, v)) == pytest.approx(v)
    assert fitting.to_internal("J0", 5.0) == pytest.approx(0.5)
    assert fitting.from_internal("J0", 0.0) == math.inf
    assert fitting.from_internal("J0", -0.1) == math.inf
    assert fitting.interval("J0", 0.5, 0.25) == pytest.approx([1 + 2 / 0.75, 1 + 2 / 0.25])
    assert fitting.interval("J0", 0.5, 1.0) == [pytest.approx(1 + 2 / 1.5), math.inf]
    assert fitting.from_internal("G", 800.0) == math.inf
    assert fitting.from_internal("r0", -math.inf) == 1.0


def test_scalings_are_the_units_module():
    """The fit's force scale is units.Scales': F = G A F_bar with A = r0 R."""
    sc = units.Scales.from_inflated_radius(A_SI, 1.5, G=0.05)
    assert sc.F_from_bar(1.0) == pytest.approx(0.05 * A_SI)
    assert sc.d_bar(2 * A_SI * 0.3) == pytest.approx(0.3)


def test_fit_result_repr_is_one_readable_line():
    import numpy as np

    from membrane_cli.fitting.report import FitResult

    d = np.linspace(0.0, 10.0, 500)
    r = FitResult(material="varga", pressure="volume", length_unit="um", force_unit="nN",
                  parameters={"G": {"value": 0.0484, "ci95": [0.0466, 0.0502], "unit": "N/m", "fixed": False},
                              "J0": {"value": 10.0, "ci95": [10.0, 10.0], "unit": "", "fixed": True},
                              "r0": {"value": 1.27, "ci95": [1.25, 1.30], "unit": "", "fixed": False}},
                  correlation={}, rms_relative_residual=0.0099,
                  predicted_failure={"corrected": {"mode": "energy", "d": 0.0, "before_indentation": True},
                                     "thesis": {"mode": "local", "d": 10.8, "before_indentation": False}},
                  warnings=["w"], points={"d": d, "F": d}, curve={"d": d, "F": d}, stop={})
    text = repr(r)
    assert len(text) < 300 and "\n" not in text
    assert "G = 0.0484 N/m [0.0466, 0.0502]" in text and "J0 = 10 (fixed)" in text
    assert "500 points" in text and "energy already at inflation" in text and "local at d = 10.8 um" in text
