"""The billiard flow's velocity persistence, side by side, on one frictional case.

Run by hand:  .venv/bin/python benchmarks/bench_flow_persistence.py [--N 20] [--mu 1000]
                  [--regime "p2 = 0"] [--sweeps 16384] [--persistence 0.99 0.999] [--setup FILE]
Each sweep's flow refreshes its velocity partially, u -> rho u + sqrt(1 - rho^2) xi
(`samplers.billiard`); the flow time per sweep stays the default one. For each rho it runs 4
chains of `sweeps` sweeps (an eighth more as burn-in) from dispersed starts, every variant's
chains interleaved over two processes, so that the machine's noise falls on all alike. It prints
and records, per rho: CPU ms per sweep, the worst grain's R-hat and bulk ESS, the largest
standard error of W, and the figures of merit of the worst grain, bulk ESS per CPU second and
1 / (error^2 x CPU seconds). The setup is built once and read by the workers from a file;
--setup reads the case's stored one (a run's results/chains/<case>/setup.npz) instead of building
it: above tan 30 degrees at p2 = 0 the hull's linear programs take minutes. The record is flow_persistence_N<N>_mu<mu>.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from functools import lru_cache
from pathlib import Path

import numpy as np
from _record import write_record
from _regimes import REGIMES

from hexresponse.case import Case
from hexresponse.samplers import dispersed_start, load_setup, prepare, run_chain, save_setup
from hexresponse.statistics import converged, summarise

CHAINS = 4


@lru_cache(maxsize=1)
def _stored_setup(case: Case, path: str):
    """The setup at `path`, read once per worker process."""
    return load_setup(case, path)


def _chain(args):
    """One chain of one variant, in a worker process."""
    case, path, persistence, k, sweeps = args
    setup = _stored_setup(case, path)
    flow = (setup.directions.flow[0], persistence)
    mine = dataclasses.replace(setup, directions=dataclasses.replace(setup.directions, flow=flow))
    start = dispersed_start(case, setup.hull, 1, k)
    r = run_chain(case, "hitandrun", sweeps, sweeps // 8, 256, 1, k, start=start, setup=mine)
    return r.batch_means, r.W_var, r.batch_size, r.cpu_seconds


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--N", type=int, default=20)
    parser.add_argument("--mu", type=float, default=1000.0)
    parser.add_argument("--regime", choices=list(REGIMES), default="p2 = 0")
    parser.add_argument("--sweeps", type=int, default=16384)
    parser.add_argument("--persistence", nargs="+", type=float, default=[0.99, 0.999])
    parser.add_argument("--setup", help="the case's setup.npz from a run, instead of building it")
    args = parser.parse_args()
    case = Case.build(args.N, *REGIMES[args.regime], mu=args.mu)
    with tempfile.TemporaryDirectory() as tmp:
        # built at most once, here; the workers read it from a file
        path = args.setup or str(Path(tmp) / "setup.npz")
        if args.setup:
            flow_time = load_setup(case, path).directions.flow[0]
        else:
            setup = prepare(case, "hitandrun")
            save_setup(setup, path)
            flow_time = setup.directions.flow[0]
        if flow_time <= 0:
            parser.error(f"{case.describe()}: its chains run no flow, so persistence does nothing")
        print(f"{case.describe()}: {CHAINS} chains x {args.sweeps} sweeps per rho, flow time {flow_time:g}",
              flush=True)
        jobs = [(case, path, rho, k, args.sweeps) for k in range(CHAINS) for rho in args.persistence]
        with ProcessPoolExecutor(2) as pool:
            done = dict(zip([(rho, k) for _, _, rho, k, _ in jobs], pool.map(_chain, jobs)))
    table = []
    for rho in args.persistence:
        runs = [done[(rho, k)] for k in range(CHAINS)]
        cpu = sum(r[3] for r in runs)
        summary = summarise(np.stack([r[0] for r in runs]), np.stack([r[1] for r in runs]), runs[0][2])
        verdict = converged(summary)
        err = float(summary.err[summary.informative].max())
        row = [rho, round(1e3 * cpu / (CHAINS * args.sweeps), 2), round(verdict.rhat_max, 4),
               round(verdict.ess_bulk_min), float(f"{err:.3g}"), round(verdict.ess_bulk_min / cpu, 3),
               float(f"{1 / (err ** 2 * cpu):.4g}")]
        print(row, flush=True)
        table.append(row)
    name = f"flow_persistence_N{args.N}_mu{args.mu:g}"
    write_record(name, ["persistence", "ms/sweep", "R-hat max", "bulk ESS min", "W error max",
                        "ESS per CPU s", "1/(err^2 CPU s)"], table,
                 f"The billiard flow's velocity persistence rho at flow time {flow_time:g}, {case.describe()}: "
                 f"{CHAINS} chains x {args.sweeps} sweeps per rho from dispersed starts, interleaved over two "
                 "processes; the worst grain's figures of merit")
    return 0


if __name__ == "__main__":
    sys.exit(main())
