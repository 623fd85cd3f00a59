"""Outside peer: hopsy's uniform coordinate hit-and-run against our `hitandrun` on the same polytope.

Run by hand:  make bench-hopsy   (a venv of its own with hopsy; see the README)
The polytope is case (b)'s at N = 10 and 20 (p1 = p2 = 1, F = 10, rigid wall): forces that can
be positive, A f = b, f >= 0. hopsy gets it as an inequality problem with equality constraints,
simplified and rounded by PolyRound (its standard set-up), and takes one sweep = one coordinate
step per dimension of the rounded space. Observable: W on the left lattice direction at layers
5 and 10 (loaded chains only, so both samplers see exactly the same distribution). Errors and
FOM = 1/(err^2 x CPU s) from 4 chains, as in bench_samplers.py.
"""
from __future__ import annotations

import sys
import time
import warnings

import numpy as np

from hexresponse.case import Case
from hexresponse.feasibility import analyse
from hexresponse.samplers import run_chain
from hexresponse.statistics import summarise

CHAINS, BATCHES = 4, 128


def observables(case: Case) -> dict[str, int]:
    pk = case.packing
    return {f"W lattice i={i}": pk.grain_index(i, pk.edge_column(i, "left")) for i in (5, 10) if i <= case.N}


def hopsy_chains(case: Case, sweeps: int):
    import hopsy
    warnings.filterwarnings("ignore")
    hull = analyse(case.system)
    pos = np.flatnonzero(hull.positive)
    A = case.system.A[:, pos].toarray()
    W_map = case.system.W_map[:, pos].toarray()
    t0 = time.process_time()
    problem = hopsy.Problem(-np.eye(len(pos)), np.zeros(len(pos)))
    problem = hopsy.add_equality_constraints(problem, A, case.system.b)
    problem = hopsy.round(problem)
    start = hopsy.compute_chebyshev_center(problem)
    setup = time.process_time() - t0
    dim = problem.A.shape[1]
    batch_means, W_var, cpu = [], [], 0.0
    for chain in range(CHAINS):
        mc = hopsy.MarkovChain(problem, proposal=hopsy.UniformCoordinateHitAndRunProposal, starting_point=start)
        rng = hopsy.RandomNumberGenerator(seed=2026 + chain)
        t0 = time.process_time()
        hopsy.sample(mc, rng, n_samples=sweeps // 10, thinning=dim)          # burn-in
        _, samples = hopsy.sample(mc, rng, n_samples=sweeps, thinning=dim)
        cpu += time.process_time() - t0
        W = samples[0] @ W_map.T
        batch_means.append(W[: sweeps // BATCHES * BATCHES].reshape(BATCHES, -1, W.shape[1]).mean(axis=1))
        W_var.append(W.var(axis=0))
    s = summarise(np.stack(batch_means), np.stack(W_var), sweeps // BATCHES)
    return s, cpu, CHAINS * sweeps * 1.1, setup, dim


def ours(case: Case, sweeps: int):
    results = [run_chain(case, "hitandrun", sweeps, sweeps // 10, BATCHES, 2026, c) for c in range(CHAINS)]
    s = summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                  results[0].batch_size)
    cpu = sum(r.cpu_seconds for r in results)
    return s, cpu, CHAINS * sweeps * 1.1, results[0].extra["setup_cpu_seconds"], None


def main() -> int:
    header = (f"{'case':<30} {'sampler':<16} {'dim':>5} {'setup s':>8} {'us/sweep':>9} {'observable':<15} "
              f"{'W':>8} {'err':>8} {'tau':>8} {'btw/wth':>7} {'FOM':>9} {'x hopsy':>7}")
    print(header)
    print("-" * len(header))
    for N, sweeps in ((10, 4000), (20, 2000)):
        case = Case.build(N, 1.0, 1.0, 10.0)
        reference = {}
        for name, runner in (("hopsy CHRR", hopsy_chains), ("hitandrun (ours)", ours)):
            s, cpu, total_sweeps, setup, dim = runner(case, sweeps)
            for obs, g in observables(case).items():
                fom = 1.0 / (s.err[g] ** 2 * cpu)
                reference.setdefault(obs, fom)
                print(f"N={N} P={case.P} p1=p2=1 F=10 rigid {name:<16} {dim or '':>5} {setup:8.1f} "
                      f"{1e6 * cpu / total_sweeps:9.1f} {obs:<15} {s.mean[g]:8.4f} {s.err[g]:8.4f} {s.tau[g]:8.1f} "
                      f"{s.err_between[g] / s.err_within[g]:7.2f} {fom:9.3g} {fom / reference[obs]:7.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
