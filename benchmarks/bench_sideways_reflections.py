"""The frictional flow at p2 = 0 above tan 30 degrees: its reflections and its cost against N.

Run by hand:  .venv/bin/python benchmarks/bench_sideways_reflections.py [--N 4 6 8 10 12 14]
                  [--mu 1 1000] [--sweeps 4] [--min-seconds 2] [--add]

The load that row 0 carries sideways decays along the row, and the billiard flow reflects off
those small forces. For each N (p1 = 2, F = 1, the rigid wall) one chain of the default set
(the exchanges and the flow) runs `sweeps` sweeps after as many of burn-in from a dispersed
start, or more where `cost.estimate` puts them under `min_seconds` (so that a chain's fixed
cost, its first call and, at mu = 1000, its pull-backs onto A f = b, stays small), and the
record gives, per mu, the reflections per sweep, per contact (reduced variable) per unit flow
time beside `billiard.reflection_rate`, and the CPU seconds per sweep beside `cost.estimate`'s
budget with the flow on: what `cost.sliding_reflection_rate` and the sweep's budget rest on.
The flow runs here past SIDEWAYS_FLOW_LAYERS, where the pipeline would not run it. With --add
the record keeps its rows of other (mu, N).
"""
from __future__ import annotations

import argparse
import math
import sys
import time

from _record import with_recorded_rows, write_record

from hexresponse.case import Case
from hexresponse.cost import estimate
from hexresponse.samplers import directions, dispersed_start, prepare, run_chain
from hexresponse.samplers.billiard import reflection_rate


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--N", nargs="+", type=int, default=[4, 6, 8, 10, 12, 14])
    parser.add_argument("--mu", nargs="+", type=float, default=[1.0, 1000.0])
    parser.add_argument("--sweeps", type=int, default=4, help="the fewest sweeps a chain runs")
    parser.add_argument("--min-seconds", type=float, default=2.0,
                        help="the CPU seconds a chain runs at least, estimated")
    parser.add_argument("--add", action="store_true", help="keep the record's rows of other (mu, N)")
    args = parser.parse_args()
    flowing = {"flow": directions.WALL_FLOW}   # past SIDEWAYS_FLOW_LAYERS too
    warm = Case.build(2, 2.0, 0.0, 1.0, mu=args.mu[0])   # numba's compilation out of the first row
    run_chain(warm, "hitandrun", 1, 1, 1, 1, 0, setup=prepare(warm, "hitandrun", flowing))
    table = []
    for mu, N in ((mu, N) for mu in args.mu for N in args.N):
        case = Case.build(N, 2.0, 0.0, 1.0, mu=mu)
        setup = prepare(case, "hitandrun", flowing)
        # the budget with the flow on, as here, past SIDEWAYS_FLOW_LAYERS too
        budget = estimate(case, "hitandrun", 1, 1, 1, sideways_flow_layers=N).sweep_seconds
        sweeps = max(args.sweeps, math.ceil(args.min_seconds / (2 * budget)))
        cpu0 = time.process_time()
        result = run_chain(case, "hitandrun", sweeps, sweeps, sweeps, 1, 0,
                           start=dispersed_start(case, setup.hull, 1, 0), setup=setup)
        seconds = (time.process_time() - cpu0) / (2 * sweeps)
        n_vars = int(setup.hull.positive.sum())
        per_sweep = result.extra["flow_reflections"] / (2 * sweeps)
        rate = per_sweep / (n_vars * setup.directions.flow[0])
        row = [mu, N, n_vars, 2 * sweeps, round(per_sweep), round(rate, 1), round(reflection_rate(0.0, N, mu), 1),
               round(seconds, 4), float(f"{budget:.3g}")]
        print(row, flush=True)
        table.append(row)
    if args.add:
        table = sorted(with_recorded_rows("sideways_reflections", table, 2), key=lambda row: (row[0], row[1]))
    write_record("sideways_reflections", ["mu", "N", "forces", "sweeps", "reflections per sweep",
                                          "per force per unit time", "reflection_rate", "CPU s per sweep",
                                          "cost.estimate s per sweep"],
                 table, "The frictional flow at p2 = 0 (p1 = 2, F = 1, rigid wall): one chain per N "
                 "from a dispersed start, its sweeps half burn-in, the flow on past cost.SIDEWAYS_FLOW_LAYERS too; "
                 "the model columns are billiard.reflection_rate and cost.estimate's budget with the flow on")
    return 0


if __name__ == "__main__":
    sys.exit(main())
