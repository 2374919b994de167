"""A neo-Hookean pole stretched without bound ends at ``stretch_limit`` (issue 16).

The neo-Hookean material has no extensibility limit, so no local failure; under a nearly point
indenter its pole stretches exponentially in d at a constant force, and the path used to run on
until no mesh within the node cap held the tolerance (a solver failure at lam(0)/r0 ~ 1e6 after
15-80 s).  The run now stops where lam(0) reaches the material's stretch_limit (100 by default,
materials.STRETCH_LIMIT; ``--stretch-limit``), located as an event.
"""

from __future__ import annotations

import pytest

from conftest import run_folders
from membrane_cli import api
from membrane_cli.core import events as ev
from membrane_cli.core import results as R
from membrane_cli.core.continuation import run_indentation
from membrane_cli.core.materials import STRETCH_LIMIT, NeoHookean, Varga, make_material
from membrane_cli.errors import SpecError


def test_a_neo_hookean_pole_that_stretches_without_bound_ends_at_the_stretch_limit():
    """rho 0.01, r0 1.5: located where lam(0) = STRETCH_LIMIT, at a force that stopped growing."""
    res = run_indentation(NeoHookean(), r0=1.5, rho=0.01, pressure="volume", tol=1e-6, path_tol=1e-3,
                          dense=True)
    assert res.stop.reason == R.STRETCH_LIMIT, res.stop.message
    stop = res.rows[-1]
    assert stop["event"] == R.STRETCH_LIMIT
    assert stop["lambda_0"] == pytest.approx(STRETCH_LIMIT, rel=1e-6)
    assert "the stretch limit 100:" in res.stop.message
    assert 0.04 < res.stop.d_bar < 0.05
    # the force plateau: from lam(0) = 20 on the force has stopped growing (to 1e-3)
    plateau = [r["F_bar"] for r in res.rows if r["lambda_0"] >= 20.0]
    assert len(plateau) >= 2 and max(plateau) - min(plateau) < 1e-3 * max(plateau)
    d = [r["d_bar"] for r in res.rows]
    assert d == sorted(d)


def test_a_material_with_a_limit_has_no_stretch_limit():
    """Varga's run ends at its own local failure; the bound is only for materials without J0."""
    assert R.STRETCH_LIMIT not in ev.failure_functions({"J_max_over_J0": 0.5, "E_over_Ep": 0.1,
                                                        "E_over_Ep_thesis": 0.1, "lambda_0": 1e3}, Varga(15.0))
    res = run_indentation(Varga(15.0), r0=1.5, rho=0.5, tol=1e-3, dense=False)
    assert res.stop.reason == R.LOCAL_FAILURE


def test_the_stretch_limit_is_the_runs_choice():
    """A lower limit ends the same path sooner, exactly where lam(0) reaches it; the function
    is 1 - lam(0)/limit, and the message names the limit."""
    row = {"lambda_0": 5.0}
    assert ev.failure_functions(row, NeoHookean(20.0)) == {R.STRETCH_LIMIT: pytest.approx(0.75)}
    assert make_material("neo-hookean", stretch_limit=20).stretch_limit == 20.0
    assert make_material("neo-hookean").stretch_limit == STRETCH_LIMIT
    assert make_material("varga", 15.0).stretch_limit is None
    res = run_indentation(NeoHookean(20.0), r0=1.5, rho=0.01, pressure="volume", tol=1e-6,
                          path_tol=1e-3)
    assert res.stop.reason == R.STRETCH_LIMIT
    assert res.rows[-1]["lambda_0"] == pytest.approx(20.0, rel=1e-6)
    assert "the stretch limit 20:" in res.stop.message
    assert res.params["stretch_limit"] == 20.0
    # lam(0) grows monotonically along this path, so the stop is where lam(0) first reaches 20:
    # after every row below it and before the default limit's stop (0.04-0.05)
    below = [r["d_bar"] for r in res.rows if r["lambda_0"] < 20.0 - 1e-6]
    assert max(below) < res.stop.d_bar < 0.04


def test_the_stretch_limit_option(invoke, tmp_path):
    """The API and the CLI take it; it must exceed r0; with Varga it is noted as not used."""
    (res,) = api.indent(material="neo-hookean", rho=0.01, stretch_limit=20.0, tol=1e-4)
    assert res.stop.reason == R.STRETCH_LIMIT
    assert res._material().stretch_limit == 20.0  # profiles on demand rebuild the same material
    with pytest.raises(SpecError, match="'stretch_limit' must be > r0"):
        api.indent(material="neo-hookean", r0="1.2,1.6", stretch_limit=1.5)
    r = invoke("indent", "--material", "neo-hookean", "--stretch-limit", "1.4", "--out", tmp_path / "runs")
    assert r.exit_code == 2 and "'stretch_limit' must be > r0" in r.stderr and "Traceback" not in r.stderr
    assert not run_folders(tmp_path / "runs")
    r = invoke("indent", "--stretch-limit", "50", "--until", "0.01", "--no-figures", "--quiet",
               "--out", tmp_path / "runs")
    assert r.exit_code == 0, r.stderr
    r = invoke("indent", "--stretch-limit", "50", "--until", "0.01", "--no-figures",
               "--out", tmp_path / "runs")
    assert "'stretch_limit' is not used by the varga material" in r.stderr
