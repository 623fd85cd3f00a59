"""The equilibrium system A f = b over contact forces and wall and floor reactions.

Frictionless (`ForceSystem`). Unknowns, in this order: every grain-grain contact force
(compressive, >= 0), the right-wall reaction of every row (rigid wall only), the floor
reaction of every grain of layer N. The left piston (p1 on every row), a piston right wall
(p1) and the top loads W_ext(j) = p2 + F delta(j, j0) are known and sit in b.
Row 2g of A is the x balance of grain g, row 2g+1 its y balance.

Frictional (`FrictionalForceSystem`, Coulomb coefficient mu > 0 between grains; walls and
floor stay frictionless). A contact carries a normal force n >= 0 and a tangential force t
with |t| <= mu n. Writing n = a + c and t = mu (a - c), the two inequalities become a >= 0 and
c >= 0: the contact force is a non-negative combination of the two edges of its friction cone,
u + mu tau and u - mu tau (u the unit normal from grain a to grain b, tau = u turned by +90
degrees). The map (n, t) -> (a, c) is linear, so the uniform measure in (n, t) is uniform in
(a, c), and the polytope keeps the form {x >= 0 : A x = b}. Unknowns: (a, c) of every contact,
then the wall and floor reactions as above. Rows 3g, 3g+1 and 3g+2 of A are grain g's x, y
and torque balance. The tangential force acts at the contact point, half a diameter from each
centre, and turns both grains the same way: its torque about either centre is -t/2, so each
grain's tangential forces sum to zero. Loads, walls and the floor act through the centres or
normally, and carry no torque.
"""
from __future__ import annotations

import math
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

    @property
    def unit(self) -> float:
        """The loads' own scale: the power of two nearest the pressure max(p1, p2), or nearest F
        where there is no pressure (1 for no load at all).

        The model has no scale of its own: multiplying every load by c multiplies every state
        by c. Setups and samplers work in this unit, so a copy of the loads scaled by a power
        of two runs the same arithmetic bit for bit (dividing by a power of two is exact), and
        every tolerance is relative. The pressure sets it, not F, so that a packing and its
        baseline (F = 0) share it."""
        pressure = max(self.p1, self.p2)
        scale = pressure if pressure > 0 else self.F
        if not scale > 0:
            return 1.0
        mantissa, exponent = math.frexp(scale)  # scale = mantissa 2^exponent, mantissa in [1/2, 1)
        return math.ldexp(1.0, exponent if mantissa >= math.sqrt(0.5) else exponent - 1)

    def in_units(self) -> Loads:
        """The same loads in units of `unit`."""
        u = self.unit
        return Loads(self.p1 / u, self.p2 / u, self.F / u)


class ForceSystem:
    """Sparse equilibrium system of one packing under given loads, without friction."""

    mu = 0.0
    vars_per_contact = 1

    def __init__(self, packing: Packing, loads: Loads):
        self.packing = packing
        self.loads = loads

    @property
    def frictionless(self) -> ForceSystem:
        """The same packing and loads without friction (itself here)."""
        return self

    def contact_variables(self, contact) -> np.ndarray:
        """The variables of contact(s) `contact`: (..., vars_per_contact) int64."""
        c = np.asarray(contact, dtype=np.int64)
        return c[..., None] * self.vars_per_contact + np.arange(self.vars_per_contact)

    def normal_forces(self, f: np.ndarray) -> np.ndarray:
        """(n_contacts,) the normal force of every grain-grain contact."""
        return f[:self.n_contacts]

    def tangential_forces(self, f: np.ndarray) -> np.ndarray:
        """(n_contacts,) the tangential force of every contact (0 without friction)."""
        return np.zeros(self.n_contacts)

    def embed(self, f: np.ndarray) -> np.ndarray:
        """A frictionless state (of `frictionless`) as a state of this system."""
        return f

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
    def n_contact_vars(self) -> int:
        return self.vars_per_contact * self.n_contacts

    @property
    def n_vars(self) -> int:
        return self.n_contact_vars + self.n_wall + self.n_floor

    def wall_var(self, i: int) -> int:
        return self.n_contact_vars + i

    def floor_var(self, j: int) -> int:
        return self.n_contact_vars + self.n_wall + j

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
    def _downward(self) -> np.ndarray:
        """(n_contacts, vars_per_contact) the downward force on grain b per unit of each of the
        contact's variables: sqrt3/2 for a frictionless diagonal."""
        return np.full((self.n_contacts, 1), SQRT3 / 2)

    @cached_property
    def W_map(self) -> sp.csr_matrix:
        """W(g) = W_map @ f: the downward force g exerts through its lower contacts F5 and F6
        (sqrt3/2 (F5 + F6) without friction), the floor reaction in layer N."""
        pk = self.packing
        downward = self._downward()
        rows, cols, vals = [], [], []
        for g in range(pk.n_grains):
            if pk.layer_of[g] == pk.N:
                rows.append(g)
                cols.append(self.floor_var(pk.column_of[g]))
                vals.append(1.0)
                continue
            for slot in (4, 5):
                c = pk.contact_of_slot[g, slot]
                if c >= 0:  # g is grain a of the contact, the grain below is b
                    rows += [g] * self.vars_per_contact
                    cols += self.contact_variables(c).tolist()
                    vals += downward[c].tolist()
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


class FrictionalForceSystem(ForceSystem):
    """The equilibrium system with Coulomb friction mu > 0 between grains (module docstring):
    variables (a, c) per contact, n = a + c, t = mu (a - c); three rows per grain."""

    vars_per_contact = 2

    def __init__(self, packing: Packing, loads: Loads, mu: float):
        if not mu > 0:
            raise ValueError(f"a frictional system needs mu > 0, got {mu!r}")
        super().__init__(packing, loads)
        self.mu = float(mu)

    @cached_property
    def frictionless(self) -> ForceSystem:
        return ForceSystem(self.packing, self.loads)

    @cached_property
    def variable_names(self) -> list[str]:
        pk = self.packing
        names = []
        for a, b in pk.contacts:
            pair = f"({pk.layer_of[a]},{pk.column_of[a]})-({pk.layer_of[b]},{pk.column_of[b]})"
            names += [f"contact {pair} cone edge +", f"contact {pair} cone edge -"]
        names += [f"right wall on row {i}" for i in range(self.n_wall)]
        names += [f"floor under ({pk.N},{j})" for j in range(self.n_floor)]
        return names

    def _edges(self) -> tuple[np.ndarray, np.ndarray]:
        """(n_contacts, 2) the friction cone's two edges, u + mu tau and u - mu tau."""
        u = self.packing.contact_unit
        tau = np.stack([-u[:, 1], u[:, 0]], axis=1)
        return u + self.mu * tau, u - self.mu * tau

    @cached_property
    def A(self) -> sp.csr_matrix:
        pk = self.packing
        plus, minus = self._edges()
        rows, cols, vals = [], [], []
        for c, (a, b) in enumerate(pk.contacts):
            for grain, sign in ((b, 1.0), (a, -1.0)):
                for k, edge in enumerate((plus[c], minus[c])):
                    rows += [3 * grain, 3 * grain + 1]
                    cols += [2 * c + k] * 2
                    vals += [sign * edge[0], sign * edge[1]]
                # torque -t/2 on both grains, t = mu (a - c): sum of t = 0
                rows += [3 * grain + 2] * 2
                cols += [2 * c, 2 * c + 1]
                vals += [self.mu, -self.mu]
        for i in range(self.n_wall):
            rows.append(3 * (pk.row_start[i + 1] - 1))
            cols.append(self.wall_var(i))
            vals.append(-1.0)
        for j in range(self.n_floor):
            rows.append(3 * pk.grain_index(pk.N, j) + 1)
            cols.append(self.floor_var(j))
            vals.append(1.0)
        return sp.csr_matrix((vals, (rows, cols)), shape=(3 * pk.n_grains, self.n_vars))

    @cached_property
    def b(self) -> np.ndarray:
        frictionless = ForceSystem.b.func(self).reshape(-1, 2)
        return np.hstack([frictionless, np.zeros((self.packing.n_grains, 1))]).ravel()

    def _downward(self) -> np.ndarray:
        """The force on b is a (u + mu tau) + c (u - mu tau), normal and tangential parts: W keeps
        both, and the sum rule holds because the walls are frictionless."""
        plus, minus = self._edges()
        return -np.stack([plus[:, 1], minus[:, 1]], axis=1)

    def normal_forces(self, f: np.ndarray) -> np.ndarray:
        ac = f[:self.n_contact_vars].reshape(-1, 2)
        return ac[:, 0] + ac[:, 1]

    def tangential_forces(self, f: np.ndarray) -> np.ndarray:
        ac = f[:self.n_contact_vars].reshape(-1, 2)
        return self.mu * (ac[:, 0] - ac[:, 1])

    @cached_property
    def embedding(self) -> sp.csr_matrix:
        """(n_vars, frictionless n_vars): a frictionless state or self-stress as a frictional one,
        t = 0, so a = c = n/2 on every contact, the reactions unchanged."""
        n_c, n_cv = self.n_contacts, self.n_contact_vars
        n_reactions = self.n_vars - n_cv
        rows = np.concatenate([np.arange(0, n_cv, 2), np.arange(1, n_cv, 2), n_cv + np.arange(n_reactions)])
        cols = np.concatenate([np.arange(n_c), np.arange(n_c), n_c + np.arange(n_reactions)])
        vals = np.concatenate([np.full(2 * n_c, 0.5), np.ones(n_reactions)])
        return sp.csr_matrix((vals, (rows, cols)), shape=(self.n_vars, n_c + n_reactions))

    def embed(self, f: np.ndarray) -> np.ndarray:
        """A frictionless state as a frictional one (`embedding`)."""
        return self.embedding @ f

    def grain_forces(self, f: np.ndarray) -> np.ndarray:
        """(n_grains, 6) the normal parts of F1..F6 (the tangential ones: `tangential_forces`)."""
        return ForceSystem.grain_forces(self, self.frictionless_view(f))

    def frictionless_view(self, f: np.ndarray) -> np.ndarray:
        """The normal forces and reactions laid out as a frictionless state (not balanced)."""
        return np.concatenate([self.normal_forces(f), f[self.n_contact_vars:]])


def make_system(packing: Packing, loads: Loads, mu: float = 0.0) -> ForceSystem:
    """The equilibrium system of a packing: frictionless for mu = 0 (exactly today's), else Coulomb."""
    return ForceSystem(packing, loads) if mu == 0 else FrictionalForceSystem(packing, loads, mu)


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
