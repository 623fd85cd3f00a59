"""`metropolis`: the paper's section 4 algorithm, in q-coordinates, rigid right wall.

A move picks a movable grain at random and draws its q uniformly on [0, 1]. The loads
W in the downward cone below it and the lateral forces of every affected row are
recomputed; the move is rejected if any lateral force (wall reactions included) is
negative, and otherwise accepted with probability min(1, prod W'/prod W) over the
movable grains (the Jacobian of the uniform measure in q, docs/model.md).

Movable grains: q not fixed by geometry (even-row ends, layer N) and W > 0. With
p2 = 0, grains outside the loaded triangle carry nothing, have no q, and never move.
With p2 = 0 and F/p1 <= sqrt3/2 no lateral force can turn negative (docs/model.md,
"q-model regime"), so the kernel skips the lateral checks there and verifies the bound
at every refresh.
"""
from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from ..case import Case
from ..geometry import SQRT3
from ..qcoords import TWO_OVER_SQRT3, QMap, forward_pass
from .base import BALANCE_TOLERANCE, SamplerError, SamplerInvariantError, accumulate_frozen

REFRESH_TOLERANCE = 1e-9


class _State(NamedTuple):
    """The chain's state, updated in place."""

    q: np.ndarray        # (n_grains,) fraction of W sent down-left
    W: np.ndarray        # (n_grains,) vertical load passed down
    lateral: np.ndarray  # (n_grains + N + 1,) row laterals, qcoords layout
    counts: np.ndarray   # (4,) int64, see _run_sweeps


class _Tables(NamedTuple):
    """The packing and loads, read only."""

    top_load: np.ndarray     # (P,) W_ext of the top row
    p1: float
    row_start: np.ndarray    # (N + 2,) int64
    upper_left: np.ndarray   # (n_grains,) int64 grain behind F1, or -1
    upper_right: np.ndarray  # (n_grains,) int64 grain behind F2, or -1
    layer_of: np.ndarray     # (n_grains,) int64
    column_of: np.ndarray    # (n_grains,) int64
    is_movable: np.ndarray   # (n_grains,) bool
    movable: np.ndarray      # (n_movable,) int64 grain indices
    check_laterals: bool
    step: np.ndarray         # (n_grains,) half-width of the q proposal; >= 1: uniform on [0, 1]


class _Scratch(NamedTuple):
    """Work arrays, contents meaningless between calls (W_new mirrors W between moves)."""

    W_check: np.ndarray        # (n_grains,)
    lateral_check: np.ndarray  # like lateral
    W_new: np.ndarray          # (n_grains,)
    row_lo: np.ndarray         # (N + 1,) int64, first column of the cone in each row
    row_hi: np.ndarray         # (N + 1,) int64, last column
    row_shift: np.ndarray      # (N + 1,) lateral shift right of the cone


@numba.njit(cache=True)
def _propose(q, step, u):
    """The paper's proposal, q' uniform on [0, 1], where the step is >= 1; otherwise a
    symmetric random walk q' = q + step (2u - 1), reflected into [0, 1]. Both are symmetric,
    so the acceptance min(1, prod W'/prod W) is the same."""
    if step >= 1.0:
        return u
    x = q + step * (2.0 * u - 1.0)
    if x < 0.0:
        x = -x
    elif x > 1.0:
        x = 2.0 - x
    return x


@numba.njit(cache=True)
def _restore(row_start, row_lo, row_hi, i, last, W, W_new):
    """Undo a rejected move's trial loads in rows i+1..last (W_new mirrors W between moves)."""
    for r in range(i + 1, last + 1):
        start = row_start[r]
        for c in range(row_lo[r], row_hi[r] + 1):
            W_new[start + c] = W[start + c]


@numba.njit(cache=True)
def _metropolis_move(g, q_new, state, tables, scratch):
    """Try q[g] -> q_new. Returns 0 accepted, 1 lateral rejection, 2 Metropolis rejection.

    W_new equals W outside a move, so trial loads need no test of which row they are in.
    The Jacobian ratio prod W'/prod W is taken as two products, divided once per row (or per
    16 grains, before a product of small loads can underflow).
    With check_laterals False (p2 = 0 and F/p1 <= sqrt3/2, where no lateral can turn
    negative) the laterals are neither checked nor kept; the caller recomputes them.
    """
    q, W, lateral = state.q, state.W, state.lateral
    is_movable, row_start = tables.is_movable, tables.row_start
    upper_left, upper_right = tables.upper_left, tables.upper_right
    layer_of, column_of, check_laterals = tables.layer_of, tables.column_of, tables.check_laterals
    W_new, row_lo, row_hi, row_shift = scratch.W_new, scratch.row_lo, scratch.row_hi, scratch.row_shift
    n_layers = row_start.shape[0] - 1
    i = layer_of[g]
    k = column_of[g]
    start = row_start[i]
    n = row_start[i + 1] - start
    lat = start + i
    q_old = q[g]
    shift = TWO_OVER_SQRT3 * (q_new - q_old) * W[g]
    if check_laterals and shift < 0.0:  # a row shifted up cannot turn negative
        for s in range(k + 1, n + 1):
            if lateral[lat + s] + shift < 0.0:
                return 1
    q[g] = q_new
    row_lo[i] = k
    row_hi[i] = k
    row_shift[i] = shift
    log_ratio = 0.0
    ratio = 1.0
    lo = k
    hi = k
    for r in range(i + 1, n_layers):
        # rows alternate P, P-1 grains: even -> odd keeps [lo-1, hi], odd -> even [lo, hi+1]
        if (r - 1) % 2 == 0:
            lo = lo - 1
        else:
            hi = hi + 1
        start = row_start[r]
        n = row_start[r + 1] - start
        if lo < 0:
            lo = 0
        if hi > n - 1:
            hi = n - 1
        row_lo[r] = lo
        row_hi[r] = hi
        lat = start + r
        running = lateral[lat + lo]
        numerator = 1.0
        denominator = 1.0
        factors = 0
        # a grain's upper-right neighbour is the next grain's upper-left one: each load above
        # is read once, its down-left share feeding this grain and the rest the next
        ul = upper_left[start + lo]
        from_left = (1.0 - q[ul]) * W_new[ul] if ul >= 0 else 0.0
        for c in range(lo, hi + 1):
            h = start + c
            ur = upper_right[h]
            if ur >= 0:
                load_above = W_new[ur]
                incoming_right = q[ur] * load_above
                w = from_left + incoming_right
                from_left = load_above - incoming_right
            else:
                incoming_right = 0.0
                w = from_left
                from_left = 0.0
            W_new[h] = w
            if is_movable[h]:  # a load of 0 makes the ratio 0: the move is rejected below
                numerator *= w
                denominator *= W[h]
                factors += 1
                if factors == 16:  # before a product of small loads can underflow
                    ratio *= numerator / denominator
                    numerator = 1.0
                    denominator = 1.0
                    factors = 0
            if check_laterals:
                running += TWO_OVER_SQRT3 * (q[h] * w - incoming_right)
                if running < 0.0:
                    q[g] = q_old
                    _restore(row_start, row_lo, row_hi, i, r, W, W_new)
                    return 1
        ratio *= numerator / denominator  # one division per row, not per grain
        if ratio > 1e150 or ratio < 1e-150:
            log_ratio += np.log(ratio)
            ratio = 1.0
        if check_laterals:
            shift = running - lateral[lat + hi + 1]
            if shift < 0.0:
                for s in range(hi + 2, n + 1):
                    if lateral[lat + s] + shift < 0.0:
                        q[g] = q_old
                        _restore(row_start, row_lo, row_hi, i, r, W, W_new)
                        return 1
            row_shift[r] = shift
    if log_ratio != 0.0:  # rare: the ratio left [1e-150, 1e150] on the way
        ratio *= np.exp(log_ratio)
    if ratio < 1.0 and np.random.random() >= ratio:
        q[g] = q_old
        _restore(row_start, row_lo, row_hi, i, n_layers - 1, W, W_new)
        return 2
    # accept: write the cone's loads and shift the laterals
    for r in range(i, n_layers):
        start = row_start[r]
        n = row_start[r + 1] - start
        lat = start + r
        lo = row_lo[r]
        hi = row_hi[r]
        if r > i:
            for c in range(lo, hi + 1):
                W[start + c] = W_new[start + c]
            if not check_laterals:
                continue
            running = lateral[lat + lo]
            for c in range(lo, hi + 1):
                h = start + c
                ur = upper_right[h]
                incoming_right = q[ur] * W[ur] if ur >= 0 else 0.0
                running += TWO_OVER_SQRT3 * (q[h] * W[h] - incoming_right)
                lateral[lat + c + 1] = running
            for s in range(hi + 2, n + 1):
                lateral[lat + s] += row_shift[r]
        elif check_laterals:
            for s in range(lo + 1, n + 1):
                lateral[lat + s] += row_shift[r]
    return 0


@numba.njit(cache=True)
def _run_sweeps(n_sweeps, batch_size, state, tables, scratch, batch_sum, sum_sq):
    """n_sweeps sweeps of len(movable) proposals; if batch_size > 0, W of sweep s is added to
    batch_sum[s // batch_size] (rows, n_grains) and W^2 to sum_sq (n_grains,).

    state.counts: [accepted, lateral rejections, Metropolis rejections, negative laterals found
    at a refresh while checks were skipped (must stay 0)]. Returns the largest drift found
    when loads are recomputed from scratch (once per batch).
    """
    q, W, lateral, counts = state.q, state.W, state.lateral, state.counts
    movable, top_load, p1, row_start = tables.movable, tables.top_load, tables.p1, tables.row_start
    upper_left, upper_right, check_laterals = tables.upper_left, tables.upper_right, tables.check_laterals
    W_check, lateral_check, W_new = scratch.W_check, scratch.lateral_check, scratch.W_new
    n_move = movable.shape[0]
    worst = 0.0
    W_new[:] = W
    for sweep in range(n_sweeps):
        for _ in range(n_move):
            g = movable[np.random.randint(n_move)]
            outcome = _metropolis_move(g, _propose(q[g], tables.step[g], np.random.random()), state, tables, scratch)
            counts[outcome] += 1
        if batch_size > 0:
            b = sweep // batch_size
            for h in range(W.shape[0]):
                batch_sum[b, h] += W[h]
                sum_sq[h] += W[h] * W[h]
            if (sweep + 1) % batch_size == 0:
                forward_pass(q, top_load, p1, row_start, upper_left, upper_right, W_check, lateral_check)
                for h in range(W.shape[0]):
                    worst = max(worst, abs(W_check[h] - W[h]))
                    W[h] = W_check[h]
                    W_new[h] = W_check[h]
                for s in range(lateral.shape[0]):
                    if check_laterals:
                        worst = max(worst, abs(lateral_check[s] - lateral[s]))
                    elif lateral_check[s] < -REFRESH_TOLERANCE * p1:
                        counts[3] += 1  # the bound that let us skip the checks failed
                    lateral[s] = lateral_check[s]
    if not check_laterals:  # the laterals were not kept: recompute them for the caller
        forward_pass(q, top_load, p1, row_start, upper_left, upper_right, W_check, lateral)
    return worst


PROPOSAL_SCALE = 2.5  # random-walk half-width x sqrt(movable grains in the cone); >= 1: the paper's uniform q


def _cone_sizes(packing, is_movable: np.ndarray) -> np.ndarray:
    """Movable grains whose W a change of each grain's q changes (its downward cone, itself excluded)."""
    sizes = np.zeros(packing.n_grains, np.int64)
    for g in np.flatnonzero(is_movable):
        i, lo = int(packing.layer_of[g]), int(packing.column_of[g])
        hi = lo
        for r in range(i + 1, packing.N + 1):
            if (r - 1) % 2 == 0:
                lo -= 1
            else:
                hi += 1
            lo, hi = max(lo, 0), min(hi, packing.row_length(r) - 1)
            start = packing.row_start[r]
            sizes[g] += int(is_movable[start + lo:start + hi + 1].sum())
    return sizes


class MetropolisEngine:
    """One chain of the paper's Metropolis, started from a full force vector.

    A grain whose q moves many loads (a large cone, near the apex of the loaded triangle) has
    a narrow conditional density prod W: uniform proposals are then almost always rejected,
    and the apex q, which splits the whole load left and right, was the slowest variable
    (docs/statistics.md). There the proposal is a random walk of half-width
    scale / sqrt(cone size); elsewhere (half-width >= 1) it stays the paper's uniform q.
    `proposal_scale` = inf gives the paper's algorithm everywhere."""

    def __init__(self, case: Case, setup, start: np.ndarray, proposal_scale: float | None = None):
        proposal_scale = PROPOSAL_SCALE if proposal_scale is None else float(proposal_scale)
        if case.right_wall != "rigid":
            raise SamplerError(f"{case.describe()}: the metropolis sampler (the paper's single-q moves) "
                               "samples the rigid right wall only; use --sampler hitandrun for the piston wall")
        pk = case.packing
        self.qmap = qmap = QMap(case.system)
        q = qmap.q_of(start)
        W, lateral = qmap.loads_and_laterals(q)
        scale = max(case.p1, case.p2, case.F)
        is_movable = np.isnan(qmap.q_fixed) & (W > 1e-12 * scale)
        movable = np.flatnonzero(is_movable).astype(np.int64)
        # p2 = 0 and F/p1 <= sqrt3/2: the q are free on [0, 1], so no lateral is checked;
        # every refresh verifies it
        check_laterals = not (case.p2 == 0 and case.F <= SQRT3 / 2 * case.p1)
        self.state_arrays = _State(q, W, lateral, np.zeros(4, np.int64))
        with np.errstate(divide="ignore"):
            step = proposal_scale / np.sqrt(_cone_sizes(pk, is_movable).astype(float))
        self.tables = _Tables(qmap.top_load, float(case.p1), qmap.row_start, qmap.upper_left, qmap.upper_right,
                              pk.layer_of.astype(np.int64), pk.column_of.astype(np.int64), is_movable, movable,
                              check_laterals, np.where(np.isfinite(step), step, np.inf))
        n, n_lat = pk.n_grains, len(lateral)
        self.scratch = _Scratch(np.empty(n), np.empty(n_lat), np.empty(n), np.zeros(pk.N + 1, np.int64),
                                np.zeros(pk.N + 1, np.int64), np.zeros(pk.N + 1))
        self.case = case
        self.max_drift = 0.0
        self.work_per_sweep = movable.size * pk.N
        self.extra = {"proposal_scale": float(proposal_scale),
                      "random_walk_grains": int((self.tables.step[movable] < 1.0).sum())}

    def sweep(self, n_sweeps, batch_size, batch_sum, sum_sq):
        s = self.state_arrays
        if self.tables.movable.size == 0:
            accumulate_frozen(s.W, n_sweeps, batch_size, batch_sum, sum_sq)
            return
        drift = _run_sweeps(n_sweeps, batch_size, s, self.tables, self.scratch, batch_sum, sum_sq)
        self.max_drift = max(self.max_drift, drift)
        if s.lateral.min() < -BALANCE_TOLERANCE or s.counts[3]:
            raise SamplerInvariantError(f"metropolis: a lateral force went negative in {self.case.describe()}")

    def tally(self):
        counts = self.state_arrays.counts
        return int(counts[0]), int(counts[1] + counts[2]), int(counts[1])

    def state(self):
        return self.qmap.forces(self.state_arrays.q)
