"""`metropolis`: the paper's section 4 algorithm, in q-coordinates, rigid right wall.

A move picks a movable grain at random and draws its q uniformly on [0, 1]. The loads
W in the downward cone below it and the lateral forces of every affected row are
recomputed; the move is rejected if any lateral force (wall reactions included) is
negative, and otherwise accepted with probability min(1, prod W'/prod W) over the
movable grains (the Jacobian of the uniform measure in q, docs/model.md).

Movable grains: q not fixed by geometry (even-row ends, layer N), on a grain that can carry
load in some state (from the polytope's support, never from the start's loads). With p2 = 0,
grains outside the loaded triangle carry nothing, have no q, and never move.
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
    """The chain's state, updated in place. Index n_grains is the ghost grain: no load, q = 0."""

    q: np.ndarray        # (n_grains + 1,) fraction of W sent down-left
    W: np.ndarray        # (n_grains + 1,) vertical load passed down
    lateral: np.ndarray  # (n_grains + N + 1,) row laterals, qcoords layout
    counts: np.ndarray   # (4,) int64, see _run_sweeps


class _Tables(NamedTuple):
    """The packing and loads, read only."""

    top_load: np.ndarray     # (P,) W_ext of the top row
    p1: float
    row_start: np.ndarray    # (N + 2,) int64
    upper_left: np.ndarray   # (n_grains,) int64 grain behind F1, or -1
    upper_right: np.ndarray  # (n_grains,) int64 grain behind F2; the ghost below the top row where none
    layer_of: np.ndarray     # (n_grains,) int64
    column_of: np.ndarray    # (n_grains,) int64
    movable: np.ndarray      # (n_movable,) int64 grain indices
    check_laterals: bool
    scale: float             # the largest load: tolerances on laterals are relative to it
    step: np.ndarray         # (n_grains,) half-width of the q proposal; >= 1: uniform on [0, 1]


class _Scratch(NamedTuple):
    """Work arrays, contents meaningless between calls."""

    W_check: np.ndarray        # (n_grains + 1,), the ghost's load 0
    lateral_check: np.ndarray  # like lateral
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


@numba.njit(cache=True, inline="always")
def _cone_row(r, lo, hi, n):
    """Columns [lo, hi] of the cone in row r (n grains), from those of row r - 1: rows
    alternate P, P - 1 grains, so even -> odd keeps [lo - 1, hi] and odd -> even [lo, hi + 1]."""
    if r & 1:
        lo -= 1
    else:
        hi += 1
    return max(lo, 0), min(hi, n - 1)


@numba.njit(cache=True)
def _recompute_cone(g, last, q, W, row_start, upper_left, upper_right, layer_of, column_of):
    """W of the rows below g down to `last`, in place, from the rows above: this undoes a
    rejected move exactly, because every load of the cone was computed by this same
    arithmetic (that of `_metropolis_move` and `forward_pass`) from the loads above it."""
    lo = column_of[g]
    hi = lo
    for r in range(layer_of[g] + 1, last + 1):
        start = row_start[r]
        lo, hi = _cone_row(r, lo, hi, row_start[r + 1] - start)
        ul = upper_left[start + lo]
        from_left = W[ul] - q[ul] * W[ul] if ul >= 0 else 0.0
        for c in range(lo, hi + 1):
            ur = upper_right[start + c]
            incoming_right = q[ur] * W[ur]
            W[start + c] = from_left + incoming_right
            from_left = W[ur] - incoming_right


@numba.njit(cache=True)
def _metropolis_move(g, q_new, q, W, lateral, safe, tables, scratch):
    """Try q[g] -> q_new. Returns 0 accepted, 1 lateral rejection, 2 Metropolis rejection, or
    3: undone because a product of loads left the range where it is exact (call again with
    `safe`, which sums logarithms grain by grain).

    `lateral` is the row laterals, checked and kept, or None (p2 = 0 and F/p1 <= sqrt3/2,
    where no lateral can turn negative; the caller recomputes them). `safe` is None or True.
    Both are tested as None at compile time, so each regime gets its own machine code.

    Trial loads are written into W in place, row by row down the cone; a rejection recomputes
    them from the restored q (`_recompute_cone`), cheaper than keeping a copy because most
    moves are accepted. The Jacobian ratio prod W'/prod W runs over the free q's of the cone:
    every grain of the rows above the floor except the ends of even rows, whose q are fixed
    (the engine checks that every grain below a movable one is movable or one of those). It is
    two pairs of products that take turns, so successive multiplications do not wait on each
    other, divided once per row.
    """
    row_start, upper_left, upper_right = tables.row_start, tables.upper_left, tables.upper_right
    layer_of, column_of = tables.layer_of, tables.column_of
    row_lo, row_hi, row_shift = scratch.row_lo, scratch.row_hi, scratch.row_shift
    floor = row_start.shape[0] - 2
    i = layer_of[g]
    k = column_of[g]
    start = row_start[i]
    n = row_start[i + 1] - start
    lat = start + i
    q_old = q[g]
    shift = TWO_OVER_SQRT3 * (q_new - q_old) * W[g]
    if lateral is not None and shift < 0.0:  # a row shifted up cannot turn negative
        for s in range(k + 1, n + 1):
            if lateral[lat + s] + shift < 0.0:
                return 1
    q[g] = q_new
    row_lo[i] = k
    row_hi[i] = k
    row_shift[i] = shift
    log_ratio = 0.0
    ratio = 1.0
    num_a = 1.0
    num_b = 1.0
    den_a = 1.0
    den_b = 1.0
    lo = k
    hi = k
    running = 0.0
    for r in range(i + 1, floor + 1):
        start = row_start[r]
        n = row_start[r + 1] - start
        lo, hi = _cone_row(r, lo, hi, n)
        lat = start + r
        if lateral is not None:
            row_lo[r] = lo
            row_hi[r] = hi
            running = lateral[lat + lo]
        even_row = r & 1 == 0
        old_first = W[start] if even_row and lo == 0 else 1.0
        old_last = W[start + n - 1] if even_row and hi == n - 1 else 1.0
        kept = (num_a, num_b, den_a, den_b)  # the floor's q are fixed: its loads are not in the Jacobian
        # each load above is read once: its down-left share feeds this grain, the rest the
        # next one, whose upper-left neighbour it is. An even row's last grain has no
        # upper-right neighbour: the ghost grain (no load) stands in, so the loop needs no test.
        ul = upper_left[start + lo]
        from_left = W[ul] - q[ul] * W[ul] if ul >= 0 else 0.0
        for c in range(lo, hi + 1):
            h = start + c
            ur = upper_right[h]
            load_above = W[ur]
            q_above = q[ur]
            incoming_right = q_above * load_above
            w = from_left + incoming_right
            from_left = load_above - incoming_right
            if safe is not None:
                if r < floor and not (even_row and (c == 0 or c == n - 1)):
                    log_ratio += np.log(w) - np.log(W[h])
            else:
                num_a, num_b = num_b, num_a * w
                den_a, den_b = den_b, den_a * W[h]
            W[h] = w
            if lateral is not None:
                running += TWO_OVER_SQRT3 * (q[h] * w - incoming_right)
                if running < 0.0:
                    q[g] = q_old
                    _recompute_cone(g, r, q, W, row_start, upper_left, upper_right, layer_of, column_of)
                    return 1
        if safe is None and r == floor:
            num_a, num_b, den_a, den_b = kept
        elif safe is None:
            if even_row and lo == 0:  # the end grains of even rows have fixed q: take them out
                num_a *= old_first
                den_a *= W[start]
            if even_row and hi == n - 1:
                num_b *= old_last
                den_b *= W[start + n - 1]
            smallest = min(num_a, num_b, den_a, den_b)
            largest = max(num_a, num_b, den_a, den_b)
            if smallest < 1e-100 or largest > 1e100:
                # a row's loads sum to the total load, so a product cannot come back from an
                # underflow within one row: outside [1e-250, 1e250] it may have lost digits
                if smallest < 1e-250 or largest > 1e250:
                    q[g] = q_old  # tiny loads (the deep edges of a fresh start): redo it in logarithms
                    _recompute_cone(g, r, q, W, row_start, upper_left, upper_right, layer_of, column_of)
                    return 3
                ratio *= (num_a / den_a) * (num_b / den_b)
                num_a = 1.0
                num_b = 1.0
                den_a = 1.0
                den_b = 1.0
                if ratio > 1e150 or ratio < 1e-150:
                    log_ratio += np.log(ratio)
                    ratio = 1.0
        if lateral is not None:
            shift = running - lateral[lat + hi + 1]
            if shift < 0.0:
                for s in range(hi + 2, n + 1):
                    if lateral[lat + s] + shift < 0.0:
                        q[g] = q_old
                        _recompute_cone(g, r, q, W, row_start, upper_left, upper_right, layer_of, column_of)
                        return 1
            row_shift[r] = shift
    ratio *= (num_a / den_a) * (num_b / den_b)
    if log_ratio != 0.0:  # rare: the ratio left [1e-150, 1e150] on the way; or `safe`
        ratio = 0.0 if np.isnan(log_ratio) else ratio * np.exp(max(log_ratio, -745.0))
    if ratio < 1.0 and np.random.random() >= ratio:
        q[g] = q_old
        _recompute_cone(g, floor, q, W, row_start, upper_left, upper_right, layer_of, column_of)
        return 2
    if lateral is not None:  # accepted: shift the laterals, and recompute them across the cone
        for r in range(i, floor + 1):
            start = row_start[r]
            n = row_start[r + 1] - start
            lat = start + r
            lo = row_lo[r]
            hi = row_hi[r]
            if r > i:
                running = lateral[lat + lo]
                for c in range(lo, hi + 1):
                    h = start + c
                    ur = upper_right[h]
                    running += TWO_OVER_SQRT3 * (q[h] * W[h] - q[ur] * W[ur])
                    lateral[lat + c + 1] = running
                for s in range(hi + 2, n + 1):
                    lateral[lat + s] += row_shift[r]
            else:
                for s in range(lo + 1, n + 1):
                    lateral[lat + s] += row_shift[r]
    return 0


@numba.njit(cache=True, nogil=True)
def _run_sweeps(n_sweeps, batch_size, state, checked_lateral, tables, scratch, batch_sum, sum_sq, stop):
    """n_sweeps sweeps of len(movable) proposals; if batch_size > 0, W of sweep s is added to
    batch_sum[s // batch_size] (rows, n_grains) and W^2 to sum_sq (n_grains,). Returns early,
    mid-chunk, once stop[0] (a (1,) uint8 flag the runner sets on a signal) is set.
    `checked_lateral` is state.lateral where laterals are checked, None where they cannot bind.

    state.counts: [accepted, lateral rejections, Metropolis rejections, negative laterals found
    at a refresh while checks were skipped (must stay 0)]. Returns the largest drift found
    when loads are recomputed from scratch (once per batch).
    """
    q, W, lateral, counts = state.q, state.W, state.lateral, state.counts
    movable, top_load, p1, row_start = tables.movable, tables.top_load, tables.p1, tables.row_start
    upper_left, upper_right = tables.upper_left, tables.upper_right
    W_check, lateral_check = scratch.W_check, scratch.lateral_check
    n_move = movable.shape[0]
    n_grains = batch_sum.shape[1]
    worst = 0.0
    for sweep in range(n_sweeps):
        if stop[0]:
            return worst
        for _ in range(n_move):
            g = movable[np.random.randint(n_move)]
            q_new = _propose(q[g], tables.step[g], np.random.random())
            outcome = _metropolis_move(g, q_new, q, W, checked_lateral, None, tables, scratch)
            if outcome == 3:
                outcome = _metropolis_move(g, q_new, q, W, checked_lateral, True, tables, scratch)
            counts[outcome] += 1
        if batch_size > 0:
            b = sweep // batch_size
            for h in range(n_grains):
                batch_sum[b, h] += W[h]
                sum_sq[h] += W[h] * W[h]
            if (sweep + 1) % batch_size == 0:
                forward_pass(q, top_load, p1, row_start, upper_left, upper_right, W_check, lateral_check)
                for h in range(n_grains):
                    worst = max(worst, abs(W_check[h] - W[h]))
                    W[h] = W_check[h]
                for s in range(lateral.shape[0]):
                    if checked_lateral is not None:
                        worst = max(worst, abs(lateral_check[s] - lateral[s]))
                    elif lateral_check[s] < -REFRESH_TOLERANCE * tables.scale:
                        counts[3] += 1  # the bound that let us skip the checks failed
                    lateral[s] = lateral_check[s]
    if checked_lateral is None:  # the laterals were not kept: recompute them for the caller
        forward_pass(q, top_load, p1, row_start, upper_left, upper_right, W_check, lateral)
    return worst


# Random-walk half-width x the square root of the conditional's curvature at the reference
# state (`_conditional_curvature`); where that is >= 1, the paper's uniform q
PROPOSAL_SCALE = 4.0
PROPOSAL_RULES = ("curvature", "cone")
CONE_PROPOSAL_SCALE = 2.5  # the "cone" rule: half-width x sqrt(movable grains in the cone)


@numba.njit(cache=True)
def _conditional_curvature(q, W, movable, row_start, upper_left, upper_right, layer_of, column_of):
    """(n_movable,) kappa_g = sum_h (dW_h/dq_g / W_h)^2 over the Jacobian grains h of g's cone.

    With the other q fixed, every load of the cone is linear in q_g, so the log density
    sum_h log W_h has second derivative -kappa_g there: 1/sqrt(kappa_g) is the width of q_g's
    conditional. dW/dq_g runs down the cone by the loads' own recursion, from +W_g on g's
    down-left neighbour and -W_g on its down-right one. q, W: (n_grains + 1,) with the ghost
    grain last; the other arrays as in `_Tables`.
    """
    floor = row_start.shape[0] - 2
    dW = np.zeros(W.shape[0])  # zero outside the cone being walked
    kappa = np.zeros(movable.shape[0])
    for m in range(movable.shape[0]):
        g = movable[m]
        for clear in (False, True):
            lo = column_of[g]
            hi = lo
            for r in range(layer_of[g] + 1, floor + 1):
                start = row_start[r]
                n = row_start[r + 1] - start
                lo, hi = _cone_row(r, lo, hi, n)
                even_row = r & 1 == 0
                for c in range(lo, hi + 1):
                    h = start + c
                    if clear:
                        dW[h] = 0.0
                        continue
                    ul, ur = upper_left[h], upper_right[h]
                    d = 0.0
                    if ul >= 0:
                        d += -W[g] if ul == g else (1.0 - q[ul]) * dW[ul]
                    d += W[g] if ur == g else q[ur] * dW[ur]
                    dW[h] = d
                    if r < floor and not (even_row and (c == 0 or c == n - 1)) and W[h] > 0.0:
                        kappa[m] += (d / W[h]) ** 2
    return kappa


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


def metropolis_refusal(case: Case) -> str | None:
    """Why the paper's single-q moves cannot sample `case`, or None: they need the rigid right
    wall, and q-coordinates hold normal forces only. One message for the engine, the CLI and the
    config check."""
    if case.right_wall != "rigid":
        return ("the metropolis sampler (the paper's single-q moves) samples the rigid wall only; "
                "use hitandrun for the piston wall")
    if case.mu:
        return ("the metropolis sampler cannot sample friction (its q-coordinates hold normal forces only); "
                "use hitandrun")
    return None


def metropolis_caution(case: Case) -> str | None:
    """Why Metropolis, which can sample `case`, is a poor choice there, or None. Under top
    pressure its single-q moves do not mix: 4 chains of 16 384 sweeps end with R-hat 1.56-2.53
    at N = 10-40 (benchmarks/records/scaling.json). One message for the CLI and the config."""
    if case.p2 > 0:
        return ("the metropolis sampler does not mix under top pressure (R-hat above 1.5 in its benchmarks); "
                "hitandrun, the default there, does")
    return None


def _carries_load(case: Case, hull) -> np.ndarray:
    """(n_grains,) bool: grains whose W is positive in the polytope's relative interior (some
    force it passes down can be positive). Their free q are the chain's coordinates, whatever
    the start: a start's load can be tiny where the chain's is not (a product of random q's
    down a lattice direction is ~e^-40 at layer 40). The kernel's Jacobian counts every grain
    of a cone above the floor except even-row ends, so every grain below a loaded one must be
    loaded too; that is checked here."""
    pk = case.packing
    W_map = case.system.W_map[:, np.flatnonzero(hull.positive)]
    carries = np.asarray(abs(W_map).sum(axis=1)).ravel() > 0
    for slot in (4, 5):  # the grains below, down-left and down-right
        below = pk.neighbours[:, slot]
        reached = below[carries & (below >= 0)]
        if not carries[reached].all():
            raise SamplerInvariantError(f"metropolis: a grain below a loaded one carries nothing in {case.describe()}")
    return carries


class MetropolisEngine:
    """One chain of the paper's Metropolis, started from a full force vector.

    A grain whose q moves many loads (near the apex of the loaded triangle) has a narrow
    conditional density prod W: uniform proposals are then almost always rejected, and the apex
    q, which splits the whole load left and right, is the slowest variable. There the proposal is
    a random walk whose half-width is `proposal_scale` times the conditional's width
    1/sqrt(kappa_g) (`_conditional_curvature`); elsewhere (half-width >= 1) it stays the paper's
    uniform q. The widths are computed once, at the hull's interior point (`Setup.hull`), so the
    proposal is the same for every chain and every state of the packing, and stays symmetric.
    `proposal_rule` "cone" takes instead `CONE_PROPOSAL_SCALE` / sqrt(cone size) (kept for the
    benchmarks); `proposal_scale` = inf gives the paper's algorithm everywhere."""

    def __init__(self, case: Case, setup, start: np.ndarray, proposal_scale: float | None = None,
                 proposal_rule: str = "curvature", stop: np.ndarray | None = None):
        problem = metropolis_refusal(case)
        if problem:
            raise SamplerError(f"{case.describe()}: {problem}")
        if proposal_rule not in PROPOSAL_RULES:
            raise SamplerError(f"{case.describe()}: unknown proposal_rule {proposal_rule!r}; "
                               f"choose one of {', '.join(PROPOSAL_RULES)}")
        if proposal_scale is None:
            proposal_scale = PROPOSAL_SCALE if proposal_rule == "curvature" else CONE_PROPOSAL_SCALE
        proposal_scale = float(proposal_scale)
        pk = case.packing
        self.qmap = qmap = QMap(case.system)
        q = qmap.q_of(start)
        W, lateral = qmap.loads_and_laterals(q)
        n, n_lat = pk.n_grains, len(lateral)
        # the ghost grain n stands in for a missing upper-right neighbour below the top row
        upper_right = np.where((qmap.upper_right < 0) & (pk.layer_of > 0), n, qmap.upper_right)
        is_movable = np.isnan(qmap.q_fixed) & _carries_load(case, setup.hull)
        movable = np.flatnonzero(is_movable).astype(np.int64)
        # p2 = 0 and F/p1 <= sqrt3/2: the q are free on [0, 1], so no lateral is checked;
        # every refresh verifies it
        check_laterals = not (case.p2 == 0 and case.F <= SQRT3 / 2 * case.p1)
        self.state_arrays = _State(np.append(q, 0.0), np.append(W, 0.0), lateral, np.zeros(4, np.int64))
        layer_of, column_of = pk.layer_of.astype(np.int64), pk.column_of.astype(np.int64)
        if proposal_rule == "curvature":
            q_ref = qmap.q_of(setup.hull.interior)
            W_ref, _ = qmap.loads_and_laterals(q_ref)
            kappa = np.zeros(n)
            kappa[movable] = _conditional_curvature(np.append(q_ref, 0.0), np.append(W_ref, 0.0), movable,
                                                    qmap.row_start, qmap.upper_left, upper_right, layer_of,
                                                    column_of)
            width = np.sqrt(kappa)
        else:
            width = np.sqrt(_cone_sizes(pk, is_movable).astype(float))
        with np.errstate(divide="ignore"):
            step = proposal_scale / width
        self.tables = _Tables(qmap.top_load, float(case.p1), qmap.row_start, qmap.upper_left, upper_right,
                              layer_of, column_of, movable, check_laterals, float(max(case.p1, case.p2, case.F)),
                              np.where(step < 1.0, step, np.inf))
        self.scratch = _Scratch(np.zeros(n + 1), np.empty(n_lat), np.zeros(pk.N + 1, np.int64),
                                np.zeros(pk.N + 1, np.int64), np.zeros(pk.N + 1))
        self.case = case
        self.stop = np.zeros(1, np.uint8) if stop is None else stop
        self.max_drift = 0.0
        self.work_per_sweep = movable.size * pk.N
        self.extra = {"proposal_scale": proposal_scale, "proposal_rule": proposal_rule,
                      "random_walk_grains": int((self.tables.step[movable] < 1.0).sum())}

    def sweep(self, n_sweeps, batch_size, batch_sum, sum_sq):
        s = self.state_arrays
        if self.tables.movable.size == 0:
            accumulate_frozen(s.W[:-1], n_sweeps, batch_size, batch_sum, sum_sq)
            return
        checked = s.lateral if self.tables.check_laterals else None
        drift = _run_sweeps(n_sweeps, batch_size, s, checked, self.tables, self.scratch, batch_sum, sum_sq,
                            self.stop)
        self.max_drift = max(self.max_drift, drift)
        if s.lateral.min() < -BALANCE_TOLERANCE * self.tables.scale or s.counts[3]:
            raise SamplerInvariantError(f"metropolis: a lateral force went negative in {self.case.describe()}")

    def tally(self):
        counts = self.state_arrays.counts
        return int(counts[0]), int(counts[1] + counts[2]), int(counts[1])

    def state(self):
        return self.qmap.forces(self.state_arrays.q[:-1])
