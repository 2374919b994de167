"""The numerical core: equations, solver, continuation and energies (numpy and scipy only, and
three small C files compiled at install, loaded with ctypes: ``kernel``).

Nothing in this sub-package imports typer, rich, pandas, matplotlib, file code or anything else
of ``membrane_cli`` outside ``core/``; a test checks it.  The formulation, the numerical traps the
code relies on and the derivations are in ``docs/formulation.md``.

Modules, in the order a state is made
-------------------------------------
materials     strain energies w(lam, mu) and their derivatives: Varga (2.117), neo-Hookean
model         the boundary-value problem in solve_bvp's form: regions stacked on s in [0, 1]
bvp           one solve (``solve_state``) and a solution region by region (``regions_at``)
bvp_swaps     scipy's solve_bvp with faster equivalents of some of its helpers (same steps)
kernel        the compiled right-hand side and its Jacobian (``_rhs.c``, also the free-region
              map and the stored energy), collocation Jacobian (``_collocation.c``) and
              spline evaluation (``_cubic.c``); the numpy code is their reference and fallback
cubic         piecewise cubics as scipy's PPoly evaluates them; PCHIP (numpy only)
measures      what a state measures: the scaled outputs and diagnostics (``measure``), profiles
sphere        the inflated sphere (d = 0): exact row, events it meets, first-contact guess
events        event functions, which events end a run, the Illinois root finder
path_state    one case's solves: a state at prescribed d or lam(0), first contact, model switches
guesses       guesses between states (secant blends in the solver's coordinates)
point         ``Point``, a converged state on the path with its row and coordinates
locate        an event's zero between two states; the fold of a path in d (``limit_point``)
path_run      the continuation loop: steps, events, model switches, folds, rows for the figures
continuation  the path from the sphere to its first terminal stop (``run_indentation``)
penetration   penetration energy E_p / (A G) (2.212; the printed 2.227 is off by A G)
critical      critical inflation (4.0.4) and the inflation pressure (3.12)
checks        argument checks of the array functions, the rho-domain rule (2.232)
results       column names, stop reasons, result records

Symbols (thesis numbering; nondimensional: R = 1, G = 1)
--------------------------------------------------------
==============  ==============================================================================
phi             reference (material) polar angle; phi = 0 under the indenter tip, pi on the
                support
lam, mu         meridional and hoop stretch (2.36, 2.39); mu = u / sin(phi) (2.187)
J               dilation lam mu (2.45); local failure where max J reaches J0 (2.96)
J0              Varga parameter, J0 > 1: the largest dilation the material sustains (2.111)
w               strain energy per reference area (2.79; Varga 2.117); w_lam, w_mu, w_ll, ...
                its partial derivatives (2.118-2.122), written w_l, w_m, w_ll in code
N1, N2          meridional and hoop Piola tension (per reference length): w_lam and w_mu where
                taut (Varga: 2.118, 2.119); the statics (2.168, 2.169) are written in them
T1, T2          meridional and hoop Cauchy tension, T1 = N1 / mu and T2 = N2 / lam
mu*, w*         natural width mu*(lam), where w_mu(lam, mu*) = 0 (Varga: J0 / (J0 - 1 + lam)),
                and the relaxed energy w*(lam) = w(lam, mu*(lam)) of a hoop-wrinkled zone, where
                N2 = 0 and N1 = dw*/dlam (tension-field theory; docs/formulation.md)
phi_w1, phi_w2  edges of the hoop-wrinkled zone in the free membrane, at mu = mu*(lam)
c               2 / (J0 - 1), the Varga energy's coefficient of J - 1 - ln J (2.117)
tau             tangent angle of the meridian, l = cos(tau) i - sin(tau) k (2.161)
u, h            radius and height of the deformed point (2.175, 2.176)
p               fluid pressure p_f (2.150); p0 of the inflated sphere (3.12)
p_c             contact pressure (2.157)
rho             indenter radius (2.199); the cap is a sphere of radius rho, tip at height h_d
h_d             tip height, h_d = 2 r0 - d; d the indenter displacement (Fig. 3.2)
phi_c1, phi_c2  contact edges with the indenter and with the support (3.14)
lam0, lampi     lam(0) and lam(pi), the stretches at the poles (3.14)
phi_s           edge between cap and shank once the membrane is on the cylinder (four regions)
r0              inflated radius (3.2); V0 = 4 pi r0^3 / 3 (2.156)
V, E            enclosed volume and stored energy 2 pi int w sin(phi) dphi; A = 4 pi R^2
v, s            the collocation's volume state V / V0 and mapped coordinate s in [0, 1]
                (:mod:`~membrane_cli.core.model`)
E_p             penetration energy (2.200, 2.212), domain rho <= min(J0 - 1, 1) (2.232)
F               indentation force p pi u(phi_c2)^2 (4.13)
==============  ==============================================================================

Reported (scaled) outputs follow the thesis (4.1-4.7, 4.11-4.13): d_bar = d / (2 r0),
phi_c1 / pi, phi_c2 / pi, lam(0) / r0, lam(pi) / r0, p / p0, F / (G r0); see
:mod:`membrane_cli.core.results`.
"""
