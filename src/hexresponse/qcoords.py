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
                w = 0.0
                incoming_right = 0.0
                ul = upper_left[g]
                ur = upper_right[g]
                if ul >= 0:
                    w += (1.0 - q[ul]) * W[ul]
                if ur >= 0:
                    incoming_right = q[ur] * W[ur]
                    w += incoming_right
                W[g] = w
            lateral[lat + k + 1] = lateral[lat + k] + TWO_OVER_SQRT3 * (q[g] * W[g] - incoming_right)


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
        for g in range(pk.n_grains):
            i, k = int(pk.layer_of[g]), int(pk.column_of[g])
            if i < pk.N:
                for slot, share in ((4, q[g]), (5, 1.0 - q[g])):
                    if slots[g, slot] >= 0:
                        f[slots[g, slot]] = TWO_OVER_SQRT3 * share * W[g]
            else:
                f[sys.floor_var(k)] = W[g]
            if slots[g, 3] >= 0:
                f[slots[g, 3]] = lateral[lateral_index(pk, i, k + 1)]
        if sys.n_wall:
            for i in range(pk.N + 1):
                f[sys.wall_var(i)] = lateral[lateral_index(pk, i, pk.row_length(i))]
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
