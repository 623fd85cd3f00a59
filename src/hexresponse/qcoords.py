"""The paper's q-coordinates: q(i,j) is the fraction of W(i,j) sent down-left.

Given all q's, the loads W and the lateral forces follow layer by layer
(the paper's Eqs. (1), (3) and (5)):
    W(i+1, .) = (1 - q_ul) W_ul + q_ur W_ur,
    F4 - F3   = (2/sqrt3) (q W - b),   b = q_ur W_ur  (b = W_ext/2 on the top layer).
Some q's are fixed by geometry: 0 on the left end of even rows, 1 on the right end
(they lack an outer diagonal), and 1/2 on layer N (the floor takes the load, and the
formula for F4 - F3 with q = 1/2 is the bottom row's balance).

Laterals are stored per row: lateral[row_start[i] + i + k], k = 0..n_i, is the force
between grain k-1 and grain k of row i (k = 0: the left wall, k = n_i: the right wall).
"""
from __future__ import annotations

import numba
import numpy as np

from .forces import ForceSystem
from .geometry import SQRT3, Packing

TWO_OVER_SQRT3 = 2.0 / SQRT3


def fixed_q(packing: Packing) -> np.ndarray:
    """q fixed by geometry (NaN where q is a coordinate)."""
    q = np.full(packing.n_grains, np.nan)
    ends = packing.is_even_row_end() & (packing.layer_of < packing.N)
    q[ends & (packing.column_of == 0)] = 0.0
    q[ends & (packing.column_of > 0)] = 1.0
    q[packing.layer_of == packing.N] = 0.5
    return q


def lateral_index(packing: Packing, i: int, k: int) -> int:
    return int(packing.row_start[i] + i + k)


@numba.njit(cache=True, inline="always")
def _load_from_above(g, q, W, upper_left, upper_right):
    """(W, b) of grain g below the top row: the load it receives, (1 - q_ul) W_ul + q_ur W_ur,
    and b = q_ur W_ur, the part that comes down-left from its upper-right neighbour."""
    w = 0.0
    incoming_right = 0.0
    ul = upper_left[g]
    ur = upper_right[g]
    if ul >= 0:
        w += W[ul] - q[ul] * W[ul]  # the Metropolis kernel repeats this arithmetic exactly
    if ur >= 0:
        incoming_right = q[ur] * W[ur]
        w += incoming_right
    return w, incoming_right


@numba.njit(cache=True)
def forward_pass(q, top_load, p1, row_start, upper_left, upper_right, W, lateral):
    """Fill W (per grain) and lateral (per row slot) from q; pure, no allocation."""
    n_layers = row_start.shape[0] - 1
    for i in range(n_layers):
        start = row_start[i]
        n = row_start[i + 1] - start
        lat = start + i
        lateral[lat] = p1
        for k in range(n):
            g = start + k
            if i == 0:
                W[g] = top_load[k]
                incoming_right = 0.5 * top_load[k]
            else:
                W[g], incoming_right = _load_from_above(g, q, W, upper_left, upper_right)
            lateral[lat + k + 1] = lateral[lat + k] + TWO_OVER_SQRT3 * (q[g] * W[g] - incoming_right)


@numba.njit(cache=True)
def _constructed_q(q_fixed, q_wish, top_load, p1, floor, eps, mirror, row_start, upper_left, upper_right):
    """(n_grains,) q of a state built row by row: each free q as near q_wish[g] as keeps the
    laterals of its row >= floor, within [eps, 1 - eps]. The first grain of an odd row also
    keeps the even row below it feasible: that row's end grain (q = 0) loses 2/sqrt3 of
    what it receives down-left. With `mirror`, only the left half is chosen and the right
    half mirrors it, q(j) = 1 - q(P' - 1 - j): a mirror-symmetric state, which meets the
    piston wall's row constraints. Where no q keeps a lateral >= floor (the bottom row and
    the end grains, whose q are fixed), the lateral falls below it; callers check."""
    n_layers = row_start.shape[0] - 1
    q = np.empty(row_start[n_layers])
    W = np.empty(row_start[n_layers])
    for i in range(n_layers):
        start = row_start[i]
        n = row_start[i + 1] - start
        lateral = p1
        for k in range(n):
            g = start + k
            if i == 0:
                W[g] = top_load[k]
                incoming_right = 0.5 * top_load[k]
            else:
                W[g], incoming_right = _load_from_above(g, q, W, upper_left, upper_right)
            if not np.isnan(q_fixed[g]):
                q[g] = q_fixed[g]
            elif mirror and 2 * k + 1 == n:
                q[g] = 0.5
            elif mirror and 2 * k + 1 > n:
                q[g] = 1.0 - q[start + n - 1 - k]
            elif W[g] <= 0.0:
                q[g] = q_wish[g]
            else:
                value = max(q_wish[g], (incoming_right + (SQRT3 / 2) * (floor - lateral)) / W[g])
                if k == 0 and i % 2 == 1 and i + 1 < n_layers:
                    value = min(value, (SQRT3 / 2) * (p1 - floor) / W[g])
                q[g] = min(max(value, eps), 1.0 - eps)
            lateral += TWO_OVER_SQRT3 * (q[g] * W[g] - incoming_right)
    return q


class QMap:
    """Maps between q-coordinates and the force vector of a ForceSystem."""

    def __init__(self, system: ForceSystem):
        self.system = system
        pk = system.packing
        self.packing = pk
        self.upper_left = np.ascontiguousarray(pk.neighbours[:, 0])
        self.upper_right = np.ascontiguousarray(pk.neighbours[:, 1])
        self.row_start = np.ascontiguousarray(pk.row_start)
        self.top_load = system.loads.top_load(pk)
        self.q_fixed = fixed_q(pk)

    def loads_and_laterals(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q = self.with_fixed(q)
        W = np.empty(self.packing.n_grains)
        lateral = np.empty(self.packing.n_grains + self.packing.N + 1)
        forward_pass(q, self.top_load, float(self.system.loads.p1), self.row_start,
                     self.upper_left, self.upper_right, W, lateral)
        return W, lateral

    def constructed(self, q_wish: np.ndarray, floor: float, mirror: bool, eps: float = 1e-3) -> np.ndarray:
        """q of a state built row by row near `q_wish` (`_constructed_q`); its laterals are
        >= floor wherever a free q could make them so."""
        return _constructed_q(self.q_fixed, np.asarray(q_wish, dtype=float), self.top_load,
                              float(self.system.loads.p1), float(floor), float(eps), bool(mirror), self.row_start,
                              self.upper_left, self.upper_right)

    def with_fixed(self, q: np.ndarray) -> np.ndarray:
        q = np.array(q, dtype=float)
        fixed = ~np.isnan(self.q_fixed)
        q[fixed] = self.q_fixed[fixed]
        return q

    def forces(self, q: np.ndarray) -> np.ndarray:
        """Force vector of the state with these q's (for the piston wall the q's must
        already satisfy the row constraints; the wall variables are then absent)."""
        pk, sys = self.packing, self.system
        q = self.with_fixed(q)
        W, lateral = self.loads_and_laterals(q)
        f = np.zeros(sys.n_vars)
        slots = pk.contact_of_slot
        above_floor = pk.layer_of < pk.N
        for slot, share in ((4, q), (5, 1.0 - q)):
            has = above_floor & (slots[:, slot] >= 0)
            f[slots[has, slot]] = TWO_OVER_SQRT3 * share[has] * W[has]
        f[sys.floor_var(0) + pk.column_of[~above_floor]] = W[~above_floor]
        right = slots[:, 3] >= 0
        slot_of_right = pk.row_start[pk.layer_of] + pk.layer_of + pk.column_of + 1  # lateral_index(i, k + 1)
        f[slots[right, 3]] = lateral[slot_of_right[right]]
        if sys.n_wall:
            rows = np.arange(pk.N + 1)
            f[sys.wall_var(0) + rows] = lateral[pk.row_start[1:] + rows]
        return f

    def q_of(self, f: np.ndarray) -> np.ndarray:
        """q from a force vector; 1/2 where a grain carries nothing (q is then undefined)."""
        pk, sys = self.packing, self.system
        W = sys.W(f)
        q = np.full(pk.n_grains, 0.5)
        lower_left = pk.contact_of_slot[:, 4]
        carry = (W > 0) & (pk.layer_of < pk.N)
        has = carry & (lower_left >= 0)
        q[has] = (SQRT3 / 2) * f[lower_left[has]] / W[has]
        q[carry & (lower_left < 0)] = 0.0
        return self.with_fixed(q)
