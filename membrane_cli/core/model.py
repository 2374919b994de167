"""The indentation boundary-value problem in the form scipy's ``solve_bvp`` takes.

Symbols: the table of :mod:`membrane_cli.core` (thesis numbering; nondimensional, R = 1, G = 1).

Equations: lam' (2.173), tau' (2.174), mu' (2.172), h' = -lam sin(tau) (2.180),
V' = pi u^2 lam sin(tau) (the disk sum 3.13 written along the meridian).  The stored energy
E = 2 pi int w sin(phi) dphi is a quadrature of the converged solution (``measures.stored_energy``):
carrying it as three more states made every Newton step about 1.6 times dearer for no gain in
accuracy.

Three regions, one interval
---------------------------
Each region is mapped onto s in [0, 1] and the three state vectors are stacked, so one
``solve_bvp`` call solves the whole free-boundary problem with phi_c1, phi_c2 (and p, and the tip
height when the pole stretch is prescribed) as unknown parameters:

======  ====================  =======================================  =====================
region  phi(s)                states                                   contact
======  ====================  =======================================  =====================
1 cap   s phi_c1              lam, mu, tau, v                          tau' = -lam / rho
2 free  z(phi) linear in s,   lam, mu, tau, h, v                       p_c = 0
        z = logit(phi/pi) + KAPPA phi
3 base  pi - s (pi - phi_c2)  lam, mu                                  tau = pi, h = 0
======  ====================  =======================================  =====================

Region 3 runs *from* the pole phi = pi, so both poles sit at s = 0 and sin(phi) near phi = pi is
computed from the distance to the pole, sin(s (pi - phi_c2)), never from phi itself (docs/formulation.md).
The hoop stretch mu, not u, is the state everywhere: u = mu sin(phi) near a pole would divide the
absolute error of u by a small number.  At the poles mu = lam (boundary condition) and
lam' = mu' = 0 (removable singularities).  ``v = V / V0`` is a quadrature state, so the volume
constraint is a boundary condition.

The free region's map (:func:`free_map`) grades the resolution towards small contacts: near a
small contact the free membrane varies on the scale of the contact itself, so a uniform map in
phi would leave the mesh refinement to resolve a layer phi_c1 wide.

On the cap the height is algebraic, h = h_d + rho (1 - cos tau), so region 1 carries no h; on the
support tau = pi and h = 0, so region 3 carries neither.

Four regions: contact with the shank
------------------------------------
When the contact edge reaches the cap's equator (tau = -pi/2) the membrane goes on along the
cylinder.  The thesis's three-region model stops holding there; its penetrated state (2.201) is
exactly this contact.  With ``shank=True`` a fourth region [phi_s, phi_c1] lies between cap and
free membrane: u = rho, so mu = rho / sin(phi) is algebraic, tau = -pi/2, h' = lam, and lam obeys
(2.173) with cos(tau) = 0 (frictionless: (w_lam sin phi)' = 0 is *not* assumed, it follows).  The
cap then ends at phi_s where tau = -pi/2, an extra unknown parameter with the extra condition
tau(phi_s) = -pi/2; the contact pressure on the shank is p + w_mu / (lam rho) > 0.

======  ========================  ======================  =================================
region  phi(s)                    states                  contact
======  ========================  ======================  =================================
1 cap   s phi_s                   lam, mu, tau, v         tau' = -lam / rho, ends at tau = -pi/2
S shank phi_s + s (phi_c1-phi_s)  lam, h, v               u = rho, tau = -pi/2
======  ========================  ======================  =================================

A hoop-wrinkled zone (tension-field theory, docs/formulation.md "Past wrinkling")
-------------------------------------------------------------------------------
With ``wrinkled=True`` the free membrane is split at two more unknown angles
phi_c1 < phi_w1 < phi_w2 < phi_c2 into a taut part, the wrinkled zone W and a taut outer part O,
each on the graded map of its own ends and each with the free region's states (lam, mu, tau, h,
v).  In W the hoop tension is zero and the energy is the relaxed w*(lam) = w(lam, mu*(lam)), so
(2.173) and (2.174) become

    lam' = -N1 cos(phi) / (N1' sin(phi)),     tau' = lam mu p / N1,     N1 = dw*/dlam,

where mu = u / sin(phi) is the *geometric* hoop stretch of the mean surface (below mu*(lam); the
wrinkles take up the difference) and still obeys (2.172).  All five states are continuous at
phi_w1 and phi_w2, and at each edge mu = mu*(lam) (the hoop tension of the taut side vanishes
there): two more conditions for the two more unknowns.  The zone edges are parametrised so that
their order can not flip during Newton iterations (a zone born with zero width would otherwise
turn inside out):

    phi_w1 = phi_c1 + (phi_c2 - phi_c1) expit(z1),   phi_w2 = phi_w1 + (phi_c2 - phi_w1) expit(z2).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np

from . import kernel
from .kernel import compiled_rhs
from .materials import Material

PI = np.pi


@dataclass(frozen=True)
class Layout:
    """Row indices of each region's states in the stacked state vector."""

    cap: tuple  # lam, mu, tau, v
    shank: tuple | None  # lam, h, v
    free: tuple  # lam, mu, tau, h, v  (from phi_c1: to phi_c2, or to phi_w1 when wrinkled)
    base: tuple  # lam, mu
    n: int
    zone: tuple | None = None  # wrinkled zone [phi_w1, phi_w2]: lam, mu, tau, h, v
    outer: tuple | None = None  # taut free membrane [phi_w2, phi_c2]: lam, mu, tau, h, v

    @property
    def blocks(self) -> tuple:
        """The (start, stop) rows of each region, in order: the right-hand side's Jacobian is
        block-diagonal in them (each region its own ODE system on the mesh)."""
        regions = [r for r in (self.cap, self.shank, self.free, self.zone, self.outer, self.base)
                   if r is not None]
        return tuple(sorted((r[0], r[-1] + 1) for r in regions))

    @property
    def last_free(self) -> tuple:
        """The free-membrane region that ends at phi_c2 (force, volume, support conditions)."""
        return self.free if self.outer is None else self.outer


LAYOUT3 = Layout((0, 1, 2, 3), None, (4, 5, 6, 7, 8), (9, 10), 11)
LAYOUT4 = Layout((0, 1, 2, 3), (4, 5, 6), (7, 8, 9, 10, 11), (12, 13), 14)
#: with a wrinkled zone in the free membrane (without and with the shank)
LAYOUT3W = Layout((0, 1, 2, 3), None, (4, 5, 6, 7, 8), (19, 20), 21,
                  zone=(9, 10, 11, 12, 13), outer=(14, 15, 16, 17, 18))
LAYOUT4W = Layout((0, 1, 2, 3), (4, 5, 6), (7, 8, 9, 10, 11), (22, 23), 24,
                  zone=(12, 13, 14, 15, 16), outer=(17, 18, 19, 20, 21))

# State layout of the three-region problem (indices into y, shape (N_STATES, m)).
LAM1, MU1, TAU1, V1 = LAYOUT3.cap
LAM2, MU2, TAU2, H2, V2 = LAYOUT3.free
LAM3, MU3 = LAYOUT3.base
N_STATES = LAYOUT3.n


@dataclass(frozen=True)
class Problem:
    """One boundary-value problem: material, geometry, pressure mode, control, layout.

    pressure  ``"volume"`` (V = V0, p unknown) or ``"constant"`` (p = p_fixed, permeable membrane)
    control   ``"d"``: tip height ``h_d`` prescribed; ``"lambda_0"``: pole stretch ``lam0``
              prescribed and ``h_d`` unknown (passes the near-vertical rise of lam0 at failure);
              ``"cap_equator"`` (three regions only): the contact edge at the cap's equator,
              tau(phi_c1) = -pi/2, and ``h_d`` unknown: the state of shank contact itself, in
              one solve (the shank function :func:`~.events.shank_function` is that condition)
    shank     four regions (membrane on the cylinder, see the module docstring)
    wrinkled  a hoop-wrinkled zone [phi_w1, phi_w2] inside the free membrane

    Unknown parameters, in order: logit(phi_s/pi) (shank only), logit(phi_c1/pi),
    logit(phi_c2/pi), then z1, z2 of the zone edges (wrinkled only, see the module docstring),
    then p (volume mode), then h_d (lambda_0 and cap_equator modes).  The logits keep
    0 < phi_s < phi_c1 < phi_c2 < pi through every Newton iterate (the free-region map needs it)
    and resolve contact angles near the poles in relative terms.
    """

    material: Material
    r0: float
    rho: float
    pressure: str = "volume"
    control: str = "d"
    h_d: float = 0.0  # used when control == "d"
    lam0: float = 1.0  # used when control == "lambda_0"
    p_fixed: float = 0.0  # used when pressure == "constant"
    shank: bool = False
    wrinkled: bool = False

    def __post_init__(self):
        if self.control not in ("d", "lambda_0", "cap_equator"):
            raise ValueError(f"unknown control {self.control!r}")
        if self.control == "cap_equator" and self.shank:
            raise ValueError("the cap_equator control is the three-region model's shank contact")

    # --- parameter bookkeeping -------------------------------------------------------------
    @cached_property
    def layout(self) -> Layout:
        if self.wrinkled:
            return LAYOUT4W if self.shank else LAYOUT3W
        return LAYOUT4 if self.shank else LAYOUT3

    @cached_property
    def n_states(self) -> int:
        return self.layout.n

    @cached_property
    def V0(self) -> float:
        return 4.0 * PI * self.r0**3 / 3.0

    @cached_property
    def n_edges(self) -> int:
        return 3 if self.shank else 2

    @cached_property
    def n_zone(self) -> int:
        return 2 if self.wrinkled else 0

    @cached_property
    def n_params(self) -> int:
        return (self.n_edges + self.n_zone + (self.pressure == "volume")
                + (self.control != "d"))

    @cached_property
    def i_p(self) -> int | None:
        return self.n_edges + self.n_zone if self.pressure == "volume" else None

    @cached_property
    def i_hd(self) -> int | None:
        return self.n_params - 1 if self.control != "d" else None

    def edges(self, params):
        """Return ``(phi_s, phi_c1, phi_c2, p, h_d)``; phi_s is None without the shank."""
        e = PI * _expit(np.asarray(params[: self.n_edges], dtype=float))
        phs = e[0] if self.shank else None
        a, b = e[-2], e[-1]
        p = params[self.i_p] if self.pressure == "volume" else self.p_fixed
        h_d = params[self.i_hd] if self.control != "d" else self.h_d
        return phs, a, b, p, h_d

    def unpack(self, params):
        """Return ``(phi_c1, phi_c2, p, h_d)`` from the unknown-parameter vector."""
        _, a, b, p, h_d = self.edges(params)
        return a, b, p, h_d

    def zone_edges(self, params):
        """Return ``(phi_w1, phi_w2)`` of the wrinkled zone (None without one)."""
        if not self.wrinkled:
            return None
        return self._zone_chain(params)[:2]

    def _zone_chain(self, params):
        """phi_w1, phi_w2 and their derivatives with respect to phi_c1 (a), phi_c2 (b), z1, z2.

        Returns ``(w1, w2, d)`` with ``d[(edge, var)]``, edge in "w1", "w2", var in "a", "b",
        "z1", "z2"; a and b are the angles themselves (their logits are applied later).
        """
        _, a, b, _, _ = self.edges(params)
        z1, z2 = (float(v) for v in params[self.n_edges: self.n_edges + 2])
        q1, q2 = float(_expit(z1)), float(_expit(z2))
        w1 = a + (b - a) * q1
        w2 = w1 + (b - w1) * q2
        d = {("w1", "a"): 1.0 - q1, ("w1", "b"): q1, ("w1", "z1"): (b - a) * q1 * (1.0 - q1),
             ("w1", "z2"): 0.0}
        for v in ("a", "b", "z1"):
            d[("w2", v)] = (1.0 - q2) * d[("w1", v)]
        d[("w2", "b")] += q2
        d[("w2", "z2")] = (b - w1) * q2 * (1.0 - q2)
        return w1, w2, d

    def pack(self, phi_c1, phi_c2, p, h_d, phi_s=None, phi_w=None) -> np.ndarray:
        """Unknown-parameter vector; ``phi_w = (phi_w1, phi_w2)`` when wrinkled."""
        out = []
        if self.shank:
            out.append(float(_logit(phi_s / PI)))
        out += [float(_logit(phi_c1 / PI)), float(_logit(phi_c2 / PI))]
        if self.wrinkled:
            w1, w2 = phi_w
            out += [float(_logit((w1 - phi_c1) / (phi_c2 - phi_c1))),
                    float(_logit((w2 - w1) / (phi_c2 - w1)))]
        if self.pressure == "volume":
            out.append(p)
        if self.control != "d":
            out.append(h_d)
        return np.array(out, dtype=float)

    # --- the pieces shared by the regions ---------------------------------------------------
    def _stretch_rhs(self, lam, mu, ct, st, S, C, pole):
        """lam' (2.173) and mu' (2.172) per unit phi, with the removable pole singularity."""
        w_l, w_m, w_ll, w_lm, w_mm = self.material.second(lam, mu)
        Sx = S if pole is None else np.where(pole, 1.0, S)
        N = (w_m - lam * w_lm) * ct - (w_l - mu * w_lm) * C
        L = _zero_at(N / (w_ll * Sx), pole)
        M = _zero_at((lam * ct - mu * C) / Sx, pole)
        return L, M, (w_l, w_m, w_ll, w_lm, w_mm), Sx

    def _stretch_jac(self, lam, mu, ct, st, S, C, pole, L, M, der, Sx):
        """Partial derivatives of (L, M) with respect to lam, mu, tau and phi."""
        w_l, w_m, w_ll, w_lm, w_mm = der
        w_lll, w_llm, w_lmm, _ = self.material.third(lam, mu)
        inv = _zero_at(1.0 / (w_ll * Sx), pole)
        dN_dl = -lam * w_llm * ct - (w_ll - mu * w_llm) * C
        dN_dm = (w_mm - lam * w_lmm) * ct + mu * w_lmm * C
        dN_dt = -(w_m - lam * w_lm) * st
        dN_dp = (w_l - mu * w_lm) * S
        cot = _zero_at(C / Sx, pole)
        L_l = dN_dl * inv - L * w_lll / w_ll
        L_m = dN_dm * inv - L * w_llm / w_ll
        L_t = dN_dt * inv
        L_p = dN_dp * inv - L * cot
        iS = _zero_at(1.0 / Sx, pole)
        M_l = ct * iS
        M_m = -C * iS
        M_t = -lam * st * iS
        M_p = _zero_at(mu - M * cot, pole)
        return (L_l, L_m, L_t, L_p), (M_l, M_m, M_t, M_p)

    # --- regions: each returns f (k, m) and, with jac, (J (k, k, m), {endpoint: df (k, m)}) ---
    def _cap(self, s, y, e, jac, pole):
        """On the cap, phi = s e (e = phi_c1, or phi_s with the shank)."""
        lam, mu, tau = y[0], y[1], y[2]
        phi = s * e
        S, C = np.sin(phi), np.cos(phi)
        ct, st = np.cos(tau), np.sin(tau)
        L, M, der, Sx = self._stretch_rhs(lam, mu, ct, st, S, C, pole)
        kV = PI / self.V0
        u2 = (mu * S) ** 2
        g = np.array([L, M, -lam / self.rho, kV * u2 * lam * st])
        f = e * g
        if not jac:
            return f, None
        (L_l, L_m, L_t, L_p), (M_l, M_m, M_t, M_p) = self._stretch_jac(
            lam, mu, ct, st, S, C, pole, L, M, der, Sx)
        J = np.zeros((4, 4, s.size))
        J[0, 0], J[0, 1], J[0, 2] = e * L_l, e * L_m, e * L_t
        J[1, 0], J[1, 1], J[1, 2] = e * M_l, e * M_m, e * M_t
        J[2, 0] = -e / self.rho
        J[3, 0] = e * kV * u2 * st
        J[3, 1] = e * kV * 2.0 * mu * S**2 * lam * st
        J[3, 2] = e * kV * u2 * lam * ct
        g_phi = np.array([L_p, M_p, 0.0 * s, kV * 2.0 * mu**2 * S * C * lam * st])
        return f, (J, {"end": g + e * s * g_phi})  # f = e g(phi = s e)

    def _shank(self, s, y, a, b, jac):
        """On the cylinder, phi = a + s (b - a) from phi_s to phi_c1: mu = rho / sin(phi)."""
        lam = y[0]
        phi = a + s * (b - a)
        S, C = np.sin(phi), np.cos(phi)
        mu = self.rho / S
        L, _, der, Sx = self._stretch_rhs(lam, mu, 0.0, -1.0, S, C, None)
        kV = PI / self.V0
        D = b - a
        g = np.array([L, lam, -kV * self.rho**2 * lam])
        f = D * g
        if not jac:
            return f, None
        (L_l, L_m, _, L_p), _ = self._stretch_jac(lam, mu, 0.0, -1.0, S, C, None, L, 0.0 * L,
                                                  der, Sx)
        L_phi = L_p + L_m * (-mu * C / S)  # mu = rho / sin(phi) moves with phi
        J = np.zeros((3, 3, s.size))
        J[0, 0] = D * L_l
        J[1, 0] = D
        J[2, 0] = -D * kV * self.rho**2
        g_phi = np.array([L_phi, 0.0 * s, 0.0 * s])
        return f, (J, {"start": -g + D * (1.0 - s) * g_phi, "end": g + D * s * g_phi})

    def _free(self, s, y, a, b, p, jac):
        """Free membrane on the graded map from phi_c1 to phi_c2 (p_c = 0)."""
        lam, mu, tau = y[0], y[1], y[2]
        phi, D = free_map(s, a, b)
        S, C = np.sin(phi), np.cos(phi)
        ct, st = np.cos(tau), np.sin(tau)
        L, M, der, Sx = self._stretch_rhs(lam, mu, ct, st, S, C, None)
        w_l, w_m, w_ll, w_lm, w_mm = der
        kV = PI / self.V0
        T = (lam * mu * p - w_m * st / S) / w_l
        u2 = (mu * S) ** 2
        g = np.array([L, M, T, -lam * st, kV * u2 * lam * st])
        f = D * g
        if not jac:
            return f, None
        (L_l, L_m, L_t, L_p), (M_l, M_m, M_t, M_p) = self._stretch_jac(
            lam, mu, ct, st, S, C, None, L, M, der, Sx)
        T_l = (mu * p - w_lm * st / S - T * w_ll) / w_l
        T_m = (lam * p - w_mm * st / S - T * w_lm) / w_l
        T_t = (-w_m * ct / S) / w_l
        T_p = (w_m * st * C / S**2) / w_l
        J = np.zeros((5, 5, s.size))
        J[0, 0], J[0, 1], J[0, 2] = D * L_l, D * L_m, D * L_t
        J[1, 0], J[1, 1], J[1, 2] = D * M_l, D * M_m, D * M_t
        J[2, 0], J[2, 1], J[2, 2] = D * T_l, D * T_m, D * T_t
        J[3, 0], J[3, 2] = -D * st, -D * lam * ct
        J[4, 0] = D * kV * u2 * st
        J[4, 1] = D * kV * 2.0 * mu * S**2 * lam * st
        J[4, 2] = D * kV * u2 * lam * ct
        g_phi = np.array([L_p, M_p, T_p, 0.0 * s, kV * 2.0 * mu**2 * S * C * lam * st])
        phi_a, phi_b, D_a, D_b = free_map_derivatives(s, a, b, phi)
        d_p = np.zeros_like(g)
        d_p[2] = D * lam * mu / w_l
        return f, (J, {"start": D_a * g + D * g_phi * phi_a, "end": D_b * g + D * g_phi * phi_b,
                       "p": d_p})

    def _zone(self, s, y, a, b, p, jac):
        """Hoop-wrinkled zone on the graded map from phi_w1 to phi_w2: T2 = 0, energy w*(lam).

        lam' = -N1 cos(phi) / (N1' sin(phi)) ((N1 sin phi)' = 0: (2.190) with w_mu = 0),
        tau' = lam mu p / N1 ((2.174) with w_mu = 0), mu the geometric hoop stretch (2.172).
        """
        lam, mu, tau = y[0], y[1], y[2]
        phi, D = free_map(s, a, b)
        S, C = np.sin(phi), np.cos(phi)
        ct, st = np.cos(tau), np.sin(tau)
        N1, N1p, N1pp = self.material.relaxed(lam)
        kV = PI / self.V0
        L = -N1 * C / (N1p * S)
        M = (lam * ct - mu * C) / S
        T = lam * mu * p / N1
        u2 = (mu * S) ** 2
        g = np.array([L, M, T, -lam * st, kV * u2 * lam * st])
        f = D * g
        if not jac:
            return f, None
        J = np.zeros((5, 5, s.size))
        J[0, 0] = -D * (C / S) * (1.0 - N1 * N1pp / N1p**2)
        J[1, 0], J[1, 1], J[1, 2] = D * ct / S, -D * C / S, -D * lam * st / S
        J[2, 0], J[2, 1] = D * (mu * p - T * N1p) / N1, D * lam * p / N1
        J[3, 0], J[3, 2] = -D * st, -D * lam * ct
        J[4, 0] = D * kV * u2 * st
        J[4, 1] = D * kV * 2.0 * mu * S**2 * lam * st
        J[4, 2] = D * kV * u2 * lam * ct
        zero = 0.0 * s
        g_phi = np.array([N1 / (N1p * S**2), mu - M * C / S, zero, zero,
                          kV * 2.0 * mu**2 * S * C * lam * st])
        phi_a, phi_b, D_a, D_b = free_map_derivatives(s, a, b, phi)
        d_p = np.zeros_like(g)
        d_p[2] = D * lam * mu / N1
        return f, (J, {"start": D_a * g + D * g_phi * phi_a, "end": D_b * g + D * g_phi * phi_b,
                       "p": d_p})

    def _base(self, s, y, b, jac, pole):
        """On the support, integrated from the pole phi = pi: phi = pi - s c, c = pi - phi_c2."""
        lam, mu = y[0], y[1]
        c = PI - b
        S = np.sin(s * c)  # sin(phi) from the distance to the pole phi = pi
        C = -np.cos(s * c)
        L, M, der, Sx = self._stretch_rhs(lam, mu, -1.0, 0.0, S, C, pole)
        f = -c * np.array([L, M])
        if not jac:
            return f, None
        (L_l, L_m, _, L_p), (M_l, M_m, _, M_p) = self._stretch_jac(
            lam, mu, -1.0, 0.0, S, C, pole, L, M, der, Sx)
        J = np.zeros((2, 2, s.size))
        J[0, 0], J[0, 1] = -c * L_l, -c * L_m
        J[1, 0], J[1, 1] = -c * M_l, -c * M_m
        # d phi / d b = s and d(-c)/db = 1:  d/db = g - c s g_phi
        return f, (J, {"start": np.array([L - c * s * L_p, M - c * s * M_p])})

    # --- solve_bvp callbacks ----------------------------------------------------------------
    def _regions(self, s, y, params, jac):
        lay = self.layout
        phs, a, b, p, h_d = self.edges(params)
        pole = _poles(s)  # the cap's and the base's s = 0 nodes
        out = []
        cap_end = phs if self.shank else a
        cap_end_col = 0 if self.shank else self.n_edges - 2
        f, j = self._cap(s, y[_rows(lay.cap)], cap_end, jac, pole)
        out.append((lay.cap, f, j, {"end": cap_end_col}))
        if self.shank:
            f, j = self._shank(s, y[_rows(lay.shank)], phs, a, jac)
            out.append((lay.shank, f, j, {"start": 0, "end": 1}))
        c1, c2 = self.n_edges - 2, self.n_edges - 1
        if self.wrinkled:
            # zone edges enter as named columns "w1", "w2"; jac() applies their chain rule
            w1, w2 = self.zone_edges(params)
            f, j = self._free(s, y[_rows(lay.free)], a, w1, p, jac)
            out.append((lay.free, f, j, {"start": c1, "end": "w1", "p": self.i_p}))
            f, j = self._zone(s, y[_rows(lay.zone)], w1, w2, p, jac)
            out.append((lay.zone, f, j, {"start": "w1", "end": "w2", "p": self.i_p}))
            f, j = self._free(s, y[_rows(lay.outer)], w2, b, p, jac)
            out.append((lay.outer, f, j, {"start": "w2", "end": c2, "p": self.i_p}))
        else:
            f, j = self._free(s, y[_rows(lay.free)], a, b, p, jac)
            out.append((lay.free, f, j, {"start": c1, "end": c2, "p": self.i_p}))
        f, j = self._base(s, y[_rows(lay.base)], b, jac, pole)
        out.append((lay.base, f, j, {"start": self.n_edges - 1}))
        return out

    @cached_property
    def compiled(self):
        return compiled_rhs(self, (_Z_TABLE, _W_TABLE))

    def fun(self, s, y, params):
        """Right-hand side dy/ds, shape (n_states, m): compiled where it can be
        (:mod:`.kernel`), else :meth:`fun_numpy`."""
        c = self.compiled
        return c.fun(s, y, params) if c is not None else self.fun_numpy(s, y, params)

    def jac(self, s, y, params):
        """Analytic Jacobians (df/dy, df/dparams), shapes (n, n, m) and (n, k, m): compiled
        where it can be (:mod:`.kernel`), else :meth:`jac_numpy`."""
        c = self.compiled
        return c.jac(s, y, params) if c is not None else self.jac_numpy(s, y, params)

    def fun_numpy(self, s, y, params):
        """Right-hand side dy/ds in numpy: the reference the compiled one is held to."""
        f = np.empty_like(y)
        for idx, fr, _, _ in self._regions(s, y, params, False):
            f[_rows(idx)] = fr
        return f

    def jac_numpy(self, s, y, params):
        """Analytic Jacobians in numpy: the reference the compiled ones are held to."""
        n, k, m = self.n_states, self.n_params, s.size
        J = np.zeros((n, n, m))
        P = np.zeros((n, k, m))
        Pw = {"w1": np.zeros((n, m)), "w2": np.zeros((n, m))}  # d f / d phi_w1, d phi_w2
        for idx, _, (Jr, dE), cols in self._regions(s, y, params, True):
            ix = _rows(idx)
            J[ix, ix] = Jr
            for key, col in cols.items():
                if col is None or key not in dE:
                    continue
                if isinstance(col, str):
                    Pw[col][ix] += dE[key]
                else:
                    P[ix, col] += dE[key]
        if self.wrinkled:
            # phi_w1, phi_w2 depend on phi_c1, phi_c2, z1, z2 (module docstring)
            _, _, d = self._zone_chain(params)
            cols = {"a": self.n_edges - 2, "b": self.n_edges - 1, "z1": self.n_edges,
                    "z2": self.n_edges + 1}
            for (edge, var), dv in d.items():
                if dv != 0.0:
                    P[:, cols[var]] += Pw[edge] * dv
        # the contact angles are logits: d phi / d z = phi (pi - phi) / pi
        e = PI * _expit(np.asarray(params[: self.n_edges], dtype=float))
        P[:, : self.n_edges] *= (e * (PI - e) / PI)[None, :, None]
        return J, P

    def bc(self, ya, yb, params):
        """Boundary and matching conditions, shape (n_states + k,)."""
        lay = self.layout
        phs, a, b, p, h_d = self.edges(params)
        c_lam, c_mu, c_tau, c_v = lay.cap
        f_lam, f_mu, f_tau, f_h, f_v = lay.free
        o_lam, o_mu, o_tau, o_h, o_v = lay.last_free
        b_lam, b_mu = lay.base
        r = [
            ya[c_tau],  # tau(0) = 0 (2.181)
            ya[c_mu] - ya[c_lam],  # pole: mu = lam (replaces u(0) = 0, 2.182)
            ya[c_v],
            ya[b_mu] - ya[b_lam],  # pole phi = pi: mu = lam (replaces u(pi) = 0, 2.184)
        ]
        if self.shank:
            s_lam, s_h, s_v = lay.shank
            r += [
                yb[c_tau] + PI / 2.0,  # the cap ends at its equator
                ya[s_lam] - yb[c_lam],
                ya[s_h] - (h_d + self.rho),
                ya[s_v] - yb[c_v],
                ya[f_lam] - yb[s_lam],  # shank -> free at phi_c1
                ya[f_mu] - self.rho / np.sin(a),
                ya[f_tau] + PI / 2.0,
                ya[f_h] - yb[s_h],
                ya[f_v] - yb[s_v],
            ]
        else:
            r += [
                ya[f_lam] - yb[c_lam],  # continuity at phi_c1
                ya[f_mu] - yb[c_mu],
                ya[f_tau] - yb[c_tau],
                ya[f_h] - (h_d + self.rho * (1.0 - np.cos(yb[c_tau]))),  # on the cap surface
                ya[f_v] - yb[c_v],
            ]
        r += [
            yb[b_lam] - yb[o_lam],  # continuity at phi_c2
            yb[b_mu] - yb[o_mu],
            yb[o_tau] - PI,  # flat on the support (2.186)
            yb[o_h],  # at the support (2.185)
        ]
        if self.pressure == "volume":
            r.append(yb[o_v] - 1.0)  # V = V0 (2.156)
        if self.control == "lambda_0":
            r.append(ya[c_lam] - self.lam0)
        elif self.control == "cap_equator":
            r.append(yb[c_tau] + PI / 2.0)  # the contact edge at the cap's equator
        if self.wrinkled:
            # all five states continuous at both zone edges, and the hoop tension zero there:
            # the geometric hoop stretch equals the natural width mu*(lam)
            mu_star = self.material.mu_star
            z = lay.zone
            r += [ya[zi] - yb[fi] for zi, fi in zip(z, lay.free)]
            r.append(ya[z[1]] - mu_star(ya[z[0]]))
            r += [ya[oi] - yb[zi] for oi, zi in zip(lay.outer, z)]
            r.append(yb[z[1]] - mu_star(yb[z[0]]))
        return np.array(r)

    def bc_jac(self, ya, yb, params):
        """Jacobians of :meth:`bc` with respect to ya, yb and the parameters."""
        lay = self.layout
        n, k = self.n_states, self.n_params
        nb = n + k
        A = np.zeros((nb, n))
        B = np.zeros((nb, n))
        P = np.zeros((nb, k))
        c_lam, c_mu, c_tau, c_v = lay.cap
        f_lam, f_mu, f_tau, f_h, f_v = lay.free
        o_lam, o_mu, o_tau, o_h, o_v = lay.last_free
        b_lam, b_mu = lay.base
        A[0, c_tau] = 1.0
        A[1, c_mu], A[1, c_lam] = 1.0, -1.0
        A[2, c_v] = 1.0
        A[3, b_mu], A[3, b_lam] = 1.0, -1.0
        i_h = None
        if self.shank:
            s_lam, s_h, s_v = lay.shank
            _, a, _, _, _ = self.edges(params)
            B[4, c_tau] = 1.0
            A[5, s_lam], B[5, c_lam] = 1.0, -1.0
            A[6, s_h] = 1.0
            i_h = 6
            A[7, s_v], B[7, c_v] = 1.0, -1.0
            A[8, f_lam], B[8, s_lam] = 1.0, -1.0
            A[9, f_mu] = 1.0
            # d/dz_a of -rho / sin(a), with da/dz_a = a (pi - a) / pi
            P[9, 1] = self.rho * np.cos(a) / np.sin(a) ** 2 * a * (PI - a) / PI
            A[10, f_tau] = 1.0
            A[11, f_h], B[11, s_h] = 1.0, -1.0
            A[12, f_v], B[12, s_v] = 1.0, -1.0
            i = 13
        else:
            A[4, f_lam], B[4, c_lam] = 1.0, -1.0
            A[5, f_mu], B[5, c_mu] = 1.0, -1.0
            A[6, f_tau], B[6, c_tau] = 1.0, -1.0
            A[7, f_h] = 1.0
            B[7, c_tau] = -self.rho * np.sin(yb[c_tau])
            i_h = 7
            A[8, f_v], B[8, c_v] = 1.0, -1.0
            i = 9
        B[i, b_lam], B[i, o_lam] = 1.0, -1.0
        B[i + 1, b_mu], B[i + 1, o_mu] = 1.0, -1.0
        B[i + 2, o_tau] = 1.0
        B[i + 3, o_h] = 1.0
        i += 4
        if self.pressure == "volume":
            B[i, o_v] = 1.0
            i += 1
        if self.control != "d":
            if self.control == "lambda_0":
                A[i, c_lam] = 1.0
            else:
                B[i, c_tau] = 1.0
            P[i_h, self.i_hd] = -1.0
            i += 1
        if self.wrinkled:
            dmu_star = lambda lam: self.material.mu_star_derivatives(lam)[1]  # noqa: E731
            z = lay.zone
            for zi, fi in zip(z, lay.free):
                A[i, zi], B[i, fi] = 1.0, -1.0
                i += 1
            A[i, z[1]], A[i, z[0]] = 1.0, -dmu_star(ya[z[0]])
            i += 1
            for oi, zi in zip(lay.outer, z):
                A[i, oi], B[i, zi] = 1.0, -1.0
                i += 1
            B[i, z[1]], B[i, z[0]] = 1.0, -dmu_star(yb[z[0]])
        return A, B, P


@lru_cache(maxsize=None)
def _rows(idx: tuple) -> slice:
    """The slice of a region's rows (each layout's regions are contiguous runs of rows): a view of
    the states, where a list index copies them."""
    if tuple(range(idx[0], idx[-1] + 1)) != tuple(idx):
        raise ValueError(f"a region's rows must be contiguous: {idx}")
    return slice(idx[0], idx[-1] + 1)


def _poles(s):
    """The mask of the nodes at a pole (s = 0) of a cap or base region, None if there is none
    (solve_bvp's midpoints and Lobatto points never are): the regions then skip the masking."""
    pole = s == 0.0
    return pole if pole.any() else None


def _zero_at(v, pole):
    """``v`` (a new array) with its pole nodes set to 0, the value the equations take at the
    removable singularity (a masked copy by np.where cost each evaluation 15 such copies)."""
    if pole is not None:
        v[pole] = 0.0
    return v


def _logit(x):
    return np.log(x / (1.0 - x))


def _expit(z):
    return 1.0 / (1.0 + np.exp(-z))


#: weight of the uniform part of the free-region map z(phi) = logit(phi/pi) + KAPPA phi
KAPPA = 4.0


def _z(phi):
    return np.log(phi / (PI - phi)) + KAPPA * phi


def free_map_inverse(phi, a, b):
    """Mapped coordinate s of angle ``phi`` on the free region [a, b] (the inverse of
    :func:`free_map`, closed-form since z is explicit in phi)."""
    return (_z(phi) - _z(a)) / (_z(b) - _z(a))


def _dz(phi):
    return 1.0 / phi + 1.0 / (PI - phi) + KAPPA


def _d2z(phi):
    return -1.0 / phi**2 + 1.0 / (PI - phi) ** 2


_MAP_CACHE: dict = {}


def free_map(s, a, b):
    """The free-region map (phi, dphi/ds): compiled where :mod:`.kernel` is built, else the
    cached :func:`_free_map`: solve_bvp evaluates the right-hand side and its Jacobian at
    the same nodes and parameters, and the map's Newton iterations are a fifth of the cost.
    (Only exact hits: a map started from the last one for other edges differed in the last
    bits with the history of the process, and a run must not.)"""
    if kernel.AVAILABLE:  # the same map in C, cheaper than the cache's key
        return kernel.free_map(s, float(a), float(b), (_Z_TABLE, _W_TABLE))
    s = np.asarray(s, dtype=float)
    key = (float(a), float(b), s.tobytes())
    hit = _MAP_CACHE.get(key)
    if hit is None:
        if len(_MAP_CACHE) > 16:
            _MAP_CACHE.clear()
        hit = _MAP_CACHE[key] = _free_map(s, a, b)
    return hit[:2]


#: the inverse of w -> z = w + KAPPA pi expit(w) tabulated on w in [-40, 40] (phi from 1e-17 to
#: pi - 1e-17), where linear interpolation starts Newton within ~2e-5 of the root
_W_TABLE = np.linspace(-40.0, 40.0, 4097)
_Z_TABLE = _W_TABLE + KAPPA * PI / (1.0 + np.exp(-_W_TABLE))


def _free_map(s, a, b, w_start=None):
    """Free-region map: z(phi(s)) = (1 - s) z(a) + s z(b), z(phi) = logit(phi/pi) + KAPPA phi.

    The resolution it gives, dphi/ds = (z(b) - z(a)) / z'(phi), scales like the distance to the
    nearer pole close to a small contact (where the free membrane varies on the scale of the
    contact, logarithmically like the point-load solution) and is nearly uniform in the middle
    (the KAPPA term; a pure logistic map would stretch the middle three-fold).  phi(s) is found
    by Newton iterations on w = logit(phi/pi), in which z = w + KAPPA pi expit(w) is monotone
    with slope in [1, 1 + KAPPA pi / 4], vectorised over the nodes, from ``w_start`` (a map on
    the same nodes for nearby edges) or from the tabulated inverse (:data:`_W_TABLE`: the
    start :func:`free_map` uses); the iterates stay in [logit(a/pi), logit(b/pi)].  Returns
    ``(phi, dphi/ds, w)``.

    Newton converges quadratically here, |error after a step| <= (KAPPA pi / 8) step^2, so the
    iteration stops after a step below 3e-9 (the error is then below 1e-17 in w, and phi is
    exact to rounding relative to itself, also next to a pole): two steps from the table.  (From
    w linear in s, stopping at |d phi| <= 1e-15 pi, it took 5-6 steps, 50 us of a right-hand
    side's 140 us on a path state's 44 nodes; now 31 us.)
    """
    s = np.asarray(s, dtype=float)
    za, zb = _z(a), _z(b)
    zt = za + s * (zb - za)
    wa, wb = np.log(a / (PI - a)), np.log(b / (PI - b))
    w = np.interp(zt, _Z_TABLE, _W_TABLE) if w_start is None else w_start
    w = np.minimum(np.maximum(w, wa), wb)
    kp = KAPPA * PI
    for _ in range(50):
        sg = 1.0 / (1.0 + np.exp(-w))
        q = sg * (1.0 - sg)
        dw = (w + kp * sg - zt) / (1.0 + kp * q)
        w = np.minimum(np.maximum(w - dw, wa), wb)
        if not np.abs(dw).max() > 3e-9:
            break
    phi = PI / (1.0 + np.exp(-w))
    phi = np.where(s == 0.0, a, np.where(s == 1.0, b, phi))
    D = (zb - za) / _dz(phi)
    return phi, D, w


def free_map_derivatives(s, a, b, phi):
    """d phi/d a, d phi/d b, d D/d a, d D/d b of :func:`free_map` at the nodes s."""
    za, zb = _z(a), _z(b)
    dzp = _dz(phi)
    phi_a = (1.0 - s) * _dz(a) / dzp
    phi_b = s * _dz(b) / dzp
    D_a = -_dz(a) / dzp - (zb - za) * _d2z(phi) * phi_a / dzp**2
    D_b = _dz(b) / dzp - (zb - za) * _d2z(phi) * phi_b / dzp**2
    return phi_a, phi_b, D_a, D_b
