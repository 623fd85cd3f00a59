"""The billiard flow of the hit-and-run sampler: long straight runs through the polytope.

A chord move along one self-stress is cut by the contact of its support nearest zero, so a
collective mode (the load along a wall, say) moves by a short step each time and diffuses.
The flow instead moves all forces at once and reflects off every contact that reaches zero.

It runs in the coefficients c of the frame of self-stresses D (rows: the wheels, patch modes,
V modes and wall strip modes of the direction set), f = f0 + D^T c, with a velocity u in c:
- between contacts, c moves straight, so f moves with velocity w = D^T u;
- when contact k reaches f_k = 0, u reflects off that facet, whose normal in c is the column
  D[:, k]: u -> u - 2 (D[:, k] . u / |D[:, k]|^2) D[:, k]. Then w_k -> -w_k, and only the
  forces of the frame rows that hold contact k change velocity, so a reflection is local.

The frame is overcomplete (more rows than the null space has dimensions); c then moves
freely along the kernel of D^T, which no constraint and no reflection sees, and what f
sees is a billiard on a bounded polytope, the linear image of the force polytope.

Any frame of self-stresses will do, so the rows need not have length 1: a row's length sets how
fast its mode moves for the same |u|. The V rows are doubled and the strip rows tripled
(`directions.FLOW_FRAME_SCALES`), which speeds the collective modes that limit the chains; with
friction at p2 = 0 the frame is the patches alone (`directions.SIDEWAYS_FRAME_SCALES`), whose
Gram matrix stays sparse, where the V and strip rows would make it dense.

What a reflection costs: u changes along the column D[:, k], so w = D^T u changes along the
column k of the Gram matrix G = D^T D (`gram`), each variable of the rows through k once
(`_gram_flow`). Every other force keeps its velocity, so it is left where it was, at its own
time, and moved only when its velocity next changes or the run ends; each force's hitting time
is kept, with block minima, so the next contact is found without a pass over every force.
A reflection then costs G's column, ~N^1.4 variables, where the pass over every force and
D^T of the change (`_flow`, which a chain runs where G would take more than
cost.GRAM_LIMIT_MB) cost ~N^2: 4.2x less at N = 80 under pressure, the same reflections, the
forces equal up to rounding (benchmarks/records/flow_kernel.json).

Why it is exact: the flow for a fixed time keeps the volume of (c, u) and |u|, so it keeps the
product of the uniform measure on the polytope and the standard normal in u. The velocity is
refreshed partially before each run, u -> rho u + sqrt(1 - rho^2) xi (xi standard normal),
which keeps that normal; the chord moves keep the uniform measure whatever u is. So the
chain's stationary force distribution is still the uniform one. A persistent velocity (rho
close to 1) keeps each collective mode moving the same way over many sweeps: its
displacement then grows in proportion to the time, not to its square root, which is the
gain (docs/performance.md, "Billiard flow").
"""
from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
import scipy.sparse as sp

from ..cost import slides, sliding_reflection_rate

# Reflections per contact per unit flow time under pressure with the default frame, the same at
# every N (its forces are ~p). At p2 = 0 the forces of the load's cone are ~F/N, so the same flow
# reflects about N times as often: REFLECTIONS_PER_CONTACT_PER_LAYER x N (measured 0.39-0.43 N at
# N = 10 and 20, both walls). Each reflection searches and moves every variable and updates the
# rows that hold the contact: about SCAN_COST of a chord move's update per variable in all.
# Together they give the flow's share of a sweep's work, in chord updates.
REFLECTIONS_PER_CONTACT = 0.45
REFLECTIONS_PER_CONTACT_PER_LAYER = 0.43   # at p2 = 0
# With friction at p2 = 0 above tan 30 degrees the load row 0 carries sideways decays along it,
# and where its contacts slide the flow reflects off its small forces ever more often
# (`cost.sliding_reflection_rate`, which the cost model's budget shares).
# Without sliding (`cost.slides`) no contact sits at its cone's edge: flat in N from N = 4 to 16,
# 1.8-2.2 at mu = 3 and 1.0-1.4 from mu = 10 (benchmarks/records/sideways_reflections.json); the
# estimate is about the largest.
NO_SLIDING_REFLECTIONS = 2.0
SCAN_COST = 0.3
# With the frame's Gram matrix (`gram`) a reflection instead updates each force of G's column at
# the contact, once: GRAM_ENTRY_COST per non-zero puts the two kernels' work per reflection in the
# ratio of their measured times (0.53 at N = 80 and 0.72 at N = 40 under pressure;
# benchmarks/bench_flow.py).
GRAM_ENTRY_COST = 0.6
SCAN_BLOCK = 256  # contacts per block of the search for the next contact to reach zero


class Frame(NamedTuple):
    """The frame D (n_rows, n_vars) twice: by rows for w = D^T u, by columns for a facet's normal."""

    row_ptr: np.ndarray     # (n_rows + 1,) int64
    row_var: np.ndarray     # (nnz,) int64, reduced variable of each non-zero
    row_value: np.ndarray   # (nnz,) float64
    col_ptr: np.ndarray     # (n_vars + 1,) int64
    col_row: np.ndarray     # (nnz,) int64, frame row of each non-zero
    col_value: np.ndarray   # (nnz,) float64


def frame(indptr: np.ndarray, indices: np.ndarray, values: np.ndarray, n_rows: int, n_vars: int,
          row_scale: np.ndarray | None = None) -> Frame:
    """The first n_rows directions of a CSR direction set over n_vars reduced variables, each
    times its row_scale (n_rows,) if given."""
    rows = sp.csr_matrix((values, indices, indptr), shape=(len(indptr) - 1, n_vars))[:n_rows].tocsr()
    if row_scale is not None:
        rows = (sp.diags(np.asarray(row_scale, float)) @ rows).tocsr()
        rows.eliminate_zeros()  # a row of length 0 is left out of the flow
    rows.sort_indices()
    cols = rows.tocsc()
    cols.sort_indices()
    return Frame(rows.indptr.astype(np.int64), rows.indices.astype(np.int64), rows.data.astype(np.float64),
                 cols.indptr.astype(np.int64), cols.indices.astype(np.int64), cols.data.astype(np.float64))


def chord_widths(row_ptr: np.ndarray, row_var: np.ndarray, row_value: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(n_rows,) the length of the chord through the state f (n_vars,) along each row of a CSR
    direction set (row_ptr (n_rows + 1,), row_var and row_value (nnz,))."""
    rows = np.repeat(np.arange(row_ptr.shape[0] - 1), np.diff(row_ptr))
    with np.errstate(divide="ignore"):
        t = -np.maximum(f[row_var], 0.0) / row_value
    lo = np.full(row_ptr.shape[0] - 1, -np.inf)
    hi = np.full_like(lo, np.inf)
    np.maximum.at(lo, rows[row_value > 0], t[row_value > 0])
    np.minimum.at(hi, rows[row_value < 0], t[row_value < 0])
    return hi - lo


def width_scale(chords: np.ndarray, width: float) -> np.ndarray:
    """(n_rows,) min(1, chord / width)^2 per frame row, from each row's chord (`chord_widths`).

    A row of length s reflects about s / chord times per unit time. Where the polytope is a thin
    slab (a top pressure p2 << p1: the forces it alone carries span ~p2), rows of length one
    would reflect ~1/p2 times per sweep. Scaled so, a row reflects at most ~1/width times per
    unit time, and ever less the thinner it is (chord / width^2), whatever the loads. Any frame
    keeps the flow exact, so this changes its speed along thin modes only, never the measure."""
    return np.minimum(1.0, chords / width) ** 2


def reflection_rate(p2: float, N: int, mu: float = 0.0) -> float:
    """Reflections per contact per unit flow time expected for a packing of N layers: constant
    under pressure, growing as N at p2 = 0 without friction, and with friction (where it flows
    there, above tan 30 degrees) faster than e^(N/2) while the tail's contacts slide
    (`cost.sliding_reflection_rate`), constant without sliding (the comments at
    REFLECTIONS_PER_CONTACT and NO_SLIDING_REFLECTIONS)."""
    if p2 > 0:
        return REFLECTIONS_PER_CONTACT
    if not mu:
        return REFLECTIONS_PER_CONTACT_PER_LAYER * N
    return sliding_reflection_rate(N, mu) if slides(mu) else NO_SLIDING_REFLECTIONS


def flow_work(fr: Frame, flow_time: float, rate: float = REFLECTIONS_PER_CONTACT, gram: Gram | None = None) -> int:
    """The flow's expected work per sweep, in chord updates: the refresh's D^T u, and the
    reflections at `rate` per contact per unit time (`reflection_rate`), each a pass over
    every variable, or with the `gram` one over a column of it."""
    n_vars = fr.col_ptr.shape[0] - 1
    reflections = rate * n_vars * flow_time
    per_reflection = SCAN_COST * n_vars if gram is None else GRAM_ENTRY_COST * gram.col_row.shape[0] / n_vars
    return int(fr.row_var.shape[0] + reflections * per_reflection)


@numba.njit(cache=True)
def _refresh(fr, u, w, persistence):
    """u (n_rows,) -> persistence u + sqrt(1 - persistence^2) xi, then w (n_vars,) = D^T u."""
    keep = np.sqrt(1.0 - persistence * persistence)
    for i in range(u.shape[0]):
        u[i] = persistence * u[i] + keep * np.random.standard_normal()
    w[:] = 0.0
    for i in range(u.shape[0]):
        ui = u[i]
        for p in range(fr.row_ptr[i], fr.row_ptr[i + 1]):
            w[fr.row_var[p]] += fr.row_value[p] * ui


@numba.njit(cache=True, nogil=True)
def _flow(f, fr, u, w, time, stop):
    """Move f (n_vars,) for `time` with velocity w = D^T u, reflecting u (n_rows,) and w off every
    contact that reaches zero. Returns the number of reflections, early (the state then off the
    chain) once stop[0] is set."""
    n_vars = f.shape[0]
    reflections = 0
    while not stop[0]:
        t_hit = np.inf
        k_hit = -1
        # Contact k can come first only if f_k + w_k bound < 0, with bound a hair above t_hit so
        # that rounding never drops one. Over a block that test has no branch to mispredict (the
        # sign of w_k is random); only a block that holds such a contact is searched, by the same
        # division as always, in the same order, so the hit is the same contact to the bit.
        bound = np.inf
        for start in range(0, n_vars, SCAN_BLOCK):
            end = min(start + SCAN_BLOCK, n_vars)
            candidate = False
            for k in range(start, end):
                candidate |= f[k] + w[k] * bound < 0.0
            if not candidate:
                continue
            for k in range(start, end):
                if w[k] < 0.0:
                    t = -max(f[k], 0.0) / w[k]
                    if t < t_hit:
                        t_hit = t
                        k_hit = k
                        bound = t_hit * (1.0 + 1e-12)
        if t_hit >= time:
            for k in range(n_vars):
                f[k] += time * w[k]
            return reflections
        for k in range(n_vars):
            f[k] += t_hit * w[k]
        f[k_hit] = 0.0
        time -= t_hit
        reflections += 1
        along = 0.0
        norm2 = 0.0
        for p in range(fr.col_ptr[k_hit], fr.col_ptr[k_hit + 1]):
            along += fr.col_value[p] * u[fr.col_row[p]]
            norm2 += fr.col_value[p] * fr.col_value[p]
        scale = 2.0 * along / norm2
        for p in range(fr.col_ptr[k_hit], fr.col_ptr[k_hit + 1]):
            i = fr.col_row[p]
            du = scale * fr.col_value[p]
            u[i] -= du
            for q in range(fr.row_ptr[i], fr.row_ptr[i + 1]):
                w[fr.row_var[q]] -= du * fr.row_value[q]
    return reflections


class Gram(NamedTuple):
    """G = D^T D (n_vars, n_vars) of a frame D, by columns. A reflection off contact k changes u by
    a multiple of D[:, k], so w = D^T u by the same multiple of G[:, k]: one pass over the
    variables of the rows through k, each once, where D^T of the change visits each as often as
    its rows cross them."""

    col_ptr: np.ndarray   # (n_vars + 1,) int64
    col_row: np.ndarray   # (nnz,) int32, the variable of each non-zero
    col_value: np.ndarray  # (nnz,) float64
    diagonal: np.ndarray  # (n_vars,) float64, |D[:, k]|^2


@numba.njit(cache=True)
def _gram_pattern(fr):
    """(n_vars + 1,) int64 column pointers of D^T D: column k holds every variable of every frame row
    through k."""
    n_vars = fr.col_ptr.shape[0] - 1
    mark = np.full(n_vars, -1, np.int64)
    ptr = np.zeros(n_vars + 1, np.int64)
    for k in range(n_vars):
        count = 0
        for p in range(fr.col_ptr[k], fr.col_ptr[k + 1]):
            i = fr.col_row[p]
            for q in range(fr.row_ptr[i], fr.row_ptr[i + 1]):
                v = fr.row_var[q]
                if mark[v] != k:
                    mark[v] = k
                    count += 1
        ptr[k + 1] = ptr[k] + count
    return ptr


@numba.njit(cache=True)
def _gram_fill(fr, ptr):
    """The rows (nnz,) int32, values (nnz,) and diagonal (n_vars,) of D^T D by columns, on the
    column pointers `ptr` of `_gram_pattern`."""
    n_vars = fr.col_ptr.shape[0] - 1
    rows = np.empty(ptr[-1], np.int32)
    values = np.empty(ptr[-1], np.float64)
    diagonal = np.zeros(n_vars)
    slot = np.full(n_vars, -1, np.int64)
    for k in range(n_vars):
        end = ptr[k]
        for p in range(fr.col_ptr[k], fr.col_ptr[k + 1]):
            i = fr.col_row[p]
            a = fr.col_value[p]
            diagonal[k] += a * a
            for q in range(fr.row_ptr[i], fr.row_ptr[i + 1]):
                v = fr.row_var[q]
                if slot[v] < ptr[k]:
                    slot[v] = end
                    rows[end] = v
                    values[end] = 0.0
                    end += 1
                values[slot[v]] += a * fr.row_value[q]
        # in order of the variables, so a reflection walks the forces forwards
        order = np.argsort(rows[ptr[k]:end])
        rows[ptr[k]:end] = rows[ptr[k]:end][order]
        values[ptr[k]:end] = values[ptr[k]:end][order]
    return rows, values, diagonal


def gram(fr: Frame, max_entries: float = np.inf) -> Gram | None:
    """D^T D of the frame `fr`, by columns (`Gram`); None if it has more than `max_entries`
    non-zeros (counted first, in a pass that allocates nothing of that size)."""
    ptr = _gram_pattern(fr)
    if ptr[-1] > max_entries:
        return None
    rows, values, diagonal = _gram_fill(fr, ptr)
    return Gram(ptr, rows, values, diagonal)


HIT_BLOCK = 64  # contacts per block of the hitting times' block minima


@numba.njit(cache=True, error_model="numpy")
def _hit_time(now, f, w):
    """When a force f moving at w from time `now` reaches zero (inf if it does not). Without a
    branch: the sign of w is a coin flip, which a branch would mispredict half the time."""
    t = now - max(f, 0.0) / w
    return t if w < 0.0 else np.inf


# Columns of the Gram flow's per-force state: a reflection reads and writes all four of a force
# at once, so they sit side by side in one row (one cache line), not in four arrays
_F, _W, _SINCE, _HIT = 0, 1, 2, 3


@numba.njit(cache=True)
def _block_minimum(state, b):
    """The earliest hitting time of block b of `state` (n_vars, 4)."""
    start = b * HIT_BLOCK
    end = min(start + HIT_BLOCK, state.shape[0])
    low = np.inf
    for k in range(start, end):
        if state[k, _HIT] < low:
            low = state[k, _HIT]
    return low


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _gram_flow(f, fr, gram, u, w, time, stop):
    """`_flow` over the frame fr (`Frame`) and its Gram matrix (`Gram`): f (n_vars,) moves for
    `time` with velocity w (n_vars,) = D^T u, u (n_rows,). Inside, force k is its force at its own
    time, with its velocity and hitting time (a row of `state`); a reflection brings only the
    forces of its column of G, whose velocity it changes, to its time. Hitting times have block
    minima, so a reflection costs the column's length, not a pass over every force. Returns the
    number of reflections, early (the state then off the chain) once stop[0] is set."""
    n_vars = f.shape[0]
    n_blocks = (n_vars + HIT_BLOCK - 1) // HIT_BLOCK
    state = np.empty((n_vars, 4))
    for k in range(n_vars):
        state[k, _F] = f[k]
        state[k, _W] = w[k]
        state[k, _SINCE] = 0.0
        state[k, _HIT] = _hit_time(0.0, f[k], w[k])
    block_low = np.empty(n_blocks)
    for b in range(n_blocks):
        block_low[b] = _block_minimum(state, b)
    stale = np.zeros(n_blocks, np.uint8)
    stale_blocks = np.empty(n_blocks, np.int64)
    now = 0.0
    reflections = 0
    while not stop[0]:
        b_hit = 0
        for b in range(1, n_blocks):
            if block_low[b] < block_low[b_hit]:
                b_hit = b
        t_hit = block_low[b_hit]
        if t_hit >= time:
            now = time
            break
        k_hit = b_hit * HIT_BLOCK
        end = min(k_hit + HIT_BLOCK, n_vars)
        while k_hit < end and state[k_hit, _HIT] != t_hit:
            k_hit += 1
        if k_hit == end:
            raise RuntimeError("a block's minimum hitting time is none of its own")
        now = t_hit
        reflections += 1
        scale = 2.0 * state[k_hit, _W] / gram.diagonal[k_hit]
        for p in range(fr.col_ptr[k_hit], fr.col_ptr[k_hit + 1]):
            u[fr.col_row[p]] -= scale * fr.col_value[p]
        n_stale = 0
        for p in range(gram.col_ptr[k_hit], gram.col_ptr[k_hit + 1]):
            q = gram.col_row[p]
            force = state[q, _F] + state[q, _W] * (now - state[q, _SINCE])
            velocity = state[q, _W] - scale * gram.col_value[p]
            if q == k_hit:
                force = 0.0
            before = state[q, _HIT]
            hit = _hit_time(now, force, velocity)
            state[q, _F] = force
            state[q, _W] = velocity
            state[q, _SINCE] = now
            state[q, _HIT] = hit
            b = q // HIT_BLOCK
            if hit < block_low[b]:
                block_low[b] = hit
            elif before == block_low[b] and hit > before and not stale[b]:
                stale[b] = 1
                stale_blocks[n_stale] = b
                n_stale += 1
        for s in range(n_stale):
            b = stale_blocks[s]
            stale[b] = 0
            block_low[b] = _block_minimum(state, b)
    for k in range(n_vars):
        f[k] = state[k, _F] + state[k, _W] * (now - state[k, _SINCE])
        w[k] = state[k, _W]
    return reflections
