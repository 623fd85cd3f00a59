"""`metropolis`: the paper's section 4 algorithm, in q-coordinates, rigid right wall.

A move picks a movable grain at random and draws its q uniformly on [0, 1]. The loads
W in the downward cone below it and the lateral forces of every affected row are
recomputed; the move is rejected if any lateral force (wall reactions included) is
negative, and otherwise accepted with probability min(1, prod W'/prod W) over the
movable grains (the Jacobian of the paper's Eq. (6)).

Movable grains: q not fixed by geometry (even-row ends, layer N) and W > 0. With
p2 = 0, grains outside the loaded triangle carry nothing, have no q, and never move.
"""
from __future__ import annotations

import numba
import numpy as np

from ..qcoords import TWO_OVER_SQRT3, forward_pass

REFRESH_TOLERANCE = 1e-9


@numba.njit(cache=True)
def seed_generator(seed):
    np.random.seed(seed)


@numba.njit(cache=True)
def _restore(row_start, row_lo, row_hi, i, last, W, W_new):
    """Undo a rejected move's trial loads in rows i+1..last (W_new mirrors W between moves)."""
    for r in range(i + 1, last + 1):
        start = row_start[r]
        for c in range(row_lo[r], row_hi[r] + 1):
            W_new[start + c] = W[start + c]


@numba.njit(cache=True)
def _metropolis_move(g, q_new, q, W, lateral, is_movable, row_start, upper_left, upper_right,
                     layer_of, column_of, W_new, row_lo, row_hi, row_shift, check_laterals):
    """Try q[g] -> q_new. Returns 0 accepted, 1 lateral rejection, 2 Metropolis rejection.

    W_new equals W outside a move, so trial loads need no test of which row they are in.
    With check_laterals False (p2 = 0 and F/p1 <= sqrt3/2, where no lateral can turn
    negative) the laterals are neither checked nor kept; the caller recomputes them.
    """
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
        for c in range(lo, hi + 1):
            h = start + c
            w = 0.0
            incoming_right = 0.0
            ul = upper_left[h]
            ur = upper_right[h]
            if ul >= 0:
                w += (1.0 - q[ul]) * W_new[ul]
            if ur >= 0:
                incoming_right = q[ur] * W_new[ur]
                w += incoming_right
            W_new[h] = w
            if is_movable[h]:
                if w <= 0.0:
                    q[g] = q_old
                    _restore(row_start, row_lo, row_hi, i, r, W, W_new)
                    return 2
                ratio *= w / W[h]
                if ratio > 1e150 or ratio < 1e-150:
                    log_ratio += np.log(ratio)
                    ratio = 1.0
            if check_laterals:
                running += TWO_OVER_SQRT3 * (q[h] * w - incoming_right)
                if running < 0.0:
                    q[g] = q_old
                    _restore(row_start, row_lo, row_hi, i, r, W, W_new)
                    return 1
        if check_laterals:
            shift = running - lateral[lat + hi + 1]
            if shift < 0.0:
                for s in range(hi + 2, n + 1):
                    if lateral[lat + s] + shift < 0.0:
                        q[g] = q_old
                        _restore(row_start, row_lo, row_hi, i, r, W, W_new)
                        return 1
            row_shift[r] = shift
    log_ratio += np.log(ratio)
    if log_ratio < 0.0 and np.random.random() >= np.exp(log_ratio):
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
def run_sweeps(n_sweeps, batch_size, q, W, lateral, movable, is_movable, top_load, p1,
               row_start, upper_left, upper_right, layer_of, column_of, check_laterals,
               batch_sum, sum_sq, counts, W_check, lateral_check, W_new, row_lo, row_hi, row_shift):
    """n_sweeps sweeps of len(movable) proposals; accumulates W per batch into batch_sum.

    counts: [accepted, lateral rejections, Metropolis rejections, negative laterals found at
    a refresh while checks were skipped (must stay 0)]. Returns the largest
    drift found when loads are recomputed from scratch (once per batch).
    """
    n_move = movable.shape[0]
    worst = 0.0
    W_new[:] = W
    for sweep in range(n_sweeps):
        for _ in range(n_move):
            g = movable[np.random.randint(n_move)]
            outcome = _metropolis_move(g, np.random.random(), q, W, lateral, is_movable, row_start,
                                       upper_left, upper_right, layer_of, column_of,
                                       W_new, row_lo, row_hi, row_shift, check_laterals)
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
