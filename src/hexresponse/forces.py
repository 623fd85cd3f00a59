"""The equilibrium system A f = b over contact forces and wall and floor reactions.

Unknowns, in this order: every grain-grain contact force (compressive, >= 0), the
right-wall reaction of every row (rigid wall only), the floor reaction of every
grain of layer N. The left piston (p1 on every row), a piston right wall (p1) and
the top loads W_ext(j) = p2 + F delta(j, j0) are known and sit in b.
Row 2g of A is the x balance of grain g, row 2g+1 its y balance.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .geometry import SQRT3, Packing


@dataclass(frozen=True)
class Loads:
    """Side pressure p1, top pressure p2 and point overload F on grain (0, j0)."""

    p1: float
    p2: float
    F: float

    def top_load(self, packing: Packing) -> np.ndarray:
        w = np.full(packing.P, float(self.p2))
        w[packing.j0] += self.F
        return w

    def without_overload(self) -> Loads:
        return Loads(self.p1, self.p2, 0.0)


class ForceSystem:
    """Sparse equilibrium system of one packing under given loads."""

    def __init__(self, packing: Packing, loads: Loads):
        self.packing = packing
        self.loads = loads

    # --- variable layout ---------------------------------------------------
    @property
    def n_contacts(self) -> int:
        return len(self.packing.contacts)

    @property
    def n_wall(self) -> int:
        return self.packing.N + 1 if self.packing.right_wall == "rigid" else 0

    @property
    def n_floor(self) -> int:
        return self.packing.row_length(self.packing.N)

    @property
    def n_vars(self) -> int:
        return self.n_contacts + self.n_wall + self.n_floor

    def wall_var(self, i: int) -> int:
        return self.n_contacts + i

    def floor_var(self, j: int) -> int:
        return self.n_contacts + self.n_wall + j

    @cached_property
    def variable_names(self) -> list[str]:
        pk = self.packing
        names = []
        for a, b in pk.contacts:
            names.append(f"contact ({pk.layer_of[a]},{pk.column_of[a]})-({pk.layer_of[b]},{pk.column_of[b]})")
        names += [f"right wall on row {i}" for i in range(self.n_wall)]
        names += [f"floor under ({pk.N},{j})" for j in range(self.n_floor)]
        return names

    # --- the system ----------------------------------------------------------
    @cached_property
    def A(self) -> sp.csr_matrix:
        pk = self.packing
        rows, cols, vals = [], [], []
        for c, ((a, b), u) in enumerate(zip(pk.contacts, pk.contact_unit)):
            for grain, sign in ((b, 1.0), (a, -1.0)):
                rows += [2 * grain, 2 * grain + 1]
                cols += [c, c]
                vals += [sign * u[0], sign * u[1]]
        for i in range(self.n_wall):
            last = pk.row_start[i + 1] - 1
            rows.append(2 * last)
            cols.append(self.wall_var(i))
            vals.append(-1.0)
        for j in range(self.n_floor):
            g = pk.grain_index(pk.N, j)
            rows.append(2 * g + 1)
            cols.append(self.floor_var(j))
            vals.append(1.0)
        return sp.csr_matrix((vals, (rows, cols)), shape=(2 * pk.n_grains, self.n_vars))

    @cached_property
    def b(self) -> np.ndarray:
        pk = self.packing
        external = np.zeros(2 * pk.n_grains)
        for i in range(pk.N + 1):
            first, last = pk.row_start[i], pk.row_start[i + 1] - 1
            external[2 * first] += self.loads.p1
            if pk.right_wall == "piston":
                external[2 * last] -= self.loads.p1
        top = self.loads.top_load(pk)
        external[2 * np.arange(pk.P) + 1] -= top
        return -external

    # --- observables ---------------------------------------------------------
    @cached_property
    def W_map(self) -> sp.csr_matrix:
        """W(g) = W_map @ f: sqrt3/2 (F5 + F6) above the floor, the floor reaction in layer N."""
        pk = self.packing
        rows, cols, vals = [], [], []
        for g in range(pk.n_grains):
            if pk.layer_of[g] == pk.N:
                rows.append(g)
                cols.append(self.floor_var(pk.column_of[g]))
                vals.append(1.0)
                continue
            for slot in (4, 5):
                c = pk.contact_of_slot[g, slot]
                if c >= 0:
                    rows.append(g)
                    cols.append(c)
                    vals.append(SQRT3 / 2)
        return sp.csr_matrix((vals, (rows, cols)), shape=(pk.n_grains, self.n_vars))

    def W(self, f: np.ndarray) -> np.ndarray:
        return self.W_map @ f

    def residual(self, f: np.ndarray) -> float:
        """Largest force imbalance on any grain."""
        return float(np.max(np.abs(self.A @ f - self.b)))

    def grain_forces(self, f: np.ndarray) -> np.ndarray:
        """(n_grains, 6) the paper's F1..F6 on every grain; NaN where a slot has no contact.

        F3 and F4 include the wall forces on the end grains of a row.
        """
        pk = self.packing
        out = np.full((pk.n_grains, 6), np.nan)
        slots = pk.contact_of_slot
        has = slots >= 0
        out[has] = f[slots[has]]
        for i in range(pk.N + 1):
            first, last = pk.row_start[i], pk.row_start[i + 1] - 1
            out[first, 2] = self.loads.p1
            out[last, 3] = f[self.wall_var(i)] if self.n_wall else self.loads.p1
        return out


# --- classes of contacts for the distribution of contact forces P(f) --------------------------
FORCE_CLASSES = ("bulk", "near_load", "bulk_horizontal", "bulk_down_left", "bulk_down_right")
FORCE_BIN_WIDTH = 0.1   # in units of the class's mean force
FORCE_BINS = 60         # f/<f> in [0, 6), and one overflow bin beyond
BULK_MARGIN = 3         # grains from the walls, the top, the floor and (N/4 at least) the load
NEAR_LOAD = 3.0         # grain diameters from the loaded grain


def force_classes(packing: Packing) -> np.ndarray:
    """(len(FORCE_CLASSES), n_contacts) bool: which grain-grain contacts each class holds.

    bulk: both grains at least BULK_MARGIN grains from the walls, the top and the floor, and
    more than max(BULK_MARGIN, N/4) diameters from the loaded grain; near_load: both grains
    within NEAR_LOAD diameters of it; the bulk again by orientation: horizontal, and the two
    diagonals, seen from the upper grain (down-left and down-right)."""
    a, b = packing.contacts.T
    layer, column = packing.layer_of, packing.column_of
    row_length = packing.row_lengths[layer]
    inside = ((layer >= BULK_MARGIN) & (layer <= packing.N - BULK_MARGIN) & (column >= BULK_MARGIN)
              & (column <= row_length - 1 - BULK_MARGIN))
    distance = np.hypot(packing.X - packing.X0, packing.y)
    far = distance > max(BULK_MARGIN, packing.N / 4)
    near = distance <= NEAR_LOAD
    bulk = inside[a] & inside[b] & far[a] & far[b]
    dX = packing.X[b] - packing.X[a]
    horizontal = layer[a] == layer[b]
    return np.stack([bulk, near[a] & near[b], bulk & horizontal, bulk & ~horizontal & (dX < 0),
                     bulk & ~horizontal & (dX > 0)])


def force_histogram(f: np.ndarray, classes: np.ndarray, counts: np.ndarray) -> None:
    """Add one state's normal contact forces f (n_contacts,) to counts (n_classes, FORCE_BINS + 1),
    each class normalised by its own mean in this state; the last bin counts f/<f> >= 6."""
    for k in range(classes.shape[0]):
        values = f[classes[k]]
        mean = values.mean() if values.size else 0.0
        if mean <= 0:
            continue
        bins = np.minimum((values / (mean * FORCE_BIN_WIDTH)).astype(np.int64), FORCE_BINS)
        counts[k] += np.bincount(bins, minlength=FORCE_BINS + 1)
