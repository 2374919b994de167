"""The shooting baseline behind run_indentation's interface (baselines/shooting_path, issue 6)."""

from __future__ import annotations

import math
import warnings

import pytest

from membrane_cli.core.continuation import run_indentation
from membrane_cli.core.materials import Varga
from membrane_cli.core.results import ALL_COLUMNS, STOP_REASONS
from membrane_cli.baselines.shooting_path import run_indentation_shooting

N_DIV = 1000
R0 = 1.5
# (J0, rho, pressure): the main case and the permeable small-indenter case
CASES = {"volume": (15.0, 0.5, "volume"), "constant": (10.0, 0.1, "constant")}
# |baseline(n_div = 1000) - core(tol 1e-9)| at d_bar = 0.05 and 0.1, measured: the baseline is
# second order (the errors fall 4x from n_div 1000 to 2000).  lam0 carries the bias of the
# thesis's first-order pole start, ~ a dphi^2 with a ~ 1 - (lam0/rho)^2, so it is the worst
# column and worse for the small indenter.  Bounds: about 3x the measured worst.
MEASURED = {
    "volume": {"phi_c1_bar": 1.6e-9, "phi_c2_bar": 3.3e-9, "lambda_0_bar": 1.7e-6,
               "lambda_pi_bar": 4.2e-7, "p_bar": 2.8e-9, "F_bar": 1.6e-8, "E_over_AG": 7.4e-8,
               "V_over_V0": 5.7e-11, "tau_c1": 1.7e-8, "u_c2_over_rho": 3.4e-8},
    "constant": {"phi_c1_bar": 5.7e-12, "phi_c2_bar": 3.3e-10, "lambda_0_bar": 5.3e-5,
                 "lambda_pi_bar": 4.0e-7, "p_bar": 0.0, "F_bar": 6.0e-10, "E_over_AG": 9.1e-8,
                 "V_over_V0": 1.1e-8, "tau_c1": 3.8e-8, "u_c2_over_rho": 1.4e-8},
}


@pytest.fixture(scope="module", params=sorted(CASES))
def pair(request):
    """Baseline (n_div 1000) and core (tol 1e-9) to d_bar = 0.1 with an exact state at 0.05."""
    J0, rho, pressure = CASES[request.param]
    m = Varga(J0)
    kw = dict(r0=R0, rho=rho, pressure=pressure, until=0.1, profiles_at=(0.05,))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        base = run_indentation_shooting(m, n_div=N_DIV, **kw)
        core = run_indentation(m, tol=1e-9, dense=False, path_tol=1e-4, **kw)
    return request.param, base, core


def test_rows_agree_with_the_collocation_core(pair):
    """At d_bar = 0.05 and 0.1 the baseline's rows match the core's to its n_div-1000 accuracy."""
    name, base, core = pair
    for event in ("profile", "end_reached"):
        b = next(r for r in base.rows if r["event"] == event)
        c = next(r for r in core.rows if r["event"] == event)
        assert b["d_bar"] == c["d_bar"]
        for key, measured in MEASURED[name].items():
            assert abs(b[key] - c[key]) <= 3.0 * measured + 1e-12, (name, event, key, b[key], c[key])


def test_rows_have_the_table_columns_and_say_shooting(pair):
    """Every row has ALL_COLUMNS; computed ones are finite, the rest NaN; continuation 'shooting'."""
    _, base, _ = pair
    assert base.rows[0]["continuation"] == "exact" and base.rows[0]["d_bar"] == 0.0
    for row in base.rows:
        assert tuple(row) == ALL_COLUMNS
    for row in base.rows[1:]:
        assert row["continuation"] == "shooting"
        for key in ("phi_c1_bar", "F_bar", "E_over_Ep", "E_over_Ep_thesis", "J_max_over_J0",
                    "tau_c1", "bc_residual"):
            assert math.isfinite(row[key]), key
        assert math.isnan(row["min_tension"]) and math.isnan(row["rms_residual"])
        assert row["bc_residual"] <= 1e-10  # Newton's tolerance on the matching residuals


def test_until_is_honoured_and_profiles_are_kept(pair):
    """The run ends exactly at until with end_reached; the profile state is exact and drawn."""
    _, base, _ = pair
    assert base.stop.reason == "end_reached" and base.stop.d_bar == 0.1
    assert base.rows[-1]["d_bar"] == 0.1 and base.rows[-1]["event"] == "end_reached"
    assert list(base.profiles) == [0.05]
    prof = base.profiles[0.05]
    assert set(prof) == {"phi", "u", "h", "lam", "mu", "J", "T1", "T2", "p_c", "region"}
    assert (prof["p_c"][prof["region"] == 1] >= 0).all()
    d = [r["d_bar"] for r in base.rows]
    assert d == sorted(d) and 0.05 in d
    # the inflated sphere's energy already exceeds the corrected E_p (J0 = 15 and 10, r0 = 1.5):
    # recorded before indentation, as the core does
    assert [(e.kind, e.formula, e.before_indentation) for e in base.events] == \
        [(e.kind, e.formula, e.before_indentation) for e in pair[2].events]


def test_located_local_failure_matches_the_core():
    """Permeable J0 10, rho 0.1: the baseline's located J = J0 is the core's to 5e-5 (n_div 1000).

    Measured difference 2.16e-5 at n_div = 1000 and 8.7e-7 at 5000 (second order), independent
    of the path's step; the located state meets lam0^2 = J0 to 1e-11.
    """
    m = Varga(10.0)
    kw = dict(r0=R0, rho=0.1, pressure="constant")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        base = run_indentation_shooting(m, n_div=N_DIV, step=0.02, **kw)
        core = run_indentation(m, tol=1e-8, dense=False, path_tol=1e-4, **kw)
    assert core.stop.reason == base.stop.reason == "local_failure"
    assert abs(base.stop.d_bar - core.stop.d_bar) < 5e-5, (base.stop.d_bar, core.stop.d_bar)
    assert abs(base.stop.row["J_max_over_J0"] - 1.0) < 1e-11
    assert base.stop.row["event"] == "local_failure" and base.rows[-1] is not base.rows[0]
    fail = [e for e in base.events if e.kind == "local_failure"]
    assert len(fail) == 1 and fail[0].terminal and fail[0].d_bar == base.stop.d_bar


def test_solver_failure_is_a_stop_with_the_message():
    """Newton failing at first contact (rho 0.01 on 250 divisions) ends the case as data."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = run_indentation_shooting(Varga(5.0), r0=1.2, rho=0.01, n_div=250, max_iter=10)
    assert res.stop.reason == "solver_failure" and res.stop.reason in STOP_REASONS
    assert "first contact" in res.stop.message and "Newton" in res.stop.message
    assert len(res.rows) == 1 and res.rows[0]["d_bar"] == 0.0


def test_the_api_dispatches_method_shooting(monkeypatch):
    """The api's path dispatch hands every option of method 'shooting' to the baseline."""
    from membrane_cli import api

    seen = {}

    def fake(material, **kw):
        seen.update(kw)
        return "result"

    monkeypatch.setattr("membrane_cli.baselines.shooting_path.run_indentation_shooting", fake)
    out = api._run_indentation(Varga(15.0), r0=1.5, rho=0.5, until=0.2, method="shooting",
                               profiles_at=(0.1,), stop_on_energy=True)
    assert out == "result"
    assert seen["until"] == 0.2 and seen["profiles_at"] == (0.1,) and seen["stop_on_energy"]


def test_cli_indent_method_shooting(tmp_path):
    """`membrane indent --method shooting --until 0.004` runs the baseline end to end."""
    import json

    from typer.testing import CliRunner

    from membrane_cli.cli import app

    r = CliRunner().invoke(app, ["indent", "--method", "shooting", "--until", "0.004", "--json",
                                 "--no-figures", "--out", str(tmp_path)])
    assert r.exit_code == 0, r.stderr
    case = json.loads(r.stdout)["cases"][0]
    assert case["stop"]["reason"] == "end_reached" and case["stop"]["d_bar"] == 0.004
    assert case["stop"]["continuation"] == "shooting"


@pytest.mark.parametrize("r0, stop", [(2.0, "unstable_sphere"), (1.3, None)])
def test_a_constant_pressure_sphere_past_the_maximum_is_unstable_in_both_methods(r0, stop):
    """The physics at d = 0 is the method's no more than the sphere is: past the inflation-pressure
    maximum (J0 12: r0 = 1.530) a sphere held at constant pressure cannot be indented, and the
    shooting baseline stops there as the core does (it went on along the unstable branch to a
    "local failure" at d/(2 r0) 0.3726 for r0 2).  Below the maximum neither stops at d = 0."""
    m = Varga(12.0)
    kw = dict(r0=r0, rho=0.6, pressure="constant", until=1e-3)
    core = run_indentation(m, **kw)
    base = run_indentation_shooting(m, n_div=N_DIV, **kw)
    if stop is None:
        assert core.stop.reason == base.stop.reason == "end_reached"
        return
    assert core.stop.reason == base.stop.reason == stop
    assert core.stop.d_bar == base.stop.d_bar == 0.0
    assert base.stop.message == core.stop.message  # names r0 and the maximum
    assert any("unstable" in w for w in base.warnings) and base.warnings == core.warnings
