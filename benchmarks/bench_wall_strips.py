"""Wide wall strips under pressure, side by side: the worst grain, and the load of the left band.

Run by hand:  .venv/bin/python benchmarks/bench_wall_strips.py [--N 80] [--sweeps 2048] [--burn-in 512]
For p1 = p2 = 1, F = 10 at N (rigid wall, P = 2N + 1), hit-and-run with the wall strips of
STRIP_WIDTHS only (3, 8 and 16 grains, as below P = 96) against the default
(`directions.strip_widths`: strips of 32, 64, ... grains join while one spans at most a third
of a row). Each variant runs 4 chains from the same dispersed starts and seeds, burn-in, then the
sweeps in 512 batches, two chains at a time. Printed and recorded per variant: the strip modes,
CPU per sweep, the worst grain's R-hat and bulk ESS and where it sits, and the same for the
load of the left band (the grains of the 8 columns next to the left wall in layers N/4..3N/4):
the slow mode of the wall, which single grains show only in long chains. FOM = the worst
grain's bulk ESS per CPU second of the chains. Writes benchmarks/records/wall_strips.json.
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

# name: the WIDE_STRIP_FRACTION it runs with
VARIANTS = {"strips 3, 8, 16 only": 0.0, "default (wider strips)": directions.WIDE_STRIP_FRACTION}
BAND_COLUMNS = 8
CHAINS = 4
_SETUPS = {}


def _chain(args):
    name, case, chain, sweeps, burn_in = args
    directions.WIDE_STRIP_FRACTION = VARIANTS[name]
    if name not in _SETUPS:           # one setup per variant and worker process
        _SETUPS[name] = prepare(case, "hitandrun")
    setup = _SETUPS[name]
    start = dispersed_start(case, setup.hull, 1, chain)
    result = run_chain(case, "hitandrun", sweeps, burn_in, 512, 1, chain, start=start, setup=setup)
    return result, setup.directions.n_strip


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--N", type=int, default=80)
    parser.add_argument("--sweeps", type=int, default=2048)
    parser.add_argument("--burn-in", type=int, default=512)
    args = parser.parse_args()
    case = Case.build(args.N, 1.0, 1.0, 10.0)
    pk = case.packing
    band = (pk.column_of < BAND_COLUMNS) & (pk.layer_of >= args.N // 4) & (pk.layer_of <= 3 * args.N // 4)
    table, first = [], None
    for name in VARIANTS:
        with ProcessPoolExecutor(2) as pool:
            out = list(pool.map(_chain, [(name, case, c, args.sweeps, args.burn_in) for c in range(CHAINS)]))
        results = [r for r, _ in out]
        batch_means = np.stack([r.batch_means for r in results])
        verdict = converged(summarise(batch_means, np.stack([r.W_var for r in results]), results[0].batch_size))
        # the band's load as one observable: its per-sweep variance is not stored, and ones keep
        # it informative; only R-hat and bulk ESS are read, which come from the batch means
        load = summarise(batch_means[:, :, band].sum(axis=2, keepdims=True), np.ones((CHAINS, 1)),
                         results[0].batch_size)
        cpu = sum(r.cpu_seconds for r in results)
        fom = verdict.ess_bulk_min / cpu
        first = first or fom
        g = verdict.ess_worst
        row = [name, out[0][1], round(1e3 * cpu / (CHAINS * args.sweeps), 1), round(verdict.rhat_max, 4),
               round(verdict.ess_bulk_min, 1), f"({int(pk.layer_of[g])}, {int(pk.column_of[g])})",
               round(float(load.rhat[0]), 4), round(float(load.ess_bulk[0]), 1), round(fom, 3), round(fom / first, 2)]
        print(row, flush=True)
        table.append(row)
    caption = (f"Hit-and-run at N = {args.N}, p1 = p2 = 1, F = 10, with and without the wider wall strips: "
               f"{CHAINS} chains of {args.burn_in} + {args.sweeps} sweeps from the same dispersed starts, side by "
               f"side; the band is the left {BAND_COLUMNS} columns in layers N/4..3N/4, its load the sum of their "
               "W; FOM = the worst grain's bulk ESS per CPU second")
    write_record("wall_strips", ["variant", "strip modes", "CPU ms per sweep", "R-hat max", "bulk ESS (worst grain)",
                                 "worst grain (i, j)", "band R-hat", "band bulk ESS", "FOM", "x first"], table,
                 caption)
    return 0


if __name__ == "__main__":
    sys.exit(main())
