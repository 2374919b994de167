"""Strain-energy functions of an isotropic membrane, w(lam, mu), nondimensional (G = 1).

Symbols: the table of :mod:`membrane_cli.core` (lam, mu, J, J0, w, N1, mu*, w*); here w_l, w_m
are the partial derivatives of w, the taut Piola tensions (2.118, 2.119), and w_ll, ... the
higher ones (2.120-2.122).  The Varga natural width mu*(lam) = J0 / (J0 - 1 + lam) is the
thesis's J-hat (2.111) over lam.

A material is a small frozen object with vectorised methods.  ``second(lam, mu)`` gives the
tensions and the second derivatives in one pass, because the ODE right-hand side needs all five
at every node; ``third`` gives what the analytic Jacobian of (2.173) needs.

Tension-field theory (docs/formulation.md, "Past wrinkling"): where the hoop tension would be
compressive the membrane wrinkles; there the hoop tension is zero, the material's hoop stretch is
mu*(lam) and the energy is w*(lam).  ``mu_star`` is closed-form for both materials; ``relaxed(lam)`` gives
(N1, N1', N1'') by the chain rule through w_m(lam, mu*(lam)) = 0, so it holds for any material
with ``mu_star``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class Material:
    """Interface: every method accepts numpy arrays of equal shape (or scalars)."""

    name: str = "material"
    #: dilation at which the material stops being locally convex (None: never)
    J_limit: float | None = None
    #: pole stretch lam(0) at which a run of a material without ``J_limit`` ends
    #: (``stretch_limit``; None for a material that fails locally)
    stretch_limit: float | None = None

    def w(self, lam, mu):  # pragma: no cover - interface
        raise NotImplementedError

    def second(self, lam, mu):  # pragma: no cover - interface
        """Return ``(w_l, w_m, w_ll, w_lm, w_mm)``."""
        raise NotImplementedError

    def third(self, lam, mu):  # pragma: no cover - interface
        """Return ``(w_lll, w_llm, w_lmm, w_mmm)``."""
        raise NotImplementedError

    def tensions(self, lam, mu):
        """Return ``(w_l, w_m)``, the Piola tensions."""
        w_l, w_m, *_ = self.second(lam, mu)
        return w_l, w_m

    def mu_star(self, lam):  # pragma: no cover - interface
        """Natural width mu*(lam): the root of w_m(lam, mu) = 0."""
        raise NotImplementedError

    def mu_star_derivatives(self, lam):
        """Return ``(mu*, dmu*/dlam, d2mu*/dlam2)``.

        Differentiating w_m(lam, mu*(lam)) = 0 once and twice:
        w_lm + w_mm m' = 0 and w_llm + 2 w_lmm m' + w_mmm m'^2 + w_mm m'' = 0.
        """
        m = self.mu_star(lam)
        _, _, _, w_lm, w_mm = self.second(lam, m)
        _, w_llm, w_lmm, w_mmm = self.third(lam, m)
        m1 = -w_lm / w_mm
        m2 = -(w_llm + 2.0 * w_lmm * m1 + w_mmm * m1 * m1) / w_mm
        return m, m1, m2

    def w_relaxed(self, lam):
        """Relaxed (wrinkled) energy w*(lam) = w(lam, mu*(lam))."""
        return self.w(lam, self.mu_star(lam))

    def relaxed(self, lam):
        """Return ``(N1, N1', N1'')``: dw*/dlam and its next two derivatives.

        N1 = w_l(lam, mu*) because w_m(lam, mu*) = 0; N1' = w_ll + w_lm m' = w_ll - w_lm^2/w_mm
        (positive where w is convex: the relaxed membrane is stable in stretch);
        N1'' = w_lll + 2 w_llm m' + w_lmm m'^2 + w_lm m''.
        """
        m, m1, m2 = self.mu_star_derivatives(lam)
        w_l, _, w_ll, w_lm, _ = self.second(lam, m)
        w_lll, w_llm, w_lmm, _ = self.third(lam, m)
        N1 = w_l
        N1p = w_ll + w_lm * m1
        N1pp = w_lll + 2.0 * w_llm * m1 + w_lmm * m1 * m1 + w_lm * m2
        return N1, N1p, N1pp

    def inflation_pressure(self, r0):
        """Pressure p R / G holding the sphere inflated to r0/R (tau' = 1 in 2.174 with lam = mu)."""
        w_l, _ = self.tensions(np.asarray(r0, float), np.asarray(r0, float))
        return 2.0 * w_l / np.asarray(r0, float) ** 2


@dataclass(frozen=True)
class Varga(Material):
    """The two-dimensional Varga energy (2.117) with the natural width (2.111)."""

    J0: float
    name: str = "varga"

    @property
    def J_limit(self) -> float:  # type: ignore[override]
        return self.J0

    def w(self, lam, mu):
        b = self.J0 - 1.0
        J = lam * mu
        return 2.0 * (lam + mu + (1.0 + J - 2.0 * self.J0 - self.J0 * np.log(J)) / b)

    def second(self, lam, mu):
        J0 = self.J0
        c = 2.0 / (J0 - 1.0)
        w_l = 2.0 + c * (mu - J0 / lam)
        w_m = 2.0 + c * (lam - J0 / mu)
        w_ll = c * J0 / lam**2
        w_mm = c * J0 / mu**2
        w_lm = c + 0.0 * lam
        return w_l, w_m, w_ll, w_lm, w_mm

    def mu_star(self, lam):
        """w_m = 2 [1 + (lam - J0/mu) / (J0 - 1)] = 0 gives mu* = J0 / (J0 - 1 + lam)."""
        return self.J0 / (self.J0 - 1.0 + lam)

    def third(self, lam, mu):
        c = 2.0 / (self.J0 - 1.0)
        zero = 0.0 * lam
        return -2.0 * c * self.J0 / lam**3, zero, zero, -2.0 * c * self.J0 / mu**3


#: default pole stretch lam(0) that ends the run of a material without an extensibility limit
#: (neo-Hookean; ``stretch_limit``).  Such a membrane has no local failure, and under a small
#: indenter its pole stretches without bound: neo-Hookean, rho 0.01, r0 1.5 (volume) reaches
#: lam(0)/r0 = 6.8 at d/(2 r0) 0.036, where the force stops growing (F/(G r0) = 0.04215 to 4
#: digits from there on), and then lam(0) doubles every 0.0024 in d, to 1.2e6 at 0.0764, where no
#: mesh within the node cap holds the tolerance 1e-3 any more (24 such solver failures in the
#: tol 1e-3 matrix, 15 s each).  100 is ten times the break stretch of any rubber and the pole
#: thinned to 1e-4 of its thickness; the main neo-Hookean case bottoms out at lam(0) = 25.5.
#: ``--stretch-limit`` sets another (``NeoHookean(stretch_limit)``)
STRETCH_LIMIT = 100.0


@dataclass(frozen=True)
class NeoHookean(Material):
    """Incompressible neo-Hookean membrane, w = (lam^2 + mu^2 + lam^-2 mu^-2 - 3) / 2.

    It has no extensibility limit, so no local failure: a run ends where the pole stretch
    lam(0) reaches ``stretch_limit`` (the stop ``stretch_limit``; why 100 by default:
    :data:`STRETCH_LIMIT`).
    """

    stretch_limit: float = STRETCH_LIMIT
    name: str = "neo-hookean"

    def w(self, lam, mu):
        return 0.5 * (lam**2 + mu**2 + 1.0 / (lam * mu) ** 2 - 3.0)

    def second(self, lam, mu):
        il, im = 1.0 / lam, 1.0 / mu
        w_l = lam - il**3 * im**2
        w_m = mu - il**2 * im**3
        w_ll = 1.0 + 3.0 * il**4 * im**2
        w_mm = 1.0 + 3.0 * il**2 * im**4
        w_lm = 2.0 * il**3 * im**3
        return w_l, w_m, w_ll, w_lm, w_mm

    def mu_star(self, lam):
        """w_m = mu - lam^-2 mu^-3 = 0 gives mu* = lam^(-1/2) (uniaxial tension)."""
        return 1.0 / np.sqrt(lam)

    def third(self, lam, mu):
        il, im = 1.0 / lam, 1.0 / mu
        return (-12.0 * il**5 * im**2, -6.0 * il**4 * im**3, -6.0 * il**3 * im**4, -12.0 * il**2 * im**5)


def make_material(name: str, J0: float | None = None, stretch_limit: float | None = None) -> Material:
    """Material by its CLI name (``varga`` needs ``J0``; ``stretch_limit``, the neo-Hookean
    run's bound on lam(0), is its default where None and not used by ``varga``)."""
    if name == "varga":
        if J0 is None:
            raise ValueError("the Varga material needs J0")
        return Varga(float(J0))
    if name in ("neo-hookean", "neohookean"):
        return NeoHookean() if stretch_limit is None else NeoHookean(float(stretch_limit))
    raise ValueError(f"unknown material {name!r}")
