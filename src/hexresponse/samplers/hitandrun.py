"""`hitandrun`: coordinate hit-and-run in force space over a local-plus-boundary basis.

Directions are self-stress states (A v = 0, zero on forces that vanish in every
state):
- wheels: around every grain with six grain neighbours, +1 on the six spokes and
  -1 on the six rim contacts (each grain of the rim is then balanced);
- boundary modes: an orthonormal basis of what the wheels leave out of the null
  space (top row, walls, floor), computed once by dense linear algebra.
A move picks a direction v, computes the exact chord {t : f + t v >= 0} from the
non-zeros of v, and draws t uniformly on it. Each move leaves the uniform measure
invariant and the directions span the affine hull, so the chain is exact for any
right wall, pressure and overload.
"""
from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..feasibility import Hull
from ..forces import ForceSystem


def wheel_vectors(system: ForceSystem) -> sp.csr_matrix:
    """(n_wheels, n_vars) the wheel self-stresses of the packing."""
    pk = system.packing
    nb, slot = pk.neighbours, pk.contact_of_slot
    lookup = {(int(a), int(b)): c for c, (a, b) in enumerate(pk.contacts)}
    ring = (0, 1, 3, 5, 4, 2)  # F1, F2, F4, F6, F5, F3: neighbours in angular order
    rows, cols, vals = [], [], []
    n = 0
    for g in range(pk.n_grains):
        if (nb[g] < 0).any():
            continue
        for k in range(6):
            rows.append(n); cols.append(int(slot[g, k])); vals.append(1.0)
        for a, b in zip(ring, ring[1:] + ring[:1]):
            u, v = int(nb[g, a]), int(nb[g, b])
            rows.append(n); cols.append(lookup[(min(u, v), max(u, v))]); vals.append(-1.0)
        n += 1
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, system.n_vars))


DENSE_LIMIT = 1500   # reduced variables; above it the sparse route is cheaper and fits in memory


def boundary_modes(A: sp.csr_matrix, wheels: sp.csr_matrix) -> np.ndarray:
    """Orthonormal basis of {v : A v = 0, v orthogonal to every wheel}, as columns.

    Small systems: dense SVDs. Large ones: these are the zero modes of the sparse
    positive semi-definite M = A^T A + Wh^T Wh, found by shift-invert Lanczos; the gap
    above zero is ~1e-3 at N = 40, so they come out at machine precision.
    """
    n = A.shape[1]
    if n <= DENSE_LIMIT:
        null = scipy.linalg.null_space(A.toarray())
        if wheels.shape[0] == 0:
            return null
        return null @ scipy.linalg.null_space((null.T @ wheels.T.toarray()).T)
    M = (A.T @ A + wheels.T @ wheels).tocsc()
    k = min(n - 2, 64)
    while True:
        values, vectors = spla.eigsh(M, k=k, sigma=-1e-3, which="LM", tol=1e-14)
        zero = np.abs(values) < 1e-9
        if not zero.all() or k == n - 2:
            break
        k = min(n - 2, 2 * k)
    modes = vectors[:, zero]
    assert abs(A @ modes).max() < 1e-11 and (wheels.shape[0] == 0 or abs(wheels @ modes).max() < 1e-11)
    return modes


@dataclass
class DirectionSet:
    """Move directions in the reduced variables (forces that can be positive)."""

    indptr: np.ndarray
    indices: np.ndarray
    values: np.ndarray
    n_wheels: int
    n_boundary: int


def direction_set(hull: Hull) -> DirectionSet:
    system = hull.system
    pos = np.flatnonzero(hull.positive)
    A_sparse = system.A[:, pos].tocsr()
    wheels = wheel_vectors(system)
    keep = np.asarray(abs(wheels[:, ~hull.positive]).sum(axis=1)).ravel() == 0
    wheels = wheels[keep][:, pos]
    if wheels.shape[0]:
        residual = abs(A_sparse @ wheels.T).max()
        assert residual < 1e-12, f"wheel is not a self-stress: {residual}"
    boundary = boundary_modes(A_sparse, wheels)
    boundary[np.abs(boundary) < 1e-13] = 0.0
    all_dirs = sp.vstack([wheels, sp.csr_matrix(boundary.T)]).tocsr()
    all_dirs.sort_indices()
    return DirectionSet(all_dirs.indptr.astype(np.int64), all_dirs.indices.astype(np.int64),
                        all_dirs.data.astype(np.float64), int(wheels.shape[0]), int(boundary.shape[1]))


@numba.njit(cache=True)
def _chord_move(d, f, indptr, indices, values):
    """Move f uniformly along the chord through f in direction d; returns the chord length."""
    lo = -np.inf
    hi = np.inf
    for p in range(indptr[d], indptr[d + 1]):
        v = values[p]
        x = f[indices[p]]
        if x < 0.0:
            x = 0.0
        if v > 0.0:
            t = -x / v
            if t > lo:
                lo = t
        elif v < 0.0:
            t = -x / v
            if t < hi:
                hi = t
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        return 0.0
    t = lo + (hi - lo) * np.random.random()
    for p in range(indptr[d], indptr[d + 1]):
        f[indices[p]] += t * values[p]
    return hi - lo


@numba.njit(cache=True)
def run_sweeps(n_sweeps, batch_size, f, indptr, indices, values, n_wheels, n_boundary,
               W_indptr, W_indices, W_values, batch_sum, sum_sq, counts):
    """n_sweeps sweeps of n_wheels wheel moves and n_boundary boundary moves each."""
    n_grains = W_indptr.shape[0] - 1
    for sweep in range(n_sweeps):
        for _ in range(n_wheels):
            if _chord_move(np.random.randint(n_wheels), f, indptr, indices, values) > 0.0:
                counts[0] += 1
            else:
                counts[1] += 1
        for _ in range(n_boundary):
            if _chord_move(n_wheels + np.random.randint(n_boundary), f, indptr, indices, values) > 0.0:
                counts[0] += 1
            else:
                counts[1] += 1
        if batch_size > 0:
            b = sweep // batch_size
            for g in range(n_grains):
                w = 0.0
                for p in range(W_indptr[g], W_indptr[g + 1]):
                    w += W_values[p] * f[W_indices[p]]
                batch_sum[b, g] += w
                sum_sq[g] += w * w
