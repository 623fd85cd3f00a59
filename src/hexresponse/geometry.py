"""Geometry of the hexagonal packing: layers, rows, grain positions and contacts.

Layer i = 0..N (0 on top) sits at y = -i*sqrt(3)/2. Even layers hold P grains at
X = j, odd layers P-1 grains at X = j + 1/2 (docs/model.md, "Geometry"). Grains are
numbered layer by layer, left to right; `grain_index(i, j)` and `layer_of`/`column_of`
map between the two.

The load enters at (0, j0), X0 = j0. The two lattice directions from it, X = X0 -+ i/2
(x = -+ z/2 in reduced coordinates x = (X - X0)/N, z = i/N), are the "edges" of the
response; grains with |x| < z/2 are its "interior". This module is the one place that
answers which grain lies on an edge, which grains are interior and which depths z are
layers.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

SQRT3 = float(np.sqrt(3.0))

# The paper's force labels on a grain, with the neighbour offset each points to.
FORCE_LABELS = ("F1", "F2", "F3", "F4", "F5", "F6")
FORCE_NAMES = {
    "F1": "upper-left", "F2": "upper-right", "F3": "left",
    "F4": "right", "F5": "lower-left", "F6": "lower-right",
}
RIGHT_WALLS = ("rigid", "piston")
SIDES = {"left": -1, "right": +1}   # the lattice directions X = X0 -+ i/2
INTERIOR_MARGIN = 1e-9              # grains on an edge, |x| = z/2, are not interior


def layer_at(z: float, N: int) -> int | None:
    """The layer i with i/N = z, or None when depth z falls between layers of this N."""
    i = z * N
    return int(round(i)) if abs(i - round(i)) <= 1e-9 else None


@dataclass(frozen=True)
class Packing:
    """An N x P hexagonal packing: N+1 layers, P (odd) grains in even layers."""

    N: int
    P: int
    right_wall: str = "rigid"

    def __post_init__(self):
        if self.N < 1:
            raise ValueError(f"N must be >= 1, got {self.N}")
        if self.P < 3 or self.P % 2 == 0:
            raise ValueError(f"P must be odd and >= 3, got {self.P}")
        if self.right_wall not in RIGHT_WALLS:
            raise ValueError(f"right_wall must be one of {RIGHT_WALLS}, got {self.right_wall!r}")

    # --- rows -------------------------------------------------------------
    @property
    def j0(self) -> int:
        """Column of the loaded grain in the top layer."""
        return (self.P - 1) // 2

    @property
    def X0(self) -> float:
        return float(self.j0)

    def row_length(self, i: int) -> int:
        return self.P if i % 2 == 0 else self.P - 1

    @cached_property
    def row_lengths(self) -> np.ndarray:
        return np.array([self.row_length(i) for i in range(self.N + 1)], dtype=np.int64)

    @cached_property
    def row_start(self) -> np.ndarray:
        """Index of the first grain of each layer; row_start[N+1] is the grain count."""
        return np.concatenate([[0], np.cumsum(self.row_lengths)]).astype(np.int64)

    @property
    def n_grains(self) -> int:
        return int(self.row_start[-1])

    def grain_index(self, i: int, j: int) -> int:
        if not (0 <= i <= self.N and 0 <= j < self.row_length(i)):
            raise IndexError(f"no grain at layer {i}, column {j}")
        return int(self.row_start[i] + j)

    @cached_property
    def layer_of(self) -> np.ndarray:
        return np.repeat(np.arange(self.N + 1), self.row_lengths)

    @cached_property
    def column_of(self) -> np.ndarray:
        return np.arange(self.n_grains) - self.row_start[self.layer_of]

    @cached_property
    def X(self) -> np.ndarray:
        """Horizontal position of every grain (unit diameter)."""
        return self.column_of + 0.5 * (self.layer_of % 2)

    @cached_property
    def y(self) -> np.ndarray:
        return -self.layer_of * SQRT3 / 2

    # --- neighbours ---------------------------------------------------------
    @cached_property
    def neighbours(self) -> np.ndarray:
        """(n_grains, 6) grain index of the neighbour behind F1..F6, or -1 (wall, floor, none)."""
        offsets = [(-1, -0.5), (-1, 0.5), (0, -1.0), (0, 1.0), (1, -0.5), (1, 0.5)]
        table = np.full((self.n_grains, 6), -1, dtype=np.int64)
        for k, (di, dX) in enumerate(offsets):
            layer = self.layer_of + di
            inside = (layer >= 0) & (layer <= self.N)
            layer = np.clip(layer, 0, self.N)
            column = np.rint(self.X + dX - 0.5 * (layer % 2)).astype(np.int64)
            inside &= (column >= 0) & (column < self.row_lengths[layer])
            table[inside, k] = self.row_start[layer[inside]] + column[inside]
        return table

    @cached_property
    def contacts(self) -> np.ndarray:
        """(n_contacts, 2) grain pairs (a, b) in contact, a above or left of b, ordered by a
        and then by b (right, lower-left, lower-right)."""
        below = self.neighbours[:, 3:6]
        a, k = np.nonzero(below >= 0)
        return np.stack([a, below[a, k]], axis=1).astype(np.int64).reshape(-1, 2)

    @cached_property
    def contact_kind(self) -> np.ndarray:
        """'h' for horizontal contacts in a row, 'd' for diagonal ones."""
        a, b = self.contacts.T
        return np.where(self.layer_of[a] == self.layer_of[b], "h", "d")

    @cached_property
    def contact_unit(self) -> np.ndarray:
        """Unit vector from grain a to grain b of every contact."""
        a, b = self.contacts.T
        d = np.stack([self.X[b] - self.X[a], self.y[b] - self.y[a]], axis=1)
        return d / np.linalg.norm(d, axis=1, keepdims=True)

    @cached_property
    def contact_of_slot(self) -> np.ndarray:
        """(n_grains, 6) contact index carrying F1..F6 of each grain, or -1."""
        n = self.n_grains
        keys = self.contacts[:, 0] * n + self.contacts[:, 1]  # ascending: contacts are ordered by (a, b)
        g = np.repeat(np.arange(n), 6).reshape(n, 6)
        h = self.neighbours
        table = np.full((n, 6), -1, dtype=np.int64)
        has = h >= 0
        table[has] = np.searchsorted(keys, np.minimum(g, h)[has] * n + np.maximum(g, h)[has])
        return table

    def is_even_row_end(self) -> np.ndarray:
        """Grains at the ends of even rows (they lack their outer diagonal contacts)."""
        even = self.layer_of % 2 == 0
        end = (self.column_of == 0) | (self.column_of == self.row_lengths[self.layer_of] - 1)
        return even & end

    # --- reduced coordinates -------------------------------------------------
    @cached_property
    def x_reduced(self) -> np.ndarray:
        return (self.X - self.X0) / self.N

    @cached_property
    def z_reduced(self) -> np.ndarray:
        return self.layer_of / self.N

    def to_grid(self, values: np.ndarray, fill=np.nan) -> np.ndarray:
        """Arrange per-grain values on the (layer, column) grid of shape (N+1, P), NaN where no grain."""
        values = np.asarray(values)
        grid = np.full(values.shape[:-1] + (self.N + 1, self.P), fill, dtype=float)
        grid[..., self.layer_of, self.column_of] = values
        return grid

    def from_grid(self, grid: np.ndarray) -> np.ndarray:
        return np.asarray(grid)[..., self.layer_of, self.column_of]

    @cached_property
    def interior(self) -> np.ndarray:
        """Grains strictly inside the triangle below the load, |x| < z/2."""
        return np.abs(self.x_reduced) < self.z_reduced / 2 - INTERIOR_MARGIN

    def edge_column(self, i: int, side: str) -> int:
        """Column of layer i on the lattice direction X = X0 -+ i/2 (side "left" or "right");
        where that line has left the packing (P < 2N + 1), the row's end grain nearest to it."""
        X = self.X0 + SIDES[side] * i / 2
        column = int(round(X - 0.5 * (i % 2)))
        return min(max(column, 0), self.row_length(i) - 1)

    def edge_grains(self, side: str) -> np.ndarray:
        """Grain index on the lattice direction `side` in layers 1..N."""
        return np.array([self.grain_index(i, self.edge_column(i, side)) for i in range(1, self.N + 1)], np.int64)
