"""The billiard's thin-row shortening, against hit-and-run as an earlier commit has it, by the
worst grain, side by side in one run.

Run by hand:  .venv/bin/python benchmarks/bench_flow_width.py [--against REV] [--sweeps 8192]
Cases: p2 = 0 (p1 = 2, F = 1) with the rigid and the piston wall at N = 10 and 20, and a thin
slab, p1 = F = 1, p2 = 1e-3, at N = 10. For each, 4 chains start at dispersed points, burn in
for 2048 sweeps and run `sweeps` more in 1024 batches, with today's `HitAndRunEngine` and with
the one of REV (its module imported beside today's, so everything else is today's). Prints the
worst grain's R-hat, bulk ESS and tau = C x sweeps / ESS, the CPU per sweep, the flow's
reflections per sweep and the CPU seconds per independent sample of the worst grain (tau x CPU
per sweep). Writes benchmarks/records/flow_width.json.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np
from _record import write_record
from _revision import sampler_module

from hexresponse.case import Case, SeedStage
from hexresponse.samplers import chains, dispersed_start, prepare, run_chain
from hexresponse.statistics import converged, summarise

CASES = [(10, 2.0, 0.0, 1.0, "rigid"), (10, 2.0, 0.0, 1.0, "piston"), (20, 2.0, 0.0, 1.0, "piston"),
         (20, 2.0, 0.0, 1.0, "rigid"), (10, 1.0, 1e-3, 1.0, "rigid")]
SEED = 3


def _measure(case: Case, engine, sweeps: int) -> list:
    chains.ENGINES["hitandrun"] = engine
    setup = prepare(case, "hitandrun")
    results = []
    for c in range(4):
        start = dispersed_start(case, setup.hull, SEED, c)
        burnt = run_chain(case, "hitandrun", 2048, 0, 32, SEED, c, start=start, setup=setup)
        results.append(run_chain(case, "hitandrun", sweeps, 0, 1024, SEED, c, start=burnt.state, setup=setup,
                                 stage=SeedStage.CONTINUATION))
    s = summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                  results[0].batch_size)
    v = converged(s)
    pk = case.packing
    cpu = sum(r.cpu_seconds for r in results)
    tau = 4 * sweeps / v.ess_bulk_min
    us = 1e6 * cpu / (4 * sweeps)
    reflections = sum(r.extra.get("flow_reflections", 0) for r in results) / (4 * sweeps)
    return [round(v.rhat_max, 4), round(v.ess_bulk_min), f"({int(pk.layer_of[v.ess_worst])}, "
            f"{int(pk.column_of[v.ess_worst])})", round(tau, 1), round(us), round(reflections, 1),
            float(f"{tau * us * 1e-6:.3g}")]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--against", default="2efa410", help="the earlier commit (default: shortening at p2 = 0)")
    parser.add_argument("--sweeps", type=int, default=8192)
    args = parser.parse_args()
    engines = {f"hitandrun at {args.against}": sampler_module("hitandrun", args.against).HitAndRunEngine,
               "hitandrun today": sampler_module("hitandrun", None).HitAndRunEngine}
    rows = []
    for N, p1, p2, F, wall in CASES:
        case = Case.build(N, p1, p2, F, right_wall=wall)
        for name, engine in engines.items():
            rows.append([f"N = {N}, p1 = {p1:g}, p2 = {p2:g}, F = {F:g}, {wall}", name,
                         *_measure(case, engine, args.sweeps)])
            print(" | ".join(map(str, rows[-1])), flush=True)
    write_record("flow_width", ["case", "engine", "R-hat max", "bulk ESS min", "at", "tau (sweeps)", "us/sweep",
                                "reflections per sweep", "CPU s per independent sample"], rows,
                 f"The billiard's thin-row shortening: hit-and-run today against {args.against}, 4 chains x 2048 + "
                 f"{args.sweeps} sweeps from dispersed starts, by the worst grain")
    return 0


if __name__ == "__main__":
    sys.exit(main())
