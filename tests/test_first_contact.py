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
