"""The inflated sphere (d = 0): its exact row, the events it already meets, and the guess the
first indented state starts from.

Shared by the collocation path (:mod:`membrane_cli.core.continuation`) and the thesis's shooting
baseline (:mod:`membrane_cli.baselines.shooting_path`), so both begin their tables with the same
row and judge d = 0 by the same rule.
"""

from __future__ import annotations

import math

import numpy as np

from . import penetration
from .events import stop_formula
from .materials import Material
from .model import H2, LAM1, LAM2, LAM3, MU1, MU2, MU3, N_STATES, PI, TAU1, TAU2, V2, free_map
from .results import ALL_COLUMNS, Event, Stop

#: diagnostics that need a profile of the state; a path method that keeps none (the RK4
#: baseline) reports them as NaN, also on the sphere row
PROFILE_DIAGNOSTICS = ("min_tension", "min_meridional_tension", "min_hoop_tension",
                       "min_contact_pressure", "min_gap", "first_integral_spread", "rms_residual")


def penetration_energies(material: Material, rho: float) -> tuple[float | None, float | None]:
    """(E_p, E_p_thesis) / (A G) of the indenter: corrected integral 2.212 and printed 2.227.

    None for a material without an extensibility limit (neo-Hookean): no penetration energy.
    """
    J0 = material.J_limit
    if J0 is None:
        return None, None
    return (float(penetration.penetration_energy(J0, rho, formula="corrected")),
            float(penetration.penetration_energy(J0, rho, formula="thesis")))


def energy_ratio(E: float, E_p: float | None) -> float:
    """E / E_p; inf where E_p = 0 (the corrected formula's rho -> 0 limit), NaN without E_p."""
    if E_p is None:
        return math.nan
    return E / E_p if E_p else math.inf


def sphere_row(material: Material, r0: float, E_p: float | None, E_p_thesis: float | None, *,
               with_profile: bool = True) -> dict:
    """Exact row of the inflated sphere (d = 0): lam = mu = r0, p = p0 (3.12, 3.28-3.31).

    ``with_profile=False``: the columns of :data:`PROFILE_DIAGNOSTICS` are NaN, as in every
    other row of a path method that keeps no profile.
    """
    E = float(material.w(r0, r0))
    w_l, w_m = material.tensions(r0, r0)
    J0 = material.J_limit
    p0 = float(material.inflation_pressure(r0))
    row = {k: 0.0 for k in ALL_COLUMNS}
    row.update(
        d_bar=0.0, phi_c1_bar=0.0, phi_c2_bar=1.0, area_c1_pct=0.0, area_c2_pct=0.0,
        lambda_0_bar=1.0, lambda_pi_bar=1.0, p_bar=1.0, F_bar=0.0,
        u_c2_over_rho=0.0, E_over_AG=E,
        E_over_Ep=energy_ratio(E, E_p),
        # the printed E_p is never 0 (it tends to A G as rho -> 0), so no inf here
        E_over_Ep_thesis=E / E_p_thesis if E_p_thesis else math.nan,
        J_max_over_J0=r0**2 / J0 if J0 else math.nan, phi_J_max_bar=0.0, V_over_V0=1.0,
        lambda_0=r0, lambda_pi=r0, p=p0, h_d=2.0 * r0, tau_c1=0.0, phi_s_bar=math.nan,
        min_tension=float(min(w_l, w_m)), min_meridional_tension=float(w_l),
        min_hoop_tension=float(w_m), wrinkle_margin=math.nan, wrinkle_phi1_bar=math.nan,
        wrinkle_phi2_bar=math.nan, wrinkled_area_pct=math.nan, min_contact_pressure=p0,
        min_gap=0.0, first_integral_spread=0.0, volume_error=0.0, bc_residual=0.0,
        rms_residual=0.0, tol=0.0, mesh_nodes=0, solve_time_s=0.0, continuation="exact", event="",
    )
    if not with_profile:
        row.update({k: math.nan for k in PROFILE_DIAGNOSTICS})
    return row


def sphere_events(row0: dict, g0: dict, stop_on_energy: bool | str, events: list,
                  recorded_energy: set) -> Stop | None:
    """Events the inflated sphere (d = 0) already meets: local failure (r0^2 >= J0) and energy
    failure under either formula.

    Appends them to ``events``, marks ``row0["event"]``, adds the energy keys to
    ``recorded_energy`` and returns the terminal :class:`Stop`, if any.  ``stop_on_energy`` is
    False or the formula ("corrected" / "thesis") whose energy failure ends the run (True means
    "corrected").
    """
    formula_ends = stop_formula(stop_on_energy)
    pre = []
    if g0.get("local_failure", 1.0) <= 0.0:
        pre.append(("local_failure", None))
    for key in ("energy_failure:corrected", "energy_failure:thesis"):
        if g0.get(key, 1.0) <= 0.0:
            pre.append(("energy_failure", key.split(":")[1]))
            recorded_energy.add(key)
    terminal0 = None
    for kind, formula in pre:
        term = kind == "local_failure" or formula == formula_ends
        events.append(Event(kind, 0.0, formula, term, True, dict(row0)))
        if term and terminal0 is None:
            terminal0 = kind
    if pre:
        row0["event"] = ";".join(k if f is None else f"{k}:{f}" for k, f in pre)
    if terminal0 is None:
        return None
    return Stop(terminal0, 0.0, "already met by the inflated sphere, before indentation",
                dict(row0))


def first_contact_edges(r0: float, rho: float, d_bar: float) -> tuple[float, float]:
    """Contact edges (phi_c1, phi_c2) of the first indented state, a guess for small d_bar.

    The edges open like sqrt(d) with the logarithm of a point-loaded membrane:
    pi - phi_c2 = sqrt(2 d_bar / (k ln(C / d_bar))) and phi_c1 = (pi - phi_c2) sqrt(rho / (rho + r0)),
    k = 1.15 and C = 2.2 r0^2 fitted to converged states (J0 = 5, 15; r0 = 1.2-2.5; rho = 0.1-1;
    d_bar = 1e-3, 1e-2: the ratio phi_c1 / (pi - phi_c2) matched to 1%, the support angle to
    about 10%).  A plain sqrt(d) guess puts the edge of a small indenter's contact beyond its
    equator.  The guess only has to put Newton in the basin.
    """
    psi_c2 = math.sqrt(2.0 * d_bar / max(1.15 * math.log(2.2 * r0**2 / d_bar), 1.0))
    return psi_c2 * math.sqrt(rho / (rho + r0)), PI - psi_c2


def sphere_guess(r0: float, rho: float, a: float, b: float, h_d: float, m: int = 41):
    """Collocation guess (mesh s, states y) from the inflated sphere cut at contact edges a, b
    with the tip at height h_d (three-region layout of :mod:`membrane_cli.core.model`)."""
    s = np.linspace(0.0, 1.0, m)
    y = np.zeros((N_STATES, m))

    def vol(phi):  # V(phi)/V0 of the sphere cut at phi
        return 0.75 * (2.0 / 3.0 - np.cos(phi) + np.cos(phi) ** 3 / 3.0)

    phi1 = s * a
    y[LAM1] = y[MU1] = r0
    y[TAU1] = -r0 * phi1 / rho
    t1 = -r0 * a / rho
    phi2 = free_map(s, a, b)[0]
    y[LAM2] = y[MU2] = r0
    y[TAU2] = phi2 + (1.0 - s) * (t1 - a) + s * (PI - b)
    h0 = h_d + rho * (1.0 - math.cos(t1))
    y[H2] = r0 * (1.0 + np.cos(phi2)) + (1.0 - s) * (h0 - r0 * (1.0 + math.cos(a))) \
        - s * r0 * (1.0 + math.cos(b))
    y[V2] = vol(phi2)
    y[LAM3] = y[MU3] = r0
    return s, y


def inflation_pressure_maximum(material: Material) -> float:
    """r0 at the maximum of the inflation pressure p0(r0) (3.12): beyond it a sphere held at a
    fixed pressure is on the falling branch, unstable.

    Varga: the closed form of :func:`~membrane_cli.core.critical.pressure_maximum`; neo-Hookean:
    p0 = 2 (1/r0 - 1/r0^7) is largest at r0 = 7^(1/6).
    """
    if material.J_limit is None:
        return 7.0 ** (1.0 / 6.0)
    from .critical import pressure_maximum

    return float(pressure_maximum(material.J_limit)[0])


def unstable_sphere_note(material: Material, r0: float, pressure: str) -> str:
    """Why a constant-pressure case cannot be indented: "; r0 = ... lies beyond the
    inflation-pressure maximum r0 = ... (material)" where r0 is past it under constant
    pressure, else ""."""
    if pressure != "constant":
        return ""
    r0_max = inflation_pressure_maximum(material)
    if r0 <= r0_max:
        return ""
    of = "" if material.J_limit is None else f", J0 = {material.J_limit:g}"
    return (f"; r0 = {r0:g} lies beyond the inflation-pressure maximum r0 = {r0_max:.6g} "
            f"({material.name}{of})")
