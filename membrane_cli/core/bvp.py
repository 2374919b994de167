"""Solving one equilibrium state.

``solve_state`` wraps scipy's ``solve_bvp`` (with the faster helpers of :mod:`.bvp_swaps`) for
one :class:`~membrane_cli.core.model.Problem`;
``regions_at`` evaluates a converged solution region by region, in path order.  What a state
measures (the thesis's outputs, the diagnostics, the profiles) is
:mod:`~membrane_cli.core.measures`.

In a hoop-wrinkled zone (region code ``WRINKLED``, ``Problem(wrinkled=True)``) the membrane
carries the relaxed tensions (N1(lam), 0) and the relaxed energy w*(lam); its material hoop
stretch is mu*(lam), while the ``mu`` of a region dict stays the geometric u / sin(phi).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .bvp_swaps import solve_bvp_swapped
from .model import PI, Problem, free_map

#: solve_bvp status codes, named (scipy's TERMINATION_MESSAGES, and what to change)
STATUS = {
    0: "converged",
    1: "the maximum number of mesh nodes was exceeded (loosen tol or raise max_nodes)",
    2: "a singular Jacobian was encountered (the state is degenerate: a contact region vanished?)",
    3: "the solver could not satisfy the boundary conditions to tolerance",
    # not solve_bvp's: _newton_first gave up
    4: "Newton's iterations stalled far from a solution on the guess's mesh (a guess too far)",
}


@dataclass
class State:
    """A converged equilibrium: the problem, the collocation solution and its measurements."""

    problem: Problem
    x: np.ndarray  # mesh in s, shape (m,)
    y: np.ndarray  # states, shape (N_STATES, m)
    params: np.ndarray
    sol: object  # callable cubic interpolant s -> y (bvp_swaps.CubicPieces, or scipy's PPoly)
    rms_max: float
    solve_time: float
    rms: np.ndarray | None = None  # per-interval relative rms residuals
    tol: float = 1e-6

    def _unpacked(self, i: int) -> float:
        return float(self.problem.unpack(self.params)[i])

    # the unknown parameters by name: contact edges, pressure, tip height
    phi_c1 = property(lambda self: self._unpacked(0))
    phi_c2 = property(lambda self: self._unpacked(1))
    p = property(lambda self: self._unpacked(2))
    h_d = property(lambda self: self._unpacked(3))

    @property
    def lam0(self) -> float:
        return float(self.y[self.problem.layout.cap[0], 0])


class SolveFailure(Exception):
    """One solve did not converge; ``status`` is solve_bvp's, ``message`` says why."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status
        self.message = message


#: tolerance of the first, coarse pass of a two-pass solve
COARSE_TOL = 1e-3
#: solve_bvp calls of Newton alone on a warm guess's mesh (each at most 4 Jacobians, scipy's
#: limit), for as long as one lowers the largest residual NEWTON_GAIN-fold (see _newton_first)
NEWTON_PASSES, NEWTON_GAIN = 6, 10.0
#: a Newton-alone pass whose largest residual is within this factor of the tolerance has
#: converged on its mesh, and what is left is the mesh's: it is refined at once.  (An event's
#: first state at --tol, on the path state's mesh refined for it: 1.9 tol after the first pass,
#: and a second pass on the same mesh only repeated it; the main case's two such solves took
#: 20 and 27 ms in one solve_bvp call, 38 and 51 ms in three)
MESH_SHORT = 10.0
#: a warm solve whose Newton stalls on its guess's mesh with residuals above STALL_FACTOR times
#: the tolerance of the states the guess came from is given up there: the guess is too far, and
#: a shorter step is cheaper than refining (see _newton_first).  Measured on seven cases (J0 15
#: and 200, r0 1.001-1.5, tol 1e-3 and 1e-6): the warm solves that converged after a stall had
#: stalled at most 40 guess tolerances above, but for four long steps (2.5e4-3.3e5: given up,
#: shorter steps reach the same stops); those that failed after refining their mesh 3-9-fold
#: (1-10 s each) had stalled 170 (tol 1e-3) and 7,900 (1e-6) guess tolerances above and more
STALL_FACTOR = 1e3


def solve_state(problem: Problem, x, y, params, *, tol: float = 1e-6, max_nodes: int = 20000,
                bc_tol: float | None = None, two_pass: bool = True,
                stall: float | None = None) -> State:
    """Solve the BVP from the initial guess ``(x, y, params)``; raise :class:`SolveFailure`.

    A tight tolerance is reached in two passes: a coarse solve from the guess, then a refining
    solve from the coarse solution.  Newton from a rough guess on a fine mesh at a tight
    tolerance can wander and inflate the mesh; the coarse pass converges on few nodes and the
    refining pass then only adds nodes where the converged solution needs them.

    ``stall``: the guess is warm, from converged states (a continuation step's predictor, a
    state refined to a tighter tolerance) on a mesh that resolves them: Newton runs on that mesh
    before it is refined, and where it stalls with residuals above ``stall`` the solve is given
    up (:func:`_newton_first`).  The refining pass of a two-pass solve starts so from the coarse
    pass's state (with STALL_FACTOR times COARSE_TOL).
    """
    t0 = time.perf_counter()
    kw = dict(fun_jac=problem.jac, bc_jac=problem.bc_jac, max_nodes=max_nodes,
              blocks=problem.layout.blocks, collocation=problem.compiled)
    bc_tol = tol if bc_tol is None else bc_tol
    if two_pass and tol < COARSE_TOL:  # (tol 1e-3: a few dozen nodes, Newton is robust there)
        res = _solve_bvp(problem, x, y, params, COARSE_TOL, COARSE_TOL, kw, stall)
        if res.status == 4:  # stalled: so would the refining pass from the same guess
            raise SolveFailure(4, STATUS[4])
        if res.status == 0:
            x, y, params = res.x, res.y, res.p
            stall = max(stall or 0.0, STALL_FACTOR * COARSE_TOL)
    res = _solve_bvp(problem, x, y, params, tol, bc_tol, kw, stall)
    dt = time.perf_counter() - t0
    if res.status != 0:
        raise SolveFailure(res.status, STATUS.get(res.status, res.message))
    a, b = problem.unpack(res.p)[:2]
    if not (0.0 < a < b < PI) or not np.all(np.isfinite(res.y)):
        raise SolveFailure(3, f"converged to an unphysical state (phi_c1 = {a:.6g}, phi_c2 = {b:.6g})")
    lay = problem.layout
    stretch_rows = [lay.cap[0], lay.cap[1], lay.free[0], lay.free[1], lay.base[0], lay.base[1]]
    if problem.wrinkled:
        stretch_rows += [lay.zone[0], lay.zone[1], lay.outer[0], lay.outer[1]]
        w1, w2 = problem.zone_edges(res.p)
        if not (a < w1 < w2 < b):
            raise SolveFailure(3, f"converged to a degenerate wrinkled zone (phi_w1 = {w1:.6g}, "
                                  f"phi_w2 = {w2:.6g})")
    if np.any(res.y[stretch_rows] <= 0.0):
        raise SolveFailure(3, "converged to a state with a non-positive stretch")
    return State(problem, res.x, res.y, res.p, res.sol, float(np.max(res.rms_residuals)), dt,
                 res.rms_residuals, tol)


def _solve_bvp(problem: Problem, x, y, params, tol: float, bc_tol: float, kw: dict,
               stall: float | None):
    """One solve_bvp result at ``tol`` from the guess: :func:`_newton_first` for a warm guess."""
    if stall is not None:
        return _newton_first(problem, x, y, params, tol, bc_tol, kw, stall)
    return solve_bvp_swapped(problem.fun, problem.bc, x, y, p=params, tol=tol, bc_tol=bc_tol, **kw)


def _newton_first(problem: Problem, x, y, params, tol: float, bc_tol: float, kw: dict,
                  stall: float):
    """solve_bvp from a warm guess: Newton on the guess's mesh first, then the mesh refined.

    solve_bvp refines every interval whose residual is above ``tol`` after its (at most four)
    Newton Jacobians, so where Newton has not converged by then the residuals of the unconverged
    iterate pass for discretisation error, and one or two nodes go into every interval: the mesh
    doubles or triples, and Newton goes on on the tripled mesh.  A path at tol 1e-6 so carried
    10-20 times the nodes it needed (J0 15, rho 0.05, r0 1.01, wrinkled: 11,734 nodes where 231
    converge from scratch) and a step that failed refined up to the node cap first (59 s).  Here
    Newton runs on the guess's mesh alone (max_nodes = its size: solve_bvp returns where it
    would refine), again from its iterate for as long as each call lowers the largest residual
    NEWTON_GAIN-fold; what remains is the mesh's, and solve_bvp refines for it from the last
    iterate so gained on.  A Newton that stalls with residuals above ``stall`` is given up
    (status 4).
    """
    m = np.size(x)
    last = None  # (largest residual, result) of the last call that gained NEWTON_GAIN-fold
    for _ in range(NEWTON_PASSES):
        res = solve_bvp_swapped(problem.fun, problem.bc, x, y, p=params, tol=tol,
                                bc_tol=bc_tol, **dict(kw, max_nodes=m))
        if res.status != 1:  # converged on this mesh, or failed otherwise
            return res
        r = float(np.max(res.rms_residuals))
        if last is not None and not r <= last[0] / NEWTON_GAIN:
            break  # Newton has done what it can on this mesh
        last = (r, res)
        if r <= MESH_SHORT * tol:
            break  # Newton has converged on this mesh: what is left is the mesh's
        x, y, params = res.x, res.y, res.p
    r, res = last
    if not r <= stall:
        res.status = 4
        return res
    # refined from the iterate Newton last gained on, as solve_bvp itself goes on from its
    # Newton's: not solved again on this mesh first (at constant pressure and the pressure
    # maximum, where the sphere is neutral, Newton drifts on the coarse mesh, and from the drifted
    # iterate first contact refined up to the node cap)
    x = _inserted(res.x, res.rms_residuals, tol)
    return solve_bvp_swapped(problem.fun, problem.bc, x, res.sol(x), p=res.p, tol=tol,
                             bc_tol=bc_tol, **kw)


def _inserted(x, rms, tol: float) -> np.ndarray:
    """The mesh solve_bvp refines ``x`` to after a Newton with residuals ``rms``: one node in the
    middle of each interval above ``tol``, two at its thirds from 100 ``tol`` (its modify_mesh)."""
    i1 = np.flatnonzero((rms > tol) & (rms < 100.0 * tol))
    i2 = np.flatnonzero(rms >= 100.0 * tol)
    return np.sort(np.concatenate([x, 0.5 * (x[i1] + x[i1 + 1]), (2.0 * x[i2] + x[i2 + 1]) / 3.0,
                                   (x[i2] + 2.0 * x[i2 + 1]) / 3.0]))


def pruned_mesh(state: State, keep_below: float = 0.02) -> np.ndarray:
    """Indices of a coarser mesh: drop every other node where both neighbouring intervals
    have residuals below ``keep_below * tol``.

    solve_bvp only ever adds nodes; along a path the mesh would keep every node any earlier state
    needed.  Merging two intervals multiplies the residual of the 4th-order collocation by about
    2^4 to 2^5, so intervals well below the tolerance can be merged and the next solve re-adds
    nodes only where the new state needs them.
    """
    m = state.x.size
    if state.rms is None or m < 8:
        return np.arange(m)
    small = state.rms < keep_below * state.tol
    keep = np.ones(m, dtype=bool)
    i = 1
    while i < m - 1:
        if small[i - 1] and small[i]:
            keep[i] = False
            i += 2  # never drop two neighbours in a row
        else:
            i += 1
    return np.flatnonzero(keep)


def refined_mesh(state: State, tol: float, margin: float = 16.0) -> np.ndarray:
    """A finer mesh for solving near ``state`` at the tighter ``tol``: each interval split evenly
    into k parts, k the smallest with ``rms * k^-4 <= tol / margin`` (the collocation's
    residual falls like h^4; at most 20 parts).

    solve_bvp refines a mesh by one or two nodes per interval and a whole Newton solve per
    round: from a 31-node path state at tol 1e-3 an event polished at 1e-6 took three rounds
    to its ~220 nodes, and started here it takes one or none.  ``margin`` 16 (it was 4): the
    h^4 estimate is rough, and at 4 the main case's events landed on 166 nodes at 1.9 tol, so a
    refining round followed (to 217; since a warm solve runs Newton on its mesh first
    (:func:`_newton_first`) that round was two more solve_bvp calls); at 16 they converge on
    their 223 nodes at once: 20 and 27 ms -> 13 and 17 ms.
    """
    x = state.x
    if state.rms is None or x.size < 2:
        return x
    k = np.ceil((np.maximum(state.rms, 0.0) * margin / tol) ** 0.25)
    k = np.clip(np.nan_to_num(k, nan=1.0), 1, 20).astype(int)
    parts = [x[i] + (x[i + 1] - x[i]) * np.arange(k[i]) / k[i] for i in range(x.size - 1)]
    return np.concatenate(parts + [x[-1:]])


# ------------------------------------------------------------------------------------------
# measurements

#: region codes in tables and profiles (WRINKLED: the hoop-wrinkled part of the free membrane)
CAP, FREE, BASE, SHANK, WRINKLED = 1, 2, 3, 4, 5


def regions_at(state: State, x, y) -> list[dict]:
    """Per-region arrays at mapped points x with states y (shape (n, len(x))), in path order.

    Each dict holds ``region`` (code), ``s``, ``phi``, ``sin`` (from the pole distance near
    phi = pi), ``dphi`` (|dphi/ds|), ``lam``, ``mu`` (geometric, u / sin phi), ``tau``, ``h``,
    ``u``.  A wrinkled state has three free-membrane dicts in path order: FREE, WRINKLED, FREE.
    """
    pr = state.problem
    lay = pr.layout
    phs, a, b, p, h_d = pr.edges(state.params)
    out = []
    cap_end = phs if pr.shank else a
    phi = x * cap_end
    tau = y[lay.cap[2]]
    out.append(dict(region=CAP, s=x, phi=phi, sin=np.sin(phi), dphi=np.full_like(x, cap_end),
                    lam=y[lay.cap[0]], mu=y[lay.cap[1]], tau=tau,
                    h=h_d + pr.rho * (1.0 - np.cos(tau))))
    if pr.shank:
        phi = phs + x * (a - phs)
        S = np.sin(phi)
        out.append(dict(region=SHANK, s=x, phi=phi, sin=S, dphi=np.full_like(x, a - phs),
                        lam=y[lay.shank[0]], mu=pr.rho / S, tau=np.full_like(x, -PI / 2),
                        h=y[lay.shank[1]]))
    if pr.wrinkled:
        w1, w2 = pr.zone_edges(state.params)
        pieces = ((FREE, lay.free, a, w1), (WRINKLED, lay.zone, w1, w2), (FREE, lay.outer, w2, b))
    else:
        pieces = ((FREE, lay.free, a, b),)
    for code, rows, lo, hi in pieces:
        phi, D = free_map(x, lo, hi)
        out.append(dict(region=code, s=x, phi=phi, sin=np.sin(phi), dphi=D, lam=y[rows[0]],
                        mu=y[rows[1]], tau=y[rows[2]], h=y[rows[3]]))
    c = PI - b
    out.append(dict(region=BASE, s=x, phi=PI - x * c, sin=np.sin(x * c), dphi=np.full_like(x, c),
                    lam=y[lay.base[0]], mu=y[lay.base[1]], tau=np.full_like(x, PI),
                    h=np.zeros_like(x)))
    for r in out:
        r["u"] = r["mu"] * r["sin"]
    return out


def region_arrays(state: State, n_extra: int = 0) -> list[dict]:
    """:func:`regions_at` on the mesh (plus the interval midpoints when ``n_extra``)."""
    x = state.x
    if n_extra:
        x = np.sort(np.concatenate([x, 0.5 * (x[1:] + x[:-1])]))
        return regions_at(state, x, state.sol(x))
    return regions_at(state, x, state.y)
