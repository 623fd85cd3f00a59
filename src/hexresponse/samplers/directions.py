"""The move directions of the hit-and-run sampler: self-stresses of the packing.

A self-stress v changes contact forces without unbalancing any grain (A v = 0), and is
zero on every force that vanishes in every state. Five kinds, in the order a sweep uses them:
- wheels: around every grain with six grain neighbours, +1 on the six spokes and
  -1 on the six rim contacts (each grain of the rim is then balanced);
- patch modes: around every grain that lacks a wheel (top and bottom rows, walls), a
  basis of the self-stresses supported within two contacts of it (wall and floor
  reactions included); they mix the boundary region locally;
- V modes: from every grain, +1 on the straight line of contacts down-left to the
  floor and (about) -1 on the line down-right, closed by the row laterals, walls and
  floor they reach. They move load between the two lattice directions in one step,
  the slow mode of local moves (docs/performance.md);
- wall strip modes: along each wall, in strips of L = 2, 4, 8, ... layers, the self-stress
  that moves most load along the wall column; they mix the slow wall mode under pressure;
  with friction the wall group also holds the reaction exchanges (`exchange_modes`), which
  trade horizontal load between two rows of the rigid wall, the slow mode at p2 = 0;
- complement modes: an orthonormal basis of what wheels and patch modes leave out of
  the null space, computed once by sparse or dense linear algebra (none under pressure
  in every packing measured: wheels and patches span it).
Wheels, patches and the complement span the null space, which makes the sampler exact;
V modes only speed it up. How often a sweep moves along each kind is the set's `rates`
(`FLOW_RATES` without friction, where the billiard flow over the first four kinds does the global
mixing, `billiard`, its rows lengthened by kind, `FLOW_FRAME_SCALES`; with friction
`FRICTION_RATES` at p2 = 0, with the flow over the patches alone from mu = tan 30 degrees
(`frictional_flow`, `SIDEWAYS_FRAME_SCALES`), and under pressure the frictionless rates and
flow). Built once per packing (about 7 s at N = 40, 46 s at N = 80) and stored by `setups`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..cost import SIDEWAYS_FLOW_LAYERS, frictional_flows
from ..feasibility import Hull, analyse
from ..forces import ForceSystem
from .base import SamplerInvariantError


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
        spokes = [int(slot[g, k]) for k in range(6)]
        rim = [lookup[(min(u, v), max(u, v))] for u, v in
               ((int(nb[g, a]), int(nb[g, b])) for a, b in zip(ring, ring[1:] + ring[:1]))]
        rows += [n] * 12
        cols += spokes + rim
        vals += [1.0] * 6 + [-1.0] * 6
        n += 1
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, system.n_vars))


def _line(pk, g: int, slot: int) -> tuple[list[int], int]:
    """Contacts on the straight line from grain g through slot `slot`, and the grain it ends on."""
    contacts, grain = [], g
    while pk.contact_of_slot[grain, slot] >= 0:
        contacts.append(int(pk.contact_of_slot[grain, slot]))
        grain = int(pk.neighbours[grain, slot])
    return contacts, grain


def _row(system: ForceSystem, layer: int) -> list[int]:
    """The lateral contacts of a layer and its right-wall reaction, if any."""
    pk = system.packing
    start = pk.row_start[layer]
    row = [int(pk.contact_of_slot[start + j, 3]) for j in range(pk.row_length(layer) - 1)]
    return row + ([system.wall_var(layer)] if system.n_wall else [])


def _reactions_of_grain(system: ForceSystem) -> dict[int, list[int]]:
    """Wall and floor reaction variables acting on each grain."""
    pk = system.packing
    out: dict[int, list[int]] = {}
    if system.n_wall:
        for i in range(pk.N + 1):
            out.setdefault(int(pk.row_start[i] + pk.row_length(i) - 1), []).append(system.wall_var(i))
    for j in range(pk.row_length(pk.N)):
        out.setdefault(int(pk.row_start[pk.N] + j), []).append(system.floor_var(j))
    return out


def _local_support(system: ForceSystem, positive: np.ndarray, grains: set[int], reactions: dict) -> np.ndarray:
    """The variables that can be positive among the contacts between `grains` (both cone
    edges of a frictional contact) and their wall and floor reactions, sorted."""
    pk = system.packing
    nb, slot = pk.neighbours, pk.contact_of_slot
    contacts = [int(slot[a, k]) for a in grains for k in range(6) if nb[a, k] >= 0 and int(nb[a, k]) in grains]
    support = {int(v) for v in system.contact_variables(contacts).ravel()}
    support.update(v for a in grains for v in reactions.get(a, []))
    return np.array(sorted(v for v in support if positive[v]), dtype=np.int64)


def _local_null_space(system: ForceSystem, A, positive: np.ndarray, grains: set[int], reactions: dict):
    """(support, basis): `_local_support` and an orthonormal basis (columns) of the
    self-stresses supported there (a small dense SVD)."""
    support = _local_support(system, positive, grains, reactions)
    if support.size == 0:
        return support, np.zeros((0, 0))
    sub = A[:, support]
    rows = np.unique(sub.nonzero()[0])
    return support, scipy.linalg.null_space(sub[rows].toarray())


def _project_on_null_space(sub, vector: np.ndarray) -> np.ndarray:
    """vector minus its component in the row space of the sparse `sub`: the self-stress
    nearest to it on sub's support (sparse least squares; a dense SVD if that is inexact)."""
    rows = np.unique(sub.nonzero()[0])
    sub = sub[rows].tocsr()
    y = _least_squares(sub.T, vector)
    mode = vector - sub.T @ y
    if np.abs(sub @ mode).max() > 1e-11 * max(1.0, np.linalg.norm(vector)):
        basis = scipy.linalg.null_space(sub.toarray())
        mode = basis @ (basis.T @ vector)
    return mode


def _least_squares(sub, rhs: np.ndarray) -> np.ndarray:
    """The least-squares solution of sub x = rhs (sub sparse, with few non-empty rows), by a
    sparse LU of the normal equations with a 1e-13 ridge and up to three steps of iterative
    refinement (while the residual is above 1e-14): several times faster than iterative
    LSQR on these long, thin supports, and as exact (residual ~1e-15); callers check it."""
    sub = sp.csc_matrix(sub)
    rows = np.unique(sub.nonzero()[0])
    reduced = sub[rows]
    normal = spla.splu((reduced.T @ reduced + 1e-13 * sp.identity(reduced.shape[1])).tocsc())
    b = rhs[rows]
    x = normal.solve(reduced.T @ b)
    scale = max(1.0, float(np.abs(b).max()))
    for _ in range(3):  # iterative refinement: the normal equations square the condition number
        residual = b - reduced @ x
        if np.abs(residual).max() < 1e-14 * scale:
            break
        x += normal.solve(reduced.T @ residual)
    return x


def patch_modes(system: ForceSystem, positive: np.ndarray, radius: int = 2, centres=None) -> sp.csr_matrix:
    """(n_modes, n_positive) self-stresses supported near each of `centres` (default: every
    grain without a wheel).

    The patch is every grain within `radius` contacts of it; the support, the contacts
    between patch grains that can be positive and their wall and floor reactions; the
    modes, an orthonormal basis of the null space of A on that support.
    """
    pk = system.packing
    A = system.A.tocsc()
    nb = pk.neighbours
    reactions = _reactions_of_grain(system)
    reduced = np.cumsum(positive) - 1
    cols, vals = [], []
    for g in np.flatnonzero((nb < 0).any(axis=1)) if centres is None else centres:
        patch, frontier = {int(g)}, {int(g)}
        for _ in range(radius):
            frontier = {int(h) for a in frontier for h in nb[a] if h >= 0} - patch
            patch |= frontier
        support, basis = _local_null_space(system, A, positive, patch, reactions)
        for mode in basis.T:
            keep = np.abs(mode) > 1e-12
            cols.append(reduced[support[keep]])
            vals.append(mode[keep] / np.linalg.norm(mode[keep]))
    return _stack_rows(cols, vals, int(positive.sum()))


STRIP_WIDTHS = ((3, 1), (8, 3), (16, 6))  # (grains per row in a wall strip, of which the wall band)
# Wider strips, each twice the last with a band of 3/8 of it, while one spans at most this
# fraction of a row: the wall band's load is a mode as wide as the packing is large, and at
# N = 80 strips of 16 grains move it ten times slower than with one of 32 added
# (benchmarks/bench_wall_strips.py). None below P = 96, so N <= 40 keeps the three above.
WIDE_STRIP_FRACTION = 1 / 3


def strip_widths(row_length: int) -> tuple[tuple[int, int], ...]:
    """(width, band) of the wall strips for rows of `row_length` grains: STRIP_WIDTHS, then
    strips twice as wide as the last (band 3/8 of the width) while one spans at most
    WIDE_STRIP_FRACTION of a row. Both constants are read at the call (a benchmark sets them)."""
    widths = list(STRIP_WIDTHS)
    while 2 * widths[-1][0] <= WIDE_STRIP_FRACTION * row_length:
        width = 2 * widths[-1][0]
        widths.append((width, 3 * width // 8))
    return tuple(widths)


def strip_modes(system: ForceSystem, positive: np.ndarray, widths=None) -> sp.csr_matrix:
    """(n_modes, n_positive) self-stresses that move vertical load along a wall, at every scale.

    A strip is the `width` grains next to one wall in layers a..a+L-1, for L = 2, 4, 8, ...
    and the whole height, overlapping by half. Its mode is the self-stress supported in the
    strip that changes most the load W carried by its wall band (the `band` grains next to the
    wall): the projection of that observable's gradient onto the strip's null space. Under
    pressure the load of the band against the grains beside it is the slowest variable of
    local moves (docs/statistics.md). `widths`, (width, band) pairs, defaults to
    `strip_widths` of the packing's rows.
    """
    pk = system.packing
    widths = strip_widths(pk.P) if widths is None else widths
    A = system.A.tocsc()
    W_map = system.W_map.tocsr()
    reactions = _reactions_of_grain(system)
    reduced = np.cumsum(positive) - 1
    n_layers = pk.N + 1
    lengths = sorted({min(2 ** k, n_layers) for k in range(1, int(np.ceil(np.log2(n_layers))) + 1)})
    cols, vals = [], []
    def columns(i, side, width):
        n = pk.row_length(i)
        return range(min(width, n)) if side == "left" else range(max(n - width, 0), n)

    for side, (width, band), L in ((s, w, L) for s in ("left", "right") for w in widths for L in lengths):
            for a in range(0, n_layers - L + 1, max(1, L // 2)):
                layers = range(a, a + L)
                strip = {pk.grain_index(i, j) for i in layers for j in columns(i, side, width)}
                wall = [pk.grain_index(i, j) for i in layers for j in columns(i, side, band)]
                support = _local_support(system, positive, strip, reactions)
                if support.size == 0:
                    continue
                gradient = np.asarray(W_map[wall][:, support].sum(axis=0)).ravel()
                _append_steepest_mode(A[:, support], support, gradient, reduced, cols, vals)
    return _stack_rows(cols, vals, int(positive.sum()))


def exchange_modes(system: ForceSystem, positive: np.ndarray) -> sp.csr_matrix:
    """(n_modes, n_positive) self-stresses that move horizontal load between two layers' reactions
    on the rigid right wall (none for a piston wall, whose reactions are fixed).

    For layers i < k = i + L, L = 1, 2, 4, ... up to N, and starts i overlapping by half: the
    self-stress supported on the band of layers i..i + 2L that changes most R_i - R_k (the
    projection of that difference onto the band's null space; the band reaches L layers below k
    because the trade needs room to carry its vertical parts down, and bands of i..k alone
    mostly have no such self-stress). Horizontal balance fixes the reactions' sum, so they can
    only trade load. With friction at p2 = 0 that trade is the slowest variable of the local
    moves: the row forces outside the load's triangle all follow it (docs/statistics.md).
    """
    pk = system.packing
    if not system.n_wall:
        return sp.csr_matrix((0, int(positive.sum())))
    A = system.A.tocsc()
    reactions = _reactions_of_grain(system)
    reduced = np.cumsum(positive) - 1
    gaps = [2 ** k for k in range(int(np.log2(pk.N)) + 1)]
    cols, vals = [], []
    for gap in gaps:
        for i in range(0, pk.N + 1 - gap, max(1, gap // 2)):
            top, bottom = system.wall_var(i), system.wall_var(i + gap)
            if not (positive[top] and positive[bottom]):
                continue
            band = set(np.flatnonzero((pk.layer_of >= i) & (pk.layer_of <= i + 2 * gap)).tolist())
            support = _local_support(system, positive, band, reactions)
            gradient = np.where(support == top, 1.0, 0.0) - np.where(support == bottom, 1.0, 0.0)
            _append_steepest_mode(A[:, support], support, gradient, reduced, cols, vals)
    return _stack_rows(cols, vals, int(positive.sum()))


def _append_steepest_mode(sub, support: np.ndarray, gradient: np.ndarray, reduced: np.ndarray,
                          cols: list, vals: list) -> None:
    """Append to (cols, vals) the unit self-stress on `support` (sub = A[:, support]) that changes
    most the observable whose gradient there is `gradient`, in reduced columns; nothing if the
    support has no self-stress that changes it."""
    mode = _project_on_null_space(sub, gradient)
    norm = np.linalg.norm(mode)
    if norm < 1e-9:
        return
    mode /= norm
    keep = np.abs(mode) > 1e-12
    cols.append(reduced[support[keep]])
    vals.append(mode[keep] / np.linalg.norm(mode[keep]))


def _stack_rows(cols: list[np.ndarray], vals: list[np.ndarray], n_columns: int) -> sp.csr_matrix:
    if not cols:
        return sp.csr_matrix((0, n_columns))
    rows = np.concatenate([np.full(len(c), n) for n, c in enumerate(cols)])
    return sp.csr_matrix((np.concatenate(vals), (rows, np.concatenate(cols))), shape=(len(cols), n_columns))


def v_modes(system: ForceSystem, positive: np.ndarray) -> sp.csr_matrix:
    """(n_modes, n_positive) unit self-stresses, one per grain where one exists.

    The support is the two lines down from grain g (and from its right neighbour, where
    a single V cannot close: the piston wall takes no extra force), the rows they start
    and end on, the bottom row and the floor. The mode is the least-squares solution
    with +1 on g's first down-left contact; kept only if it balances every grain.
    """
    pk = system.packing
    A = system.A.tocsc()
    floor = list(range(system.n_contacts + system.n_wall, system.n_vars))
    reduced = np.cumsum(positive) - 1
    cols, vals = [], []
    for g in range(pk.n_grains):
        lead, _ = _line(pk, g, 4)
        if not lead or not positive[lead[0]]:
            continue
        right = int(pk.neighbours[g, 3])
        for apexes in [[g]] + ([[g, right]] if right >= 0 else []):
            support = set(floor) | set(_row(system, pk.N))
            for apex in apexes:
                support.update(_row(system, int(pk.layer_of[apex])))
                for slot in (4, 5):
                    line, end = _line(pk, apex, slot)
                    support.update(line)
                    support.update(_row(system, int(pk.layer_of[end])))
            support.discard(lead[0])
            support = np.array(sorted(v for v in support if positive[v]))
            sub = A[:, support]
            rhs = -A[:, lead[0]].toarray().ravel()
            x = _least_squares(sub, rhs)
            if np.abs(sub @ x - rhs).max() > 1e-10:
                continue
            mode = np.concatenate([[1.0], x])
            keep = np.abs(mode) > 1e-12
            idx = reduced[np.concatenate([[lead[0]], support])][keep]
            cols.append(idx)
            vals.append(mode[keep] / np.linalg.norm(mode[keep]))
            break
    return _stack_rows(cols, vals, int(positive.sum()))


BOUNDARY_FRACTION = 8  # dense modes cost ~n_vars each (docs/performance.md)
# Moves per sweep per direction, by group (wheels, patches, V, strips, dense complement).
ONCE_EACH_RATES = (1.0, 1.0, 1.0, 1.0, 1.0 / BOUNDARY_FRACTION)
# Chords alone, no flow: the wall mode is the slowest and its strips are cheap, so they move 8
# times per sweep; the V modes cost most of a sweep, and half of them keeps the lattice
# directions and the apex mixed (benchmarks/bench_wall_mixing.py).
WALL_RATES = (1.0, 1.0, 0.5, 8.0, 1.0 / BOUNDARY_FRACTION)
# The billiard flow per sweep (`billiard`): (time, persistence of the velocity); NO_FLOW: none.
NO_FLOW = (0.0, 0.0)
# Frictionless default: the flow over the whole frame carries the global mixing (wall and apex
# modes, the lattice directions), so the chords keep only the cheap local moves and the dense
# complement, which with the wheels and patches span the null space (docs/performance.md).
FLOW_RATES = (1.0, 1.0, 0.0, 0.0, 1.0 / BOUNDARY_FRACTION)
WALL_FLOW = (0.1, 0.99)
# The length of each kind's rows in the flow's frame (wheels, patches, V, strips). Any frame of
# self-stresses keeps the flow exact, and a longer row moves its mode faster: the long V and
# strip rows carry the collective modes that limit the chains (docs/performance.md).
UNSCALED_FRAME = (1.0, 1.0, 1.0, 1.0)
FLOW_FRAME_SCALES = (1.0, 1.0, 2.0, 3.0)
# Friction at p2 = 0 (where the flow runs above tan 30 degrees): the patches alone (at N = 20 they
# span the null space, the complement is empty; any frame keeps the flow exact). The V and strip
# rows span the packing, so in the frame they make its Gram matrix dense and a reflection updates
# every force (24e6 entries at N = 20, mu = 1000, against 2.7e5 without); out of it they still
# move by their chords. Side by side the worst grain's 1 / (err^2 CPU s) gains 6.0x at N = 20,
# mu = 1000, 3.6x at N = 10, mu = 1000 and 10x at N = 10, mu = 1 (benchmarks/records/flow_frame_*).
SIDEWAYS_FRAME_SCALES = (1.0, 1.0, 0.0, 0.0)
# Friction at p2 = 0: the wall group (strips and reaction exchanges) twice per sweep; the reaction
# trade is the slow mode there (benchmarks/bench_friction.py).
FRICTION_RATES = (1.0, 1.0, 1.0, 2.0, 1.0 / BOUNDARY_FRACTION)
# Friction under pressure without the flow (a benchmark's option): no exchanges (they cost more
# than they gain), and the carried-over strips 4x per sweep, for the left-wall mode.
FRICTION_PRESSURE_RATES = (1.0, 1.0, 1.0, 4.0, 1.0 / BOUNDARY_FRACTION)
DENSE_LIMIT = 1500   # reduced variables; above it the sparse route is cheaper and fits in memory
ZERO_SHIFT = 1e-10   # of the block inverse iteration for the boundary modes


def boundary_modes(A: sp.csr_matrix, wheels: sp.csr_matrix, basis: sp.csr_matrix | None = None) -> np.ndarray:
    """Orthonormal basis of {v : A v = 0, v orthogonal to every wheel}, as columns.

    `basis` (n, n), invertible: the modes are found as x with A T x = 0 and then taken back,
    v = T x, each of length 1 (a basis then, not orthonormal). Friction needs it: in the cone
    variables A's tangential columns are mu times its normal ones, a spectrum over mu^2 that no
    fixed zero threshold separates; in (n, t) the columns are the unit normal and tangent.
    """
    if basis is not None:
        modes = basis @ boundary_modes((A @ basis).tocsr(), (wheels @ basis).tocsr())
        norms = np.linalg.norm(modes, axis=0)
        return modes / np.where(norms > 0, norms, 1.0)
    return _boundary_modes(A, wheels)


def _boundary_modes(A: sp.csr_matrix, wheels: sp.csr_matrix) -> np.ndarray:
    """`boundary_modes` in the variables as they are.

    Small systems: dense SVDs. Large ones: these are the zero modes of the sparse
    positive semi-definite M = A^T A + Wh^T Wh, found by block inverse iteration with one
    sparse LU; the gap above zero is ~1e-3 at N = 40, so they come out at machine precision.
    """
    n = A.shape[1]
    if n <= DENSE_LIMIT:
        null = scipy.linalg.null_space(A.toarray())
        if wheels.shape[0] == 0:
            return null
        return null @ scipy.linalg.null_space((null.T @ wheels.T.toarray()).T)
    M = (A.T @ A + wheels.T @ wheels).tocsc()
    # the cluster's size if A has full row rank and the wheels are independent: start there
    expected = n - np.unique(A.nonzero()[0]).size - wheels.shape[0]
    k = min(n - 2, max(16, expected + 16))
    # Block inverse iteration: (M + sigma I)^-1 multiplies the zero modes by 1/sigma and the
    # rest by at most 1/gap (gap ~1e-3 at N = 40), so a few steps isolate the cluster to machine
    # precision; Rayleigh-Ritz then separates it from the margin. A fixed start keeps the basis
    # bit-identical between runs.
    # M + sigma I is symmetric positive definite: a symmetric ordering without pivoting (a Cholesky
    # in effect) has less fill than the default, 0.95 GB against 1.06 GB of peak at N = 80
    factor = spla.splu((M + ZERO_SHIFT * sp.identity(n)).tocsc(), permc_spec="MMD_AT_PLUS_A",
                        diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    while True:
        block = np.random.default_rng(0).standard_normal((n, k))
        for _ in range(4):
            block, _r = np.linalg.qr(factor.solve(block))
        values, rotation = np.linalg.eigh(block.T @ (M @ block))
        zero = np.abs(values) < 1e-9
        if zero.sum() <= k - 8 or k == n - 2:  # a margin of non-zero ones: the cluster is complete
            break
        k = min(n - 2, 2 * k)
    del factor
    modes = block @ rotation[:, zero]
    if modes.shape[1] and (abs(A @ modes).max() >= 1e-11 or (wheels.shape[0] and abs(wheels @ modes).max() >= 1e-11)):
        raise SamplerInvariantError("boundary modes are not self-stresses orthogonal to the wheels")
    return modes


@dataclass
class DirectionSet:
    """Move directions in the reduced variables (forces that can be positive)."""

    indptr: np.ndarray
    indices: np.ndarray
    values: np.ndarray
    n_wheels: int
    n_patch: int
    n_v: int
    n_boundary: int
    n_strip: int = 0
    rates: tuple[float, ...] = ONCE_EACH_RATES  # moves per direction per sweep, by group (as `sizes`)
    flow: tuple[float, float] = NO_FLOW  # billiard flow per sweep over the frame (`frame_rows`): time, persistence
    frame_scales: tuple[float, ...] = UNSCALED_FRAME  # each frame group's row length in the flow

    @property
    def frame_rows(self) -> int:
        """The billiard's frame: every group but the dense complement (local reflections)."""
        return self.n_wheels + self.n_patch + self.n_v + self.n_strip

    def frame_row_scale(self) -> np.ndarray:
        """(frame_rows,) the length of each frame row in the flow, by group (`frame_scales`);
        the frame is the first `frame_rows` directions."""
        return np.repeat(np.asarray(self.frame_scales, float), self.sizes[:4])[:self.frame_rows]

    @property
    def sizes(self) -> list[int]:
        """Directions per group, in the order they are stored and swept."""
        return [self.n_wheels, self.n_patch, self.n_v, self.n_strip, self.n_boundary]

    @property
    def n_directions(self) -> int:
        return sum(self.sizes)

    def groups(self) -> tuple[np.ndarray, np.ndarray]:
        """Group bounds and moves per sweep: size times rate, rounded up (at least one move in a
        non-empty group); the dense complement moves at its full rate where no V modes do the
        global mixing."""
        rates = list(self.rates)
        if not self.n_v:
            rates[4] = 1.0
        moves = [int(np.ceil(size * rate)) for size, rate in zip(self.sizes, rates)]
        return np.cumsum([0] + self.sizes).astype(np.int64), np.array(moves, np.int64)


def _check_self_stresses(A: sp.csr_matrix, named_modes) -> None:
    """SamplerInvariantError unless every mode of each (name, modes, tolerance) has A v = 0, to
    `tolerance` relative to the size of the terms that cancel, max |A| |v| (A's entries grow
    with mu, so an absolute bound would fail a sound mode at large friction)."""
    for name, modes, tol in named_modes:
        if modes.shape[0]:
            residual = abs(A @ modes.T).max()
            size = (abs(A) @ abs(modes.T)).max()
            if not residual <= tol * size:
                raise SamplerInvariantError(f"a {name} is not a self-stress: residual {residual:.3g} "
                                            f"against terms of size {size:.3g}")


def direction_set(hull: Hull, with_v_modes: bool = True, with_local_modes: bool = True,
                  with_strip_modes: bool = True, rates: tuple[float, ...] = FLOW_RATES,
                  flow: tuple[float, float] = WALL_FLOW,
                  frame_scales: tuple[float, ...] = FLOW_FRAME_SCALES) -> DirectionSet:
    """Wheels, patch modes, V modes, wall strip modes and the dense complement; without patch
    modes the complement is the whole dense boundary basis (the `hitandrun-local` variant)."""
    system = hull.system
    pos = np.flatnonzero(hull.positive)
    A_sparse = system.A[:, pos].tocsr()
    wheels = wheel_vectors(system)
    keep = np.asarray(abs(wheels[:, ~hull.positive]).sum(axis=1)).ravel() == 0
    wheels = wheels[keep][:, pos]
    patches = patch_modes(system, hull.positive) if with_local_modes else sp.csr_matrix((0, len(pos)))
    v = v_modes(system, hull.positive) if with_v_modes else sp.csr_matrix((0, len(pos)))
    strips = strip_modes(system, hull.positive) if with_strip_modes else sp.csr_matrix((0, len(pos)))
    _check_self_stresses(A_sparse, (("wheel", wheels, 1e-12), ("patch mode", patches, 1e-9), ("V mode", v, 1e-9),
                                    ("strip mode", strips, 1e-9)))
    boundary = boundary_modes(A_sparse, wheels)
    boundary[np.abs(boundary) < 1e-13] = 0.0
    n_boundary = boundary.shape[1]
    boundary = sp.csr_matrix(boundary.T)  # the dense copy goes before the set is stacked
    all_dirs = sp.vstack([wheels, patches, v, strips, boundary]).tocsr()
    all_dirs.sort_indices()
    return DirectionSet(all_dirs.indptr.astype(np.int64), all_dirs.indices.astype(np.int64),
                        all_dirs.data.astype(np.float64), int(wheels.shape[0]), int(patches.shape[0]),
                        int(v.shape[0]), int(n_boundary), int(strips.shape[0]), tuple(rates), tuple(flow),
                        tuple(frame_scales))


FRICTION_PATCH_RADIUS = 1  # a grain and its six neighbours: 12 contacts, 24 variables, 6 self-stresses in the bulk


def frictional_direction_set(hull: Hull, with_global_modes: bool = True, radius: int = FRICTION_PATCH_RADIUS,
                             rates: tuple[float, ...] | None = None,
                             with_exchange_modes: bool | None = None,
                             flow: tuple[float, float] | None = None,
                             sideways_flow_layers: int = SIDEWAYS_FLOW_LAYERS) -> DirectionSet:
    """Directions for the frictional system: around every grain, an orthonormal basis of the
    self-stresses supported on the contacts within `radius` of it (normal and tangential
    parts together, torque balanced), stored as the patch group; the frictionless V and wall
    strip modes with t = 0 (`_embedded`), unless `with_global_modes` is False; the frictional
    reaction exchanges (`exchange_modes`, with the strips in the wall group), by default only
    without top pressure, where they pay; and the dense complement of the patch modes' span in
    the null space, so that the set spans it and the sampler is exact.

    At p2 = 0 the default is the exchanges and FRICTION_RATES, with the billiard flow (WALL_FLOW)
    over the patches alone (SIDEWAYS_FRAME_SCALES) from mu = tan 30 degrees (`frictional_flow`)
    and none below; under pressure it is the frictionless one: that flow over
    the patches, V and strip modes, with FLOW_RATES' chords. `rates` and `flow` override the
    defaults; `sideways_flow_layers` is the flow's layer limit where the contacts slide."""
    system = hull.system
    if with_exchange_modes is None:
        with_exchange_modes = system.loads.p2 == 0
    if flow is None:
        flow = frictional_flow(system.loads.p2, system.mu, system.packing.N, sideways_flow_layers)
    if rates is None:
        rates = FRICTION_RATES if with_exchange_modes else (FLOW_RATES if flow[0] > 0 else FRICTION_PRESSURE_RATES)
    pos = np.flatnonzero(hull.positive)
    A_sparse = system.A[:, pos].tocsr()
    local = patch_modes(system, hull.positive, radius, centres=range(system.packing.n_grains))
    v = strips = sp.csr_matrix((0, len(pos)))
    if with_global_modes:
        frictionless = analyse(system.frictionless)
        v = _embedded(v_modes(system.frictionless, frictionless.positive), frictionless, hull)
        strips = _embedded(strip_modes(system.frictionless, frictionless.positive), frictionless, hull)
    if with_exchange_modes:
        strips = sp.vstack([strips, exchange_modes(system, hull.positive)]).tocsr()
    _check_self_stresses(A_sparse, (("frictional patch mode", local, 1e-9), ("V mode", v, 1e-9),
                                    ("wall mode", strips, 1e-9)))
    boundary = boundary_modes(A_sparse, local, _normal_tangential_basis(system, pos))
    boundary[np.abs(boundary) < 1e-13] = 0.0
    n_boundary = boundary.shape[1]
    all_dirs = sp.vstack([local, v, strips, sp.csr_matrix(boundary.T)]).tocsr()
    all_dirs.sort_indices()
    return DirectionSet(all_dirs.indptr.astype(np.int64), all_dirs.indices.astype(np.int64),
                        all_dirs.data.astype(np.float64), 0, int(local.shape[0]), int(v.shape[0]), int(n_boundary),
                        int(strips.shape[0]), tuple(rates), tuple(flow), _frictional_frame(system.loads.p2, flow))


def _frictional_frame(p2: float, flow: tuple[float, float]) -> tuple[float, ...]:
    """The frame's row lengths by kind: FLOW_FRAME_SCALES under pressure, SIDEWAYS_FRAME_SCALES at
    p2 = 0, UNSCALED_FRAME where there is no flow."""
    if flow[0] <= 0:
        return UNSCALED_FRAME
    return FLOW_FRAME_SCALES if p2 > 0 else SIDEWAYS_FRAME_SCALES


def frictional_flow(p2: float, mu: float, N: int, layers: int = SIDEWAYS_FLOW_LAYERS) -> tuple[float, float]:
    """The frictional set's default billiard flow: the frictionless one (WALL_FLOW) under pressure,
    where it carries the wall mode as without friction (2.2x and 6.2x the worst grain's ESS per CPU
    second at N = 20, mu = 0.3 and 1: benchmarks/records/friction_moves_N20.json), and at p2 = 0
    from mu = tan 30 degrees, where the top row's load split decays along the row as a whole and
    no chord moves it (docs/statistics.md): at every N without sliding, and up to
    `layers` (`cost.SIDEWAYS_FLOW_LAYERS` by default) where the contacts slide; none at p2 = 0 below tan 30 degrees,
    where the slow mode is the reaction trade, which the exchanges move. The rule is
    `cost.frictional_flows`, which the cost model reads too."""
    return WALL_FLOW if frictional_flows(p2, mu, N, layers) else NO_FLOW


def _normal_tangential_basis(system, pos: np.ndarray) -> sp.csr_matrix:
    """(len(pos), len(pos)) T taking (n, t) to the cone variables (a, c) of every contact whose
    two variables are both in `pos`: a = (n + t / mu) / 2, c = (n - t / mu) / 2; the identity on
    the rest (reactions, and any contact with one edge forced to zero)."""
    reduced = np.full(system.n_vars, -1)
    reduced[pos] = np.arange(len(pos))
    pairs = reduced[system.contact_variables(np.arange(system.n_contacts))]  # (n_contacts, 2)
    pairs = pairs[(pairs >= 0).all(axis=1)]
    a, c = pairs[:, 0], pairs[:, 1]
    half, slope = np.full(len(a), 0.5), np.full(len(a), 0.5 / system.mu)
    rest = np.setdiff1d(np.arange(len(pos)), pairs.ravel())
    # columns: a's index holds n, c's holds t
    rows = np.concatenate([a, c, a, c, rest])
    cols = np.concatenate([a, a, c, c, rest])
    vals = np.concatenate([half, half, slope, -slope, np.ones(len(rest))])
    return sp.csr_matrix((vals, (rows, cols)), shape=(len(pos), len(pos)))


def _embedded(modes: sp.csr_matrix, frictionless: Hull, hull: Hull) -> sp.csr_matrix:
    """Frictionless self-stresses (rows over `frictionless`'s positive variables) as frictional
    ones with t = 0: a = c = n/2 on every contact, the reactions unchanged. They balance every
    grain's forces, and its torque trivially; they carry the V and wall strip modes' global
    mixing over to friction."""
    system = hull.system
    embedded = (modes @ system.embedding[:, frictionless.positive].T).tocsr()
    embedded.eliminate_zeros()
    if embedded.nnz and not hull.positive[embedded.indices].all():
        raise SamplerInvariantError("an embedded frictionless mode leaves the frictional polytope's support")
    reduced = np.cumsum(hull.positive) - 1
    out = sp.csr_matrix((embedded.data, reduced[embedded.indices], embedded.indptr),
                        shape=(modes.shape[0], int(hull.positive.sum())))
    norms = np.sqrt(np.asarray(out.multiply(out).sum(axis=1)).ravel())
    return sp.diags(1.0 / np.where(norms > 0, norms, 1.0)) @ out
