"""First contact next to a neutral sphere (constant pressure at the inflation-pressure maximum):
the state at a tight tolerance is reached from a deeper one (``Continuation.from_above``), on the
coarse state's branch."""

from __future__ import annotations

import pytest

from membrane_cli.core.bvp import SolveFailure
from membrane_cli.core.materials import Varga, make_material
from membrane_cli.core.path_state import Continuation
from membrane_cli.core.sphere import inflation_pressure_maximum


@pytest.fixture(scope="module")
def neutral():
    J0, rho = 5.0, 0.2
    r0 = float(inflation_pressure_maximum(Varga(J0)))
    return Continuation(make_material("varga", J0), r0, rho, "constant", 1e-6, 20000, None, (), "relax")


def test_tightening_the_coarse_first_state_fails_there(neutral):
    """The case the fallback is for: refined straight (and a decade at a time) the coarse state
    at d/(2 r0) 1e-4 does not converge at 1e-6 (if it did, the fallback would not be needed)."""
    coarse = neutral.coarse_contact(1e-4)
    with pytest.raises(SolveFailure):
        neutral.tightened(coarse, 1e-4)


def test_first_contact_is_reached_from_above_on_the_coarse_branch(neutral):
    coarse = neutral.coarse_contact(1e-4)
    first = neutral.first_contact(1e-4)
    assert first.d_bar == pytest.approx(1e-4, rel=1e-12)
    assert first.state.tol == 1e-6 and first.state.rms_max <= 1e-6
    # the coarse state's branch (its pole stretch to the coarse tolerance; its force, ~1e-6
    # next to the neutral sphere, is below what tol 1e-3 resolves)
    assert first.l_bar == pytest.approx(coarse.l_bar, rel=1e-3)
    # and an equilibrium by the stress matrix's row rules (first-integral spread, boundary
    # residual), which do not depend on how it was reached
    from membrane_cli.devtools import stress as sm

    case = sm.Case(5.0, 0.2, neutral.r0, "pmax", "constant", 1e-6)
    assert sm.row_flags(first.row, case) == []
    assert first.row["first_integral_spread"] < 1e-8  # the coarse state: 4e-6


# --- a barely inflated sphere under a small indenter: reached from a more inflated one --------
def _barely(r0: float, tol: float = 1e-6) -> Continuation:
    # the path tolerance a run gives it: at most r0 - 1 (continuation.PATH_TOL_PER_STRAIN)
    return Continuation(make_material("varga", 30.0), r0, 0.005, "volume", max(tol, r0 - 1.0), 20000)


def test_barely_inflated_cold_first_contact_fails_at_every_fraction():
    """The case Continuation.from_inflated is for (the failure map's default grid, corrected
    E_p, J0 30, rho 0.005, reaches r0 1.00035): every cold coarse first contact fails."""
    P = _barely(1.00035)
    for frac in (1.0, 0.1, 0.01):
        with pytest.raises(SolveFailure):
            P.coarse_contact(1e-4 * frac)


def test_barely_inflated_first_contact_is_reached_and_is_an_equilibrium():
    P = _barely(1.00035)
    first = P.first_contact(1e-4)
    assert first.d_bar in (1e-4, 1e-5, 1e-6)
    assert first.state.rms_max <= P.tol
    from membrane_cli.devtools import stress as sm

    case = sm.Case(30.0, 0.005, P.r0, "r", "volume", P.tol)
    assert sm.row_flags(first.row, case) == []


def test_from_inflated_reaches_the_cold_guess_state_where_both_work():
    """Two routes to one state: at r0 1.0007 the cold guess converges at d/(2 r0) 1e-4, and the
    state reached from the sphere inflated to 1.0014 must be the same one."""
    P = _barely(1.0007)
    P.tol = 1e-6  # tight, to tell states apart at the scale of r0 - 1 (lam(0)/r0 - 1 = 8.45e-4)
    cold = P.tightened(P.coarse_contact(1e-4), 1e-4)
    warm = P.from_inflated(1e-4)
    assert warm.d_bar == 1e-4
    warm = P.tightened(warm, 1e-4)
    # measured: 4e-10 apart in lam(0)/r0, 5e-10 relative in p and 3e-7 in F
    assert warm.l_bar == pytest.approx(cold.l_bar, abs=1e-8)
    assert warm.state.p == pytest.approx(cold.state.p, rel=1e-6)
    assert warm.row["F_bar"] == pytest.approx(cold.row["F_bar"], rel=1e-5)
