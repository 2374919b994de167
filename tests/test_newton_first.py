"""Warm solves below tol 1e-3: Newton on the guess's mesh before solve_bvp refines it (issue 16).

solve_bvp takes the residuals left after its four Newton Jacobians for discretisation error, so a
warm guess that Newton needs longer for came back on a mesh doubled or tripled everywhere, and a
path at tol 1e-6 carried 10-20 times the nodes it needed: the barely inflated spheres of the
stress matrix (r0 1.001, 1.01) ran over its 60 s cap (J0 15, rho 0.05, r0 1.01: 84 s, 11,734
nodes).  :func:`membrane_cli.core.bvp._newton_first` runs Newton on the guess's mesh first and
gives up a Newton that stalls far from a solution there (status 4), so the step is cut.
"""

from __future__ import annotations

import numpy as np
import pytest

from membrane_cli.core.bvp import SolveFailure
from membrane_cli.core.continuation import Continuation, full_params
from membrane_cli.core.materials import Varga
from membrane_cli.devtools import stress as sm


@pytest.fixture(scope="module")
def main_state():
    """The main case (J0 15, rho 0.5, r0 1.5, volume) at d/(2 r0) = 0.05, tol 1e-6."""
    P = Continuation(Varga(15.0), 1.5, 0.5, "volume", 1e-6, 20000)
    pt = P.first_contact(1e-3)
    for d in (0.01, 0.05):
        pt = P.solve("d", d, pt.state.x, pt.state.y, full_params(pt))
    return P, pt


def test_a_warm_guess_newton_needs_longer_for_keeps_its_mesh(main_state):
    """phi_c1 three times too large: Newton needs more than solve_bvp's four Jacobians (which
    then tripled the mesh to 811 nodes); on the guess's mesh it converges to the same state."""
    P, pt = main_state
    guess = full_params(pt)
    guess[0] *= 3.0
    got = P.solve("d", pt.d_bar, pt.state.x, pt.state.y, guess)
    assert got.state.x.size <= 1.1 * pt.state.x.size
    assert got.state.rms_max <= 1e-6
    for key in ("p", "F_bar", "phi_c1_bar", "lambda_0_bar"):
        assert got.row[key] == pytest.approx(pt.row[key], rel=1e-6), key


def test_a_newton_that_stalls_far_off_is_given_up(main_state):
    """Every stretch of the guess 1.5 times too large: Newton stalls far above the guess's
    tolerance on its mesh, and the solve gives up there (status 4) instead of refining."""
    P, pt = main_state
    with pytest.raises(SolveFailure) as info:
        with np.errstate(all="ignore"):
            P.solve("d", pt.d_bar, pt.state.x, 1.5 * pt.state.y, full_params(pt))
    assert info.value.status == 4


def test_a_barely_inflated_sphere_reaches_its_stop_at_tol_1e_6_on_few_nodes():
    """J0 15, rho 0.05, r0 1.01 (volume) at tol 1e-6, as the stress matrix runs it: the
    meridian goes slack where tol 1e-8 puts it (0.0715496026), on a few hundred nodes (11,734
    and 84 s before), every row passing the matrix's rules."""
    case = sm.Case(15.0, 0.05, 1.01, "1.01", "volume", 1e-6)
    s, _ = sm.run_case(case)
    assert s["stop_reason"] == "slack_meridian", s.get("message")
    assert s["stop_d_bar"] == pytest.approx(0.0715496026, abs=2e-8)
    assert s["max_mesh_nodes"] < 1500
    assert s["n_flagged_rows"] == 0


def test_first_contact_at_the_pressure_maximum_refines_from_newtons_first_iterate():
    """J0 15, rho 0.2, constant pressure at the inflation-pressure maximum (a neutral sphere):
    the first state at tol 1e-6 refined from Newton's iterate on the coarse mesh after a second,
    drifting Newton call there exceeded the node cap (a solver failure at first contact); refined
    as solve_bvp goes on from its first Newton, it converges (and the path folds at 0.5655265)."""
    from membrane_cli.core.sphere import inflation_pressure_maximum

    mat = Varga(15.0)
    P = Continuation(mat, float(inflation_pressure_maximum(mat)), 0.2, "constant", 1e-6, 20000)
    pt = P.first_contact(1e-4)
    assert pt.state.tol == 1e-6 and pt.d_bar == pytest.approx(1e-4, rel=1e-9)
    assert pt.row["rms_residual"] <= 1e-6
