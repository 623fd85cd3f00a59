"""`hitandrun`: coordinate hit-and-run in force space over self-stress directions.

A move picks a direction v (a self-stress from `directions`), computes the exact chord
{t : f + t v >= 0} from the non-zeros of v, and draws t uniformly on it. Each move leaves
the uniform measure on the polytope {f >= 0 : A f = b} invariant, and the directions
span its affine hull, so the chain is exact for any right wall, pressure and overload.
A sweep makes, per direction group, its size times its rate moves (`DirectionSet.groups`; the
rates are the set's, `directions.FLOW_RATES` without friction), each along a direction drawn at
random within the group; then, where the set has a flow (`DirectionSet.flow`), a billiard run
over its frame of local and global self-stresses (`billiard`), which keeps the same measure.
"""
from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np
import scipy.sparse.linalg as spla

from ..case import Case
from ..cost import GRAM_BYTES_PER_ENTRY, GRAM_LIMIT_MB
from .base import BALANCE_TOLERANCE, accumulate_frozen, balance_scale
from .billiard import _flow, _gram_flow, _refresh, chord_widths, flow_work, frame, gram, reflection_rate, width_scale
from .directions import DirectionSet


class _Moves(NamedTuple):
    """The directions in CSR form over the reduced variables, and the sweep's groups."""

    indptr: np.ndarray       # (n_directions + 1,) int64
    indices: np.ndarray      # (nnz,) int64, reduced variable of each non-zero
    values: np.ndarray       # (nnz,) float64
    group_start: np.ndarray  # (n_groups + 1,) int64, first direction of each group
    group_moves: np.ndarray  # (n_groups,) int64, moves per sweep in each group


class _LoadMap(NamedTuple):
    """W = W_map f in CSR form: grain g's W is sum of values[p] f[indices[p]]."""

    indptr: np.ndarray   # (n_grains + 1,) int64
    indices: np.ndarray  # (nnz,) int64
    values: np.ndarray   # (nnz,) float64


@numba.njit(cache=True)
def _chord_move(d, f, moves):
    """Move f uniformly along the chord through f in direction d; returns the chord length."""
    indptr, indices, values = moves.indptr, moves.indices, moves.values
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


# numba's cache checks this file only: a change to the billiard's kernels, which this one calls,
# is compiled in only when this file changes too (or its __pycache__ is cleared).
@numba.njit(cache=True, nogil=True)
def _run_sweeps(n_sweeps, batch_size, f, moves, load_map, batch_sum, sum_sq, counts, flow, gram, stop):
    """n_sweeps sweeps of f (n_reduced,) in place. counts (3,): [moves with a chord, moves without,
    reflections]. flow: None, or (frame, u (n_rows,), w (n_reduced,), time, persistence) for a
    billiard run after each sweep's chord moves; gram: the frame's `billiard.Gram`, which makes
    the run `_gram_flow`, or None for `_flow` (either None is compiled out).
    If batch_size > 0, W of sweep s is added to batch_sum[s // batch_size] (rows, n_grains) and
    W^2 to sum_sq (n_grains,). Returns early once stop[0] (a (1,) uint8 flag) is set."""
    group_start, group_moves = moves.group_start, moves.group_moves
    W_indptr, W_indices, W_values = load_map.indptr, load_map.indices, load_map.values
    n_grains = W_indptr.shape[0] - 1
    for sweep in range(n_sweeps):
        if stop[0]:
            return
        for k in range(group_moves.shape[0]):
            size = group_start[k + 1] - group_start[k]
            if size == 0:
                continue
            for _ in range(group_moves[k]):
                if _chord_move(group_start[k] + np.random.randint(size), f, moves) > 0.0:
                    counts[0] += 1
                else:
                    counts[1] += 1
        if flow is not None:
            fr, u, w, time, persistence = flow
            _refresh(fr, u, w, persistence)
            if gram is None:
                counts[2] += _flow(f, fr, u, w, time, stop)
            else:
                counts[2] += _gram_flow(f, fr, gram, u, w, time, stop)
        if batch_size > 0:
            b = sweep // batch_size
            for g in range(n_grains):
                w = 0.0
                for p in range(W_indptr[g], W_indptr[g + 1]):
                    w += W_values[p] * f[W_indices[p]]
                batch_sum[b, g] += w
                sum_sq[g] += w * w


# The chord, in units of the loads (`Loads.unit`), below which a frame row is shortened in the
# flow (`billiard.width_scale`), where the top pressure is positive. Under pressure every row's
# chord is 0.4 or more, so ordinary cases keep their frame; where the polytope is a thin slab
# (0 < p2 << p1: the forces p2 alone carries span ~p2) it bounds the reflections per sweep, which
# grow as 1/p2 without it. At p2 = 0 there is no such slab (those forces are forced zero), and
# the short rows there are short only through the small forces of the state the chords are
# measured at; shortening them froze the apex's split (benchmarks/records/flow_width.json).
FLOW_WIDTH = 0.05
# At p2 = 0 the forces of the load's cone are of the overload's size, so where F << p1 a flow as
# fast as under pressure would reflect ~p1/F times as often: the whole frame is slowed by
# F / (FLOW_LOAD_RATIO p1) there, uniformly, so that no mode is frozen (Fig 3's F/p1 = 0.5 keeps
# its frame as it is).
FLOW_LOAD_RATIO = 0.5


def p2_zero_frame_scale(case: Case) -> float:
    """The uniform length of the frame's rows at p2 = 0: 1 where F >= FLOW_LOAD_RATIO x the side
    pressure, in proportion to F below."""
    pressure = max(case.p1, case.p2)
    return 1.0 if pressure == 0 else min(1.0, case.F / (FLOW_LOAD_RATIO * pressure))


class HitAndRunEngine:
    """One hit-and-run chain over the forces that can be positive (the hull's support). It
    runs on the case in its loads' unit (`Case.in_units`), like every engine."""

    def __init__(self, case: Case, setup, start: np.ndarray, stop: np.ndarray | None = None):
        system = case.system
        hull, directions = setup.hull, setup.directions
        self.pos = np.flatnonzero(hull.positive)
        self.directions: DirectionSet = directions
        group_start, group_moves = directions.groups()
        self.moves = _Moves(directions.indptr, directions.indices, directions.values, group_start, group_moves)
        self.f = np.clip(start[self.pos], 0.0, None)
        self.n_vars = system.n_vars
        self.A = system.A[:, self.pos].tocsr()
        self.abs_A = abs(self.A)
        self.b = system.b
        W_map = system.W_map[:, self.pos].tocsr()
        W_map.sort_indices()
        self.W_map = W_map
        self.load_map = _LoadMap(W_map.indptr.astype(np.int64), W_map.indices.astype(np.int64), W_map.data)
        self.scale = max(case.p1, case.p2, case.F)
        self.stop = np.zeros(1, np.uint8) if stop is None else stop
        self.counts = np.zeros(3, np.int64)
        self.max_drift = 0.0
        self.pull_backs = 0   # projections back onto A f = b (round-off only: rare)
        nnz = np.diff(directions.indptr)
        mean_nnz = [nnz[a:b].mean() if b > a else 0.0 for a, b in zip(group_start, group_start[1:])]
        self.work_per_sweep = int(group_moves @ mean_nnz) + self.W_map.nnz
        self.flow = None
        self.gram = None
        # the first velocity is a full draw (persistence 0), made once the kernel's RNG is seeded
        self._velocity_drawn = False
        flow_time, persistence = directions.flow
        if flow_time > 0 and directions.frame_rows:
            # each kind's row length, then shortened where the row's chord through the setup's
            # centre is short (the same frame for every chain of the packing, whatever its start)
            lengths = directions.frame_row_scale()
            row_ptr = directions.indptr[:directions.frame_rows + 1]
            nnz = row_ptr[-1]
            values = directions.values[:nnz] * np.repeat(lengths, np.diff(row_ptr))
            if case.p2 > 0:
                chords = chord_widths(row_ptr, directions.indices[:nnz], values, hull.interior[self.pos])
                scale = width_scale(chords, FLOW_WIDTH)
            else:
                scale = np.full(directions.frame_rows, p2_zero_frame_scale(case))
            fr = frame(directions.indptr, directions.indices, directions.values, directions.frame_rows,
                       len(self.f), lengths * scale if scale.min() < 1.0 else lengths)
            self.flow = (fr, np.zeros(directions.frame_rows), np.zeros(len(self.f)), float(flow_time),
                         float(persistence))
            # past cost.GRAM_LIMIT_MB the chain flows without it (`billiard._flow`)
            self.gram = gram(fr, GRAM_LIMIT_MB * 2 ** 20 / GRAM_BYTES_PER_ENTRY)
            slowed = p2_zero_frame_scale(case) if case.p2 == 0 else 1.0   # reflections follow the speed
            self.work_per_sweep += flow_work(fr, flow_time, slowed * reflection_rate(case.p2, case.N, case.mu),
                                             self.gram)

    def sweep(self, n_sweeps, batch_size, batch_sum, sum_sq):
        if self.directions.n_directions == 0:
            accumulate_frozen(self.W_map @ self.f, n_sweeps, batch_size, batch_sum, sum_sq)
            return
        if self.flow is not None and not self._velocity_drawn:
            _refresh(*self.flow[:3], 0.0)
            self._velocity_drawn = True
        _run_sweeps(n_sweeps, batch_size, self.f, self.moves, self.load_map, batch_sum, sum_sq, self.counts,
                    self.flow, self.gram, self.stop)
        residual = self.A @ self.f - self.b
        drift = float(np.abs(residual).max())
        self.max_drift = max(self.max_drift, drift)
        # at mu = 1000 a bound in the loads' scale would pull back at every call, by an lsqr
        # that costs more than the sweeps; balance_scale >= the loads' scale, so its matvec is
        # needed only past that
        if (drift > BALANCE_TOLERANCE * self.scale
                and drift > BALANCE_TOLERANCE * balance_scale(self.abs_A, self.f, self.scale)):
            # pull back onto the affine hull; round-off only, so the correction is tiny
            self.pull_backs += 1
            self.f -= spla.lsqr(self.A, residual, atol=1e-15, btol=1e-15)[0]
            np.clip(self.f, 0.0, None, out=self.f)

    def tally(self):
        return int(self.counts[0]), int(self.counts[1]), 0

    def state(self):
        full = np.zeros(self.n_vars)
        full[self.pos] = self.f
        return full

    @property
    def extra(self):
        d = self.directions
        return {"n_wheels": d.n_wheels, "n_patch_modes": d.n_patch, "n_v_modes": d.n_v,
                "n_strip_modes": d.n_strip, "n_complement_modes": d.n_boundary,
                "flow_time": float(d.flow[0]), "flow_persistence": float(d.flow[1]),
                "flow_frame_scales": [float(x) for x in d.frame_scales],
                "flow_reflections": int(self.counts[2]),
                "flow_gram_entries": 0 if self.gram is None else int(self.gram.col_ptr[-1])}
