"""Worst-grain convergence of hit-and-run direction sets on case (b), the walls' slow mode.

Run by hand:  .venv/bin/python benchmarks/bench_wall_mixing.py   (about 2 minutes)
4 chains of 4000 burn-in + 2048 sweeps (the quick preset's lengths) per direction set;
prints the largest split R-hat and smallest batch ESS over every grain, where they sit, and the cost.
"""
from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from hexresponse.case import Case
from hexresponse.samplers import directions, run_chain
from hexresponse.statistics import converged, summarise

CASE = Case.build(20, 1.0, 1.0, 10.0)
VARIANTS = {"wheels + V + dense 1/8": {"with_local_modes": False},
            "wheels + patches + V + dense 1/8": {}}


def _chain(args):
    options, chain = args
    return run_chain(CASE, "hitandrun", 2048, 4000, 128, 2026, chain, options=options)


def main() -> int:
    pk = CASE.packing
    print(f"{'directions':<36} {'rhat_max':>8} {'ess_min':>8} {'worst grain (i, j)':>18} {'us/sweep':>9}")
    for name, options in VARIANTS.items():
        with ProcessPoolExecutor(2) as pool:
            results = list(pool.map(_chain, [(options, c) for c in range(4)]))
        s = summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                      results[0].batch_size)
        verdict = converged(s)
        rhat, ess, g = verdict.rhat_max, verdict.ess_bulk_min, verdict.rhat_worst
        us = 1e6 * sum(r.cpu_seconds for r in results) / sum(r.sweeps + r.burn_in for r in results)
        print(f"{name:<36} {rhat:8.3f} {ess:8.1f} {str((int(pk.layer_of[g]), int(pk.column_of[g]))):>18} {us:9.0f}",
              flush=True)
    print(f"(dense boundary modes: 1/{directions.BOUNDARY_FRACTION} of them per sweep)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
