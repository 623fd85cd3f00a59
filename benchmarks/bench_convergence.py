"""Convergence benchmark: the worst grain's R-hat and bulk ESS, and its FOM per CPU second,
for each hit-and-run direction ingredient (and the paper's Metropolis at p2 = 0).

Run by hand:  .venv/bin/python benchmarks/bench_convergence.py [--sweeps 16384] [--chains 4]
Every variant runs the same chains (dispersed starts, burn-in, 1024 batches) side by side
in one run, so the ratios compare like with like on a noisy machine. FOM of the worst grain:
min over grains of bulk ESS / CPU seconds of all chains; "x first" is the ratio to the first
variant of the same case.
"""
from __future__ import annotations

import argparse
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _record import write_record

from hexresponse.case import Case
from hexresponse.samplers import directions, dispersed_start, prepare, run_chain
from hexresponse.statistics import converged, summarise

PRESSURE = Case.build(20, 1.0, 1.0, 10.0)
P2_ZERO = Case.build(40, 2.0, 0.0, 1.0)
# name: (case, sampler, direction options, strip widths)
VARIANTS = {
    "hitandrun, no strip modes": (PRESSURE, "hitandrun", {"with_strip_modes": False}, None),
    "+ strips width 3": (PRESSURE, "hitandrun", {}, ((3, 1),)),
    "+ strips width 3, 8": (PRESSURE, "hitandrun", {}, ((3, 1), (8, 3))),
    "+ strips width 3, 8, 16 (default)": (PRESSURE, "hitandrun", {}, None),
    "metropolis, uniform q (the paper's)": (P2_ZERO, "metropolis", {"proposal_scale": float("inf")}, None),
    "metropolis, random walk near apex": (P2_ZERO, "metropolis", {}, None),
    "metropolis, random walk, scale 1.2": (P2_ZERO, "metropolis", {"proposal_scale": 1.2}, None),
    "metropolis, random walk, scale 5": (P2_ZERO, "metropolis", {"proposal_scale": 5.0}, None),
}


def _chain(args):
    name, chain, sweeps, burn_in = args
    case, sampler, options, widths = VARIANTS[name]
    if widths is not None:
        directions.STRIP_WIDTHS = widths
    setup = prepare(case, sampler, options)
    start = dispersed_start(case, setup.hull, 1, chain)
    return run_chain(case, sampler, sweeps, burn_in, 1024, 1, chain, start=start, setup=setup, options=options)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sweeps", type=int, default=16384)
    parser.add_argument("--burn-in", type=int, default=4000)
    parser.add_argument("--chains", type=int, default=4)
    parser.add_argument("--only", default="", help="run the variants whose name contains this")
    args = parser.parse_args()
    print(f"{'variant':<36} {'us/sweep':>8} {'rhat_max':>8} {'ess_bulk':>8} {'worst (i, j)':>12} "
          f"{'FOM worst':>9} {'x first':>7}")
    first, table = {}, []
    for name, (case, *_rest) in VARIANTS.items():
        if args.only not in name:
            continue
        with ProcessPoolExecutor(2) as pool:
            results = list(pool.map(_chain, [(name, c, args.sweeps, args.burn_in) for c in range(args.chains)]))
        s = summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                      results[0].batch_size)
        verdict = converged(s)
        cpu = sum(r.cpu_seconds for r in results)
        fom = verdict.ess_bulk_min / cpu
        first.setdefault(case.name, fom)
        pk = case.packing
        g = verdict.ess_worst
        print(f"{name:<36} {1e6 * cpu / (args.chains * args.sweeps):8.0f} {verdict.rhat_max:8.3f} "
              f"{verdict.ess_bulk_min:8.0f} {str((int(pk.layer_of[g]), int(pk.column_of[g]))):>12} {fom:9.2f} "
              f"{fom / first[case.name]:7.2f}", flush=True)
        table.append([case.describe(), name, round(1e6 * cpu / (args.chains * args.sweeps)), round(verdict.rhat_max, 3),
                      round(verdict.ess_bulk_min), f"({int(pk.layer_of[g])}, {int(pk.column_of[g])})", round(fom, 2),
                      round(fom / first[case.name], 2)])
    write_record("convergence_ingredients", ["case", "variant", "us/sweep", "R-hat max", "bulk ESS (worst)",
                                             "worst grain", "FOM worst", "x first"], table,
                 f"Each direction ingredient's worst grain, {args.chains} chains of {args.burn_in} + {args.sweeps} "
                 "sweeps from dispersed starts, side by side; FOM = the worst grain's bulk ESS per CPU second")
    return 0


if __name__ == "__main__":
    sys.exit(main())
