"""The billiard flow's velocity persistence, side by side, on one frictional case.

Run by hand:  .venv/bin/python benchmarks/bench_flow_persistence.py [--N 20] [--mu 1000]
                  [--regime "p2 = 0"] [--sweeps 16384] [--persistence 0.99 0.999] [--setup FILE]
Each sweep's flow refreshes its velocity partially, u -> rho u + sqrt(1 - rho^2) xi
(`samplers.billiard`); the flow time per sweep stays the default one. For each rho it runs 4
chains of `sweeps` sweeps from dispersed starts, side by side (`_flow_variants.compare`), and
prints and records, per rho: CPU ms per sweep, the worst grain's R-hat and bulk ESS, the largest
standard error of W, and the figures of merit of the worst grain, bulk ESS per CPU second and
1 / (error^2 x CPU seconds). --setup reads the case's stored setup (a run's
results/chains/<case>/setup.npz) instead of building it. The record is
flow_persistence_N<N>_mu<mu>.
"""
from __future__ import annotations

import argparse
import sys

from _flow_variants import CHAINS, COLUMNS, compare, setup_file
from _record import write_record
from _regimes import REGIMES

from hexresponse.case import Case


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
    with setup_file(case, args.setup) as (path, directions):
        flow_time = directions.flow[0]
        if flow_time <= 0:
            parser.error(f"{case.describe()}: its chains run no flow, so persistence does nothing")
        print(f"{case.describe()}: {CHAINS} chains x {args.sweeps} sweeps per rho, flow time {flow_time:g}",
              flush=True)
        rows = compare(case, path, [({"flow": (flow_time, rho)}, args.sweeps) for rho in args.persistence])
    table = [[rho, *row] for rho, row in zip(args.persistence, rows)]
    for row in table:
        print(row, flush=True)
    write_record(f"flow_persistence_N{args.N}_mu{args.mu:g}", ["persistence", *COLUMNS], table,
                 f"The billiard flow's velocity persistence rho at flow time {flow_time:g}, {case.describe()}: "
                 f"{CHAINS} chains x {args.sweeps} sweeps per rho from dispersed starts, interleaved over two "
                 "processes; the worst grain's figures of merit")
    return 0


if __name__ == "__main__":
    sys.exit(main())
