"""Events along a path: their functions, which of them end a run, and root finding between states.

An event function g is > 0 before its event and <= 0 at and after it.  Keys are the event kind,
or ``kind:formula`` for the two energy failures (``energy_failure:corrected``,
``energy_failure:thesis``), ``end_reached`` and ``profile:i`` (the i-th requested displacement).
Every path method (the collocation core and the shooting baseline) uses these functions, the
terminal rule, the stop texts and the root finder, so both decide alike.
"""

from __future__ import annotations

from typing import Callable, Iterable

from . import results as R
from .materials import Material
from .model import PI

#: overlap beyond which the free membrane counts as touching indenter or support (R = 1).  The
#: free membrane leaves both contacts tangentially, so its clearance next to an edge is
#: O(distance^2) and within the solution's error of 0; positions of a path state at tol 1e-3 are
#: ~1e-6 R off, and a real overlap, past a contact the model does not hold, grows far beyond it.
GAP_SLACK = 1e-5

#: event kinds that end a run whenever they are met (energy failure only when asked, shank
#: contact only with ``stop_at_shank``: by default the four-region model goes on)
TERMINAL = (R.LOCAL_FAILURE, R.WRINKLING, R.SLACK_MERIDIAN, R.WRINKLED_CONTACT, R.CONTACT_LOSS,
            R.SHANK_CONTACT, R.BOTTOMED_OUT, R.STRETCH_LIMIT)


#: relative gap (of the free membrane's width phi_c2 - phi_c1) at which a wrinkled zone counts as
#: touching a contact edge.  The zone model cannot be solved with a taut part of zero width (the
#: zone would have to enter the contact), so the event is located at this small gap instead of at
#: 0; measured: states with gaps ~1e-7 still converge.
WRINKLE_GAP = 1e-5
#: the end of a wrinkled_contact stop's message where no step converged any more next to the
#: contact (PathRun.stuck), rather than at a located event (run_indentation checks it)
NO_CLOSER = " (the zone model converges no closer)"
#: the same where the zone's edge has been that near the contact since the zone opened (a zone
#: born next to the contact): there a step that no longer converges need not be the contact,
#: and run_indentation tries a looser path tolerance
NO_CLOSER_FROM_ONSET = " (the zone model converges no closer; its edge has been that near the contact since the zone opened)"
#: relative width at which a closing zone is handed back to the taut model, and the width a zone
#: must have reached before (a zone is born ~1e-4 wide, and near zero width its edge slopes drown
#: in the path tolerance's noise, so closing is watched only for zones that were wide)
UNWRINKLE_WIDTH = 1e-3
UNWRINKLE_ARMED = 1e-2

#: what a run does at wrinkling onset: go on with the tension-field zone model, or stop
WRINKLING_MODES = ("relax", "stop")

#: what each stop means, for the stop message (one table for every path method)
STOP_TEXT = {
    R.LOCAL_FAILURE: "max J reached J0: local loss of convexity (2.96)",
    R.ENERGY_FAILURE: "stored energy reached the penetration energy",
    R.WRINKLING: "a principal tension reached zero: wrinkling (not modelled)",
    R.SLACK_MERIDIAN: "the meridional tension reached zero: the membrane is slack (tension-field "
                      "theory carries no compression in either direction)",
    R.WRINKLED_CONTACT: "the wrinkled zone reached the edge of a contact region (wrinkles in "
                        "contact with the indenter or the support are not modelled)",
    R.CONTACT_LOSS: "the contact pressure reached zero inside a contact region",
    R.SHANK_CONTACT: "the contact edge reached the cap's equator: the cylinder would touch",
    R.BOTTOMED_OUT: "the indenter reached the support, or the free membrane touched a rigid body",
    R.END_REACHED: "requested end displacement",
    R.LIMIT_POINT: "the path folds back in d (a limit point): no equilibrium at a larger "
                   "displacement nearby, the membrane would snap",
    R.STRETCH_LIMIT: "the pole stretch lam(0) reached the stretch limit: a material without an "
                     "extensibility limit has no local failure, and past this its pole stretches "
                     "without bound at a nearly constant force (not followed)",
    R.UNSTABLE_SPHERE: "under constant pressure the inflated sphere lies past the "
                       "inflation-pressure maximum (3.12), where it is unstable before any indentation",
}


def stop_text(kind: str, material: Material) -> str:
    """The stop message of ``kind``; the stretch limit's names its value."""
    text = STOP_TEXT.get(kind, kind)
    if kind == R.STRETCH_LIMIT:
        text = text.replace("the stretch limit", f"the stretch limit {material.stretch_limit:g}", 1)
    return text


def failure_functions(row: dict, material: Material) -> dict[str, float]:
    """Local failure (max J = J0, 2.96) and energy failure (E = E_p, both formulas); for a
    material without an extensibility limit (``J_limit`` None) its ``stretch_limit`` on the pole
    stretch lam(0) instead."""
    if material.J_limit is None:
        return {R.STRETCH_LIMIT: 1.0 - row["lambda_0"] / material.stretch_limit}
    return {
        R.LOCAL_FAILURE: 1.0 - row["J_max_over_J0"],
        "energy_failure:corrected": 1.0 - row["E_over_Ep"],
        "energy_failure:thesis": 1.0 - row["E_over_Ep_thesis"],
    }


def shank_function(row: dict) -> float:
    """tau(phi_c1) + pi/2: the contact edge reaches the cap's equator at 0."""
    return row["tau_c1"] + PI / 2.0


def target_functions(row: dict, until: float | None, profiles_at: Iterable[float]) -> dict:
    """The displacements a run lands on: ``end_reached`` and ``profile:i``."""
    g = {}
    if until is not None:
        g[R.END_REACHED] = until - row["d_bar"]
    for i, dp in enumerate(profiles_at):
        g[f"profile:{i}"] = dp - row["d_bar"]
    return g


def zone_width(row: dict) -> float:
    """Width of the wrinkled zone relative to the free membrane's."""
    return ((row["wrinkle_phi2_bar"] - row["wrinkle_phi1_bar"])
            / (row["phi_c2_bar"] - row["phi_c1_bar"]))


def wrinkle_functions(row: dict, closing: bool) -> dict[str, float]:
    """Events of a wrinkled zone: its edge reaching a contact edge (``wrinkled_contact``, at
    the relative gap :data:`WRINKLE_GAP`) and, when ``closing`` is watched, the zone closing
    (``unwrinkling``, at the relative width :data:`UNWRINKLE_WIDTH`)."""
    c1, c2 = row["phi_c1_bar"], row["phi_c2_bar"]
    w1, w2 = row["wrinkle_phi1_bar"], row["wrinkle_phi2_bar"]
    g = {R.WRINKLED_CONTACT: min(w1 - c1, c2 - w2) / ((c2 - c1) * WRINKLE_GAP) - 1.0}
    if closing:
        g[R.UNWRINKLING] = zone_width(row) / UNWRINKLE_WIDTH - 1.0
    return g


def stop_formula(stop_on_energy: bool | str) -> str | None:
    """The E_p formula whose energy failure ends a run: ``stop_on_energy`` is False, True (the
    corrected formula) or a formula name."""
    if stop_on_energy is True:
        return "corrected"
    return stop_on_energy or None


def is_terminal(key: str, stop_on_energy: bool | str, stop_at_shank: bool = True) -> bool:
    """Does the event ``key`` end the run?"""
    kind, _, sub = key.partition(":")
    if kind == R.ENERGY_FAILURE:
        return sub == stop_formula(stop_on_energy)
    if kind == R.SHANK_CONTACT:
        return stop_at_shank
    return kind in TERMINAL or kind == R.END_REACHED


def crossing_order(crossed: Iterable[str], g_a: dict, g_b: dict) -> list[str]:
    """The crossed keys in the order a linear interpolation of their functions between the two
    states predicts (an event missing at a counts as far away)."""

    def estimate(key):
        ga, gb = g_a.get(key, 1.0), g_b[key]
        return ga / (ga - gb) if ga != gb else 1.0

    return sorted(crossed, key=estimate)


def illinois(f: Callable[[float], float], xa: float, fa: float, xb: float, fb: float, *,
             xtol: float, ftol: float, maxiter: int = 60) -> float:
    """Root of f in [xa, xb] by the Illinois variant of regula falsi, from known end values.

    The path already measured g at both ends of the step, so unlike ``brentq`` nothing is
    re-evaluated there: every evaluation is a BVP (or shooting) solve.  Superlinear (order
    ~1.44) and always bracketed.
    """
    side = 0
    for _ in range(maxiter):
        xc = xb - fb * (xb - xa) / (fb - fa)
        fc = f(xc)
        if abs(fc) <= ftol or abs(xb - xa) <= xtol or abs(xc - xb) <= xtol:
            return xc
        if fc * fb < 0.0:
            xa, fa = xb, fb
            side = 0
        else:
            fa = fa * 0.5 if side == -1 else fa
            side = -1
        xb, fb = xc, fc
    return xb
