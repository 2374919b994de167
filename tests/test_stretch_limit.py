"""A neo-Hookean pole stretched without bound ends at ``stretch_limit`` (issue 16).

The neo-Hookean material has no extensibility limit, so no local failure; under a nearly point
indenter its pole stretches exponentially in d at a constant force, and the path used to run on
until no mesh within the node cap held the tolerance (a solver failure at lam(0)/r0 ~ 1e6 after
15-80 s).  The run now stops where lam(0) reaches events.STRETCH_LIMIT, located as an event.
"""

from __future__ import annotations

import pytest

from membrane_cli.core import events as ev
from membrane_cli.core import results as R
from membrane_cli.core.continuation import run_indentation
from membrane_cli.core.materials import NeoHookean, Varga


def test_a_neo_hookean_pole_that_stretches_without_bound_ends_at_the_stretch_limit():
    """rho 0.01, r0 1.5: located where lam(0) = STRETCH_LIMIT, at a force that stopped growing."""
    res = run_indentation(NeoHookean(), r0=1.5, rho=0.01, pressure="volume", tol=1e-6, path_tol=1e-3,
                          dense=True)
    assert res.stop.reason == R.STRETCH_LIMIT, res.stop.message
    stop = res.rows[-1]
    assert stop["event"] == R.STRETCH_LIMIT
    assert stop["lambda_0"] == pytest.approx(ev.STRETCH_LIMIT, rel=1e-6)
    assert 0.04 < res.stop.d_bar < 0.05
    # the force plateau: from lam(0) = 20 on the force has stopped growing (to 1e-3)
    plateau = [r["F_bar"] for r in res.rows if r["lambda_0"] >= 20.0]
    assert len(plateau) >= 2 and max(plateau) - min(plateau) < 1e-3 * max(plateau)
    d = [r["d_bar"] for r in res.rows]
    assert d == sorted(d)


def test_a_material_with_a_limit_has_no_stretch_limit():
    """Varga's run ends at its own local failure; the bound is only for materials without J0."""
    assert R.STRETCH_LIMIT not in ev.failure_functions({"J_max_over_J0": 0.5, "E_over_Ep": 0.1,
                                                        "E_over_Ep_thesis": 0.1, "lambda_0": 1e3}, True)
    res = run_indentation(Varga(15.0), r0=1.5, rho=0.5, tol=1e-3, dense=False)
    assert res.stop.reason == R.LOCAL_FAILURE
