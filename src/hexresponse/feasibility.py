"""Feasibility, forced-zero forces and an interior point, by linear programming (HiGHS).

The force polytope {f >= 0 : A f = b} may be empty (the case is infeasible), and some
forces may vanish in every state (with p2 = 0, everything outside the downward
triangle from the load). Samplers move inside the affine hull of the remaining forces.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.optimize import linprog

from .forces import ForceSystem
from .geometry import SQRT3


class InfeasibleCase(ValueError):
    """The case admits no non-negative force state in equilibrium."""


def describe_case(system: ForceSystem) -> str:
    pk, ld = system.packing, system.loads
    return (f"case N={pk.N}, P={pk.P}, p1={ld.p1:g}, p2={ld.p2:g}, F={ld.F:g}, "
            f"right_wall={pk.right_wall}")


@dataclass
class Hull:
    """What the LP found: which forces can be positive, and a point well inside."""

    system: ForceSystem
    positive: np.ndarray      # bool per variable: positive in some state
    interior: np.ndarray      # a state with every `positive` force >= margin
    margin: float

    @property
    def n_free(self) -> int:
        return int(self.positive.sum())


def _scale(system: ForceSystem) -> float:
    ld = system.loads
    return max(ld.p1, ld.p2, ld.F, 1e-12)


def _lp(c, A_eq, b_eq, bounds, A_ub=None, b_ub=None):
    return linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")


def _infeasibility_reason(system: ForceSystem) -> str:
    pk, ld = system.packing, system.loads
    top = ld.top_load(pk)
    # The end grains of the top row have only one diagonal below them: F4 = p1 - W_ext/sqrt3.
    if ld.p1 < top[0] / SQRT3 - 1e-12:
        return (f"the end grains of the top row cannot balance: they need p1 >= p2/sqrt3 = "
                f"{top[0] / SQRT3:.4g}")
    return ("no non-negative contact forces balance every grain "
            f"(the overload F/p1 = {ld.F / max(ld.p1, 1e-300):.3g} is too large for a packing this narrow, "
            "or the pressures are incompatible)")


def check_feasible(system: ForceSystem) -> None:
    """Raise InfeasibleCase unless some state exists (one plain LP: cheap, for config checks)."""
    A = system.A.tocsc()
    res = _lp(np.zeros(system.n_vars), A, system.b, [(0, None)] * system.n_vars)
    if res.status == 2:
        raise InfeasibleCase(f"{describe_case(system)} is infeasible: {_infeasibility_reason(system)}")


def analyse(system: ForceSystem, tol: float = 1e-9) -> Hull:
    """Check feasibility, find the forced-zero forces and a relative-interior point."""
    A, b = system.A.tocsc(), system.b
    n = system.n_vars
    scale = _scale(system)
    # One homogenised LP finds every force that can be positive (Freund, Roundy & Todd 1985):
    # A f = lam b, lam >= 1, 0 <= t <= 1, t <= f, maximise sum t. Scaled solutions add, so
    # t_k = 1 at the optimum for every force that is positive in some state.
    I = sp.identity(n, format="csc")
    c = np.concatenate([np.zeros(n + 1), -np.ones(n)])
    A_eq = sp.hstack([A, sp.csc_matrix(-b.reshape(-1, 1)), sp.csc_matrix((A.shape[0], n))])
    A_ub = sp.hstack([-I, sp.csc_matrix((n, 1)), I])
    res = _lp(c, A_eq, np.zeros(A.shape[0]), [(0, None)] * n + [(1, None)] + [(0, 1)] * n,
              A_ub=A_ub, b_ub=np.zeros(n))
    if res.status == 2:
        raise InfeasibleCase(f"{describe_case(system)} is infeasible: {_infeasibility_reason(system)}")
    if res.status != 0:
        raise InfeasibleCase(f"{describe_case(system)}: the feasibility linear program failed ({res.message})")
    positive = res.x[n + 1:] > 0.5

    # Chebyshev-like centre: maximise the smallest positive force.
    pos = np.flatnonzero(positive)
    k = pos.size
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = sp.hstack([A, sp.csc_matrix((A.shape[0], 1))])
    A_ub = sp.hstack([-sp.csc_matrix((np.ones(k), (np.arange(k), pos)), shape=(k, n)),
                      sp.csc_matrix(np.ones((k, 1)))])
    bounds = [(0, None) if p else (0, 0) for p in positive] + [(0, scale)]
    res = _lp(c, A_eq, b, bounds, A_ub=A_ub, b_ub=np.zeros(k))
    if res.status != 0 or res.x[-1] <= tol * scale and k:
        raise InfeasibleCase(f"{describe_case(system)} is infeasible: its polytope has no interior")
    interior = np.clip(res.x[:n], 0, None)
    interior[~positive] = 0.0
    return Hull(system, positive, interior, float(res.x[-1]) if k else 0.0)


def dispersed_point(hull: Hull, rng: np.random.Generator, reach: float = 0.9) -> np.ndarray:
    """A random state far from the centre, for a chain's start: the vertex of the polytope
    that maximises a random linear objective (a normal vector drawn from `rng`), pulled back
    toward the hull's interior point by 1 - reach, so that every positive force stays
    >= (1 - reach) * margin. Exact (a convex combination of two states) and reproducible."""
    system = hull.system
    pos = np.flatnonzero(hull.positive)
    if pos.size == 0:
        return hull.interior.copy()
    objective = np.zeros(system.n_vars)
    objective[pos] = -rng.standard_normal(pos.size)
    bounds = [(0, None) if p else (0, 0) for p in hull.positive]
    res = _lp(objective, system.A.tocsc(), system.b, bounds)
    if res.status != 0:  # unbounded cannot happen (forces are bounded by the loads); be safe anyway
        return hull.interior.copy()
    vertex = np.clip(res.x, 0.0, None)
    vertex[~hull.positive] = 0.0
    return hull.interior + reach * (vertex - hull.interior)
