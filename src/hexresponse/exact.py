"""Exact responses of tiny packings.

Two independent methods:
- `centroid`: the centroid of the force polytope within its affine hull, by vertex
  enumeration and a cone triangulation from an interior point (qhull). Any wall,
  pressure and overload. Exact up to floating-point round-off (about 1e-12).
- `qmodel_rationals`: for the rigid wall with p2 = 0 and F/p1 <= sqrt3/2, the q's are
  independent on [0, 1] with density prod W (a polynomial), so <W> is a ratio of
  polynomial integrals over [0,1]^M, computed in exact rationals.
Because W is linear in the forces, <W> is W at the centroid.
"""
from __future__ import annotations

from fractions import Fraction
from math import factorial

import numpy as np
import scipy.linalg
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from .feasibility import analyse, describe_case
from .forces import ForceSystem, Loads
from .geometry import Packing
from .qcoords import QMap

MAX_EXACT_DIMENSION = 7  # verified: 2-4 s here; dimension 9 did not finish in 5 minutes


class TooLargeForExact(ValueError):
    """The polytope has too many dimensions for vertex enumeration."""


def _unique_points(points: np.ndarray, rel_tol: float = 1e-9) -> np.ndarray:
    """Merge points closer than rel_tol times the cloud's width (qhull returns a
    degenerate vertex once per facet of the dual)."""
    width = max(float(np.ptp(points, axis=0).max()), 1e-300)
    keys = np.round(points / (rel_tol * width)).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return points[np.sort(first)]


def polytope_dimension(system: ForceSystem) -> int:
    hull = analyse(system)
    A = system.A[:, hull.positive].toarray()
    return int(hull.n_free - np.linalg.matrix_rank(A))


def centroid(system: ForceSystem, max_dimension: int = MAX_EXACT_DIMENSION) -> np.ndarray:
    """Centroid of {f >= 0 : A f = b}, as a full force vector."""
    hull = analyse(system)
    pos = hull.positive
    A = system.A[:, pos].toarray()
    basis = scipy.linalg.null_space(A)           # columns span the hull's directions
    d = basis.shape[1]
    if d > max_dimension:
        raise TooLargeForExact(f"{describe_case(system)}: polytope dimension {d} exceeds "
                               f"the exact solver's limit {max_dimension}")
    f0 = hull.interior[pos]
    full = np.zeros(system.n_vars)
    if d == 0:
        full[pos] = f0
        return full
    if d == 1:
        v = basis[:, 0]
        lo = max((-f0[v > 0] / v[v > 0]).max(initial=-np.inf), -np.inf)
        hi = min((-f0[v < 0] / v[v < 0]).min(initial=np.inf), np.inf)
        full[pos] = f0 + 0.5 * (lo + hi) * v
        return full
    # f0 + basis y >= 0  <=>  (-basis) y - f0 <= 0
    halfspaces = np.hstack([-basis, -f0[:, None]])
    vertices = _unique_points(HalfspaceIntersection(halfspaces, np.zeros(d)).intersections)
    try:
        ch = ConvexHull(vertices, qhull_options="Qt")
    except QhullError:
        # Degenerate vertices (more than d active forces) can defeat exact merging;
        # joggling moves points by ~1e-11 of the width, far below what we test.
        ch = ConvexHull(vertices, qhull_options="QJ Pp")
    apex = vertices.mean(axis=0)
    simplices = vertices[ch.simplices]                  # (n_facets, d, d)
    volumes = np.abs(np.linalg.det(simplices - apex)) / factorial(d)
    centres = (simplices.sum(axis=1) + apex) / (d + 1)
    y = (volumes[:, None] * centres).sum(axis=0) / volumes.sum()
    full[pos] = f0 + basis @ y
    return full


def mean_load(packing: Packing, loads: Loads) -> np.ndarray:
    system = ForceSystem(packing, loads)
    return system.W(centroid(system))


def exact_response(packing: Packing, loads: Loads) -> dict:
    """Exact <W>, <W>_0 and G(i,j) per grain by the polytope centroid."""
    W = mean_load(packing, loads)
    W0 = mean_load(packing, loads.without_overload()) if loads.p2 > 0 else np.zeros_like(W)
    return {"W": W, "W0": W0, "G": (W - W0) / loads.F}


# --- exact rationals for the q-model -------------------------------------------------
Poly = dict  # {exponent tuple: Fraction}


def _poly_mul(a: Poly, b: Poly) -> Poly:
    out: Poly = {}
    for ea, ca in a.items():
        for eb, cb in b.items():
            e = tuple(x + y for x, y in zip(ea, eb))
            out[e] = out.get(e, 0) + ca * cb
    return {e: c for e, c in out.items() if c != 0}


def _poly_add(a: Poly, b: Poly) -> Poly:
    out = dict(a)
    for e, c in b.items():
        out[e] = out.get(e, 0) + c
    return {e: c for e, c in out.items() if c != 0}


def _poly_integral(a: Poly) -> Fraction:
    total = Fraction(0)
    for e, c in a.items():
        term = Fraction(c)
        for k in e:
            term /= k + 1
        total += term
    return total


def qmodel_rationals(packing: Packing, F: Fraction = Fraction(1)) -> dict[int, Fraction]:
    """Exact <W(g)>/F for the rigid wall, p2 = 0, F/p1 <= sqrt3/2 (no lateral force binds).

    Returns {grain: Fraction} for every grain inside the loaded triangle.
    """
    if packing.right_wall != "rigid":
        raise ValueError("the q-model rationals hold for the rigid right wall only")
    qmap = QMap(ForceSystem(packing, Loads(1.0, 0.0, 1.0)))
    W_half, _ = qmap.loads_and_laterals(np.full(packing.n_grains, 0.5))
    carries = W_half > 0
    free = np.flatnonzero(np.isnan(qmap.q_fixed) & carries)
    var = {int(g): k for k, g in enumerate(free)}
    M = len(free)
    zero = (0,) * M

    def const(c) -> Poly:
        return {zero: Fraction(c)} if c != 0 else {}

    def q_poly(g: int) -> Poly:
        if g in var:
            e = [0] * M
            e[var[g]] = 1
            return {tuple(e): Fraction(1)}
        fixed = qmap.q_fixed[g]
        # a grain that carries nothing has no q; its value is irrelevant
        return const(Fraction(1, 2) if np.isnan(fixed) else Fraction(fixed).limit_denominator(2))

    W: dict[int, Poly] = {}
    for g in range(packing.n_grains):
        if packing.layer_of[g] == 0:
            W[g] = const(F if g == packing.grain_index(0, packing.j0) else 0)
            continue
        w: Poly = {}
        ul, ur = packing.neighbours[g, 0], packing.neighbours[g, 1]
        if ul >= 0:
            w = _poly_add(w, _poly_mul(_poly_add(const(1), {e: -c for e, c in q_poly(ul).items()}), W[ul]))
        if ur >= 0:
            w = _poly_add(w, _poly_mul(q_poly(ur), W[ur]))
        W[g] = w
    weight = const(1)
    for g in free:
        weight = _poly_mul(weight, W[int(g)])
    Z = _poly_integral(weight)
    return {int(g): _poly_integral(_poly_mul(W[int(g)], weight)) / Z / F
            for g in np.flatnonzero(carries)}
