"""Friction at p2 = 0 with mu = 1: the slow mode, and two moves measured against it.

Run by hand:  .venv/bin/python benchmarks/bench_friction_tail.py [--N 10] [--sweeps 2048]
                  [--moves 0 8] [--step 0.05]

Above tan 30 degrees the top row carries the overload sideways through the tangential forces of
its horizontal contacts, and the load it passes on decays geometrically along the row: the
grains of a chain's row-0 tail hold loads of 1e-4 to 4e-2, and a chain that holds a lower tail
holds it lower on every grain of it. The pipeline mixes it with the billiard flow up to
`cost.SIDEWAYS_FLOW_LAYERS` (benchmarks/bench_friction.py measures that); this script measures
two moves against it on the chords alone (the default set at p2 = 0 without its flow: the
exchanges, the wall group twice per sweep), 4 chains from dispersed starts:

- the grains whose chain means differ most, in units of their within-chain standard deviation
  (the record's `slow_grains`: layer, column from the overload, mean W, that ratio);
- the chord of the trade of two rows' right-wall reactions, R_0 - R_1 (the exchange modes' target,
  projected onto the null space over the whole packing), through the chains' states, in units
  of R_0's within-chain standard deviation: as the code builds it (the Euclidean projection) and
  in the metric of each force's typical size (a short run's mean |n| and |t| per contact), which
  keeps the trade off the forces that sit near zero (`trade_chords`);
- the row-0 tail rescaling, a generalized Gibbs move (Liu and Sabatti 2000) that no code of the
  pipeline has: for a side and a cut at distance c from the overload, the coordinates S (the
  tangential forces of row 0's horizontal contacts beyond c, and the normal and tangential
  forces of its grains' lower contacts there) are multiplied by e^s, and the other forces take
  up the imbalance linearly, in that same metric. The map is a group action in s with Jacobian
  e^(s d), d the dimension of S's span on the polytope, so a symmetric proposal s is accepted
  with min(1, e^(s d)) where the state stays feasible: exact, whatever S is. The table's rows
  are moves per sweep (0 is the chords alone), with the worst grain's R-hat, bulk ESS
  and the FOM = ESS per CPU second; the moves run in Python, so their cost is an upper bound.
"""
from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import scipy.sparse as sp
from _record import write_record

from hexresponse.case import Case
from hexresponse.samplers import dispersed_start, prepare
from hexresponse.samplers.base import seed_kernel_rng
from hexresponse.samplers.directions import NO_FLOW, _normal_tangential_basis, _project_on_null_space
from hexresponse.samplers.hitandrun import HitAndRunEngine
from hexresponse.statistics import converged, summarise

CUTS = (0.0, 2.0, 4.0, 6.0)   # distances from the overload's column where a tail starts, in diameters
TYPICAL_SWEEPS = 2000


def _engine(case: Case, setup, start, chain: int) -> HitAndRunEngine:
    engine = HitAndRunEngine(case, setup, start)
    seed_kernel_rng(case, 1, chain, 1)
    return engine


def _typical(case: Case, setup, to_nt: np.ndarray) -> np.ndarray:
    """The mean |n| and |t| (and reaction) of each reduced coordinate over a short chain from the
    hull's interior point: the size of each force, which is what the metric needs."""
    engine = _engine(case, setup, setup.hull.interior, 0)
    n_grains = case.system.packing.n_grains
    scratch = np.zeros((1, n_grains)), np.zeros(n_grains)
    engine.sweep(TYPICAL_SWEEPS // 5, 0, *scratch)
    total = np.zeros(len(engine.f))
    for _ in range(TYPICAL_SWEEPS):
        engine.sweep(1, 0, *scratch)
        total += np.abs(to_nt @ engine.f)
    return total / TYPICAL_SWEEPS


def _weighted_projection(A: np.ndarray, weight: np.ndarray, vector: np.ndarray) -> np.ndarray:
    """The self-stress v (A v = 0) nearest to `vector` in the metric sum (v_i / weight_i)^2: in
    u = v / weight the metric is Euclidean, so the pipeline's projection of weight * vector there."""
    return weight * _project_on_null_space(sp.csr_matrix(A * weight), weight * vector)


def _tail_moves(case: Case, pos: np.ndarray, A_nt: np.ndarray, typical: np.ndarray, cuts) -> list:
    """(S, L, G, d) for each side and cut: the tail coordinates, the rest, the linear compensation
    (A_L G = A_S on the rows that hold L) and the dimension of S's span on the polytope."""
    system, pk = case.system, case.system.packing
    reduced = np.full(system.n_vars, -1)
    reduced[pos] = np.arange(len(pos))
    pairs = system.contact_variables(np.arange(system.n_contacts))   # the a index holds n, c's holds t
    in_row0, x = np.zeros(len(pos), bool), np.zeros(len(pos))
    for c, (g1, g2) in enumerate(pk.contacts):
        n, t = reduced[pairs[c]]
        layers = (pk.layer_of[g1], pk.layer_of[g2])
        if n < 0 or t < 0 or min(layers) > 0:
            continue
        x[[n, t]] = 0.5 * (pk.X[g1] + pk.X[g2]) - pk.X0
        in_row0[t] = True
        in_row0[n] |= max(layers) == 1   # a lower contact: its normal force too
    moves = []
    for side in (1, -1):
        for cut in cuts:
            S = np.flatnonzero(in_row0 & (side * x > cut))
            L = np.setdiff1d(np.arange(len(pos)), S)
            only_S = (np.abs(A_nt[:, L]).sum(axis=1) == 0) & (np.abs(A_nt[:, S]).sum(axis=1) > 0)
            if np.abs(system.b[only_S]).max(initial=0.0) > 0:
                continue   # a loaded grain whose every force would scale
            weight = np.maximum(typical[L], 1e-9)
            mixed = A_nt[~only_S]
            G = weight[:, None] * np.linalg.lstsq(mixed[:, L] * weight, mixed[:, S], rcond=None)[0]
            if np.abs(mixed[:, L] @ G - mixed[:, S]).max() > 1e-9:
                continue
            dim = len(S) - (np.linalg.matrix_rank(A_nt[only_S][:, S]) if only_S.any() else 0)
            moves.append((S, L, G, dim))
    return moves


def _chains(case: Case, setup, to_nt, from_nt, moves, n_moves: int, step: float, sweeps: int, chains: int):
    """Run the chains; per sweep, `n_moves` tail moves after the default sweep. Returns the summary,
    CPU seconds, the acceptance and every 16th state of each chain (reduced variables)."""
    system = case.system
    W_map = system.W_map[:, np.flatnonzero(setup.hull.positive)].toarray()
    rng = np.random.default_rng(0)
    n_grains = system.packing.n_grains
    scratch = np.zeros((1, n_grains)), np.zeros(n_grains)
    n_batches, accepted, proposed = 32, 0, 0
    batch = sweeps // n_batches
    means, variances, states = [], [], []
    cpu0 = time.process_time()
    for chain in range(chains):
        engine = _engine(case, setup, dispersed_start(case, setup.hull, 1, chain), chain)
        W, kept = [], []
        for sweep in range(sweeps + sweeps // 10):
            engine.sweep(1, 0, *scratch)
            if n_moves:
                y = to_nt @ engine.f
                for _ in range(n_moves):
                    S, L, G, dim = moves[rng.integers(len(moves))]
                    s = step * rng.standard_normal()
                    proposed += 1
                    if np.log(rng.random()) >= s * dim:
                        continue
                    change = y[S] * np.expm1(s)
                    trial = y.copy()
                    trial[S] += change
                    trial[L] -= G @ change
                    if (from_nt @ trial).min() < 0:
                        continue
                    y, accepted = trial, accepted + 1
                engine.f[:] = from_nt @ y
            if sweep >= sweeps // 10:
                W.append(W_map @ engine.f)
                if sweep % 16 == 0:
                    kept.append(engine.f.copy())
        W = np.array(W)
        means.append(W[:n_batches * batch].reshape(n_batches, batch, -1).mean(axis=1))
        variances.append(W.var(axis=0))
        states.append(np.array(kept))
    cpu = time.process_time() - cpu0
    summary = summarise(np.stack(means), np.stack(variances), batch)
    return summary, cpu, accepted / max(proposed, 1), np.stack(states)


def _trade_chords(case: Case, pos, A, typical_x, states) -> dict:
    names = [case.system.variable_names[p] for p in pos]
    top, bottom = names.index("right wall on row 0"), names.index("right wall on row 1")
    spread = states[..., top].std(axis=1).mean()
    trade = np.zeros(len(pos))
    trade[[top, bottom]] = 1.0, -1.0
    out = {}
    for label, weight in (("euclidean", np.ones(len(pos))), ("typical size", np.maximum(typical_x, 1e-9))):
        v = _weighted_projection(A, weight, trade)
        lengths = []
        for x in states.reshape(-1, len(pos)):
            with np.errstate(divide="ignore"):
                t = -x / v
            lengths.append(np.min(np.where(v < 0, t, np.inf)) - np.max(np.where(v > 0, t, -np.inf)))
        out[label] = round(float(np.median(lengths) / spread), 4)
    return out


def _slow_grains(case: Case, pos, states, count: int = 6) -> list:
    """The `count` grains whose chain means of W differ most, in units of their within-chain
    standard deviation: [layer, distance from the overload's column, mean W, that ratio]."""
    pk = case.system.packing
    W = states @ case.system.W_map[:, pos].toarray().T
    ratio = W.mean(axis=1).std(axis=0) / np.maximum(W.std(axis=1).mean(axis=0), 1e-300)
    return [[int(pk.layer_of[g]), round(float(pk.X[g] - pk.X0), 1), float(f"{W[..., g].mean():.3g}"),
             round(float(ratio[g]), 2)] for g in np.argsort(-ratio)[:count]]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--N", type=int, default=10)
    parser.add_argument("--sweeps", type=int, default=2048)
    parser.add_argument("--chains", type=int, default=4)
    parser.add_argument("--moves", nargs="+", type=int, default=[0, 8], help="tail moves per sweep")
    parser.add_argument("--cuts", nargs="+", type=float, default=list(CUTS),
                        help="where the tails start, in diameters from the overload's column")
    parser.add_argument("--step", type=float, default=0.05, help="the proposal's standard deviation in s")
    args = parser.parse_args()
    case = Case.build(args.N, 2.0, 0.0, 1.0, mu=1.0).in_units()
    setup = prepare(case, "hitandrun", {"flow": NO_FLOW})
    pos = np.flatnonzero(setup.hull.positive)
    from_nt = _normal_tangential_basis(case.system, pos).toarray()
    to_nt = np.linalg.inv(from_nt)
    A = case.system.A[:, pos].toarray()
    typical = _typical(case, setup, to_nt)
    moves = _tail_moves(case, pos, A @ from_nt, typical, args.cuts)
    print(f"N = {args.N}, mu = 1, p2 = 0: {len(moves)} tail moves, |S| from {min(len(m[0]) for m in moves)} "
          f"to {max(len(m[0]) for m in moves)}")
    table, extra = [], {}
    for n_moves in args.moves:
        summary, cpu, acceptance, states = _chains(case, setup, to_nt, from_nt, moves, n_moves, args.step,
                                                   args.sweeps, args.chains)
        verdict = converged(summary)
        row = [n_moves, round(1e6 * cpu / (args.chains * args.sweeps)), round(acceptance, 3),
               round(verdict.rhat_max, 4), round(verdict.ess_bulk_min), round(verdict.ess_bulk_min / cpu, 2)]
        print(row, flush=True)
        table.append(row)
        if n_moves == 0:
            extra["trade_chords"] = _trade_chords(case, pos, A, np.abs(from_nt) @ typical, states)
        extra.setdefault("slow_grains", {})[str(n_moves)] = _slow_grains(case, pos, states)
        print(extra)
    write_record(f"friction_tail_N{args.N}", ["tail moves per sweep", "us/sweep", "acceptance", "R-hat max",
                                              "ESS min", "FOM"], table,
                 f"Friction at N = {args.N}, mu = 1, p2 = 0: the frictional chords (no flow) with the row-0 tail "
                 f"rescaling added, {args.chains} chains x {args.sweeps} sweeps from dispersed starts, step "
                 f"{args.step}; FOM = the worst grain's bulk ESS per CPU second", **extra)
    return 0


if __name__ == "__main__":
    sys.exit(main())
