"""The limit p2 -> 0+: G on the edge and at the centre of the bottom layer against the top pressure.

Run by hand:  .venv/bin/python benchmarks/p2_limit.py [--sweeps 16384] [--chains 4] [--jobs 2]
For N = 5 and 10, both walls, p1 = 1 and F = 1, and p2 from 1 down to 1e-9 and p2 = 0, it runs
`chains` chains from dispersed starts (a pilot of a tenth of the sweeps first), merges them as
the pipeline does, and writes benchmarks/records/p2_limit.json: per case the edge G (the
outermost grain of the load's cone in layer N, X - X0 = N/2) and the centre G (the grain nearest
the load's column), with their errors, the worst grain's R-hat and bulk ESS, and the CPU seconds
of the chains. The rigid wall takes metropolis at every p2: its q-coordinates have no scale, so
a thin slab (p2 << p1) costs it nothing, where hit-and-run's chords along the slab are short.
The piston wall has only hit-and-run. docs/model.md ("The limit p2 -> 0+") renders it.
"""
from __future__ import annotations

import argparse
import time
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _record import write_record

from hexresponse.case import Case, SeedStage
from hexresponse.chain_files import sample_chain
from hexresponse.merge import merge_chains
from hexresponse.samplers import default_sampler, dispersed_start, prepare

P2 = [1.0, 0.3, 0.1, 0.03, 1e-2, 1e-3, 1e-4, 1e-6, 1e-9, 0.0]


def _chains(case: Case, sampler: str, sweeps: int, chains: int) -> list:
    setup = prepare(case, sampler)
    out = []
    for chain in range(chains):
        pilot = sample_chain(case, sampler, sweeps // 10, 0, 32, 0, chain, setup=setup,
                             start=dispersed_start(case, setup.hull, 0, chain))
        out.append(sample_chain(case, sampler, sweeps, 0, 128, 0, chain, setup=setup, stage=SeedStage.CONTINUATION,
                                start=pilot["state"].values))
    return out


def measure(N: int, wall: str, p2: float, sweeps: int, chains: int) -> list:
    case = Case.build(N, 1.0, p2, 1.0, right_wall=wall)
    sampler = "metropolis" if wall == "rigid" else default_sampler(case)
    start = time.process_time()
    loaded = _chains(case, sampler, sweeps, chains)
    unloaded = _chains(case.unloaded(), sampler, sweeps, chains) if p2 > 0 else None
    cpu = time.process_time() - start
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the verdict is in the row
        ds = merge_chains(case, loaded, unloaded, warn=False)
    bottom = ds.sel(i=N)
    X = bottom["X"].values - float(ds.attrs["X0"])  # positions from the load's column, in grains
    inside = np.flatnonzero(~np.isnan(bottom["G"].values) & (np.abs(X) <= N / 2 + 1e-9))
    edge = inside[np.argmax(X[inside])]
    centre = inside[np.argmin(np.abs(X[inside]) - 1e-6 * X[inside])]
    G, err = bottom["G"].values, bottom["G_err"].values
    return [N, wall, p2, sampler, round(float(G[edge]), 5), round(float(err[edge]), 5), round(float(G[centre]), 5),
            round(float(err[centre]), 5), round(float(ds.attrs["rhat_max"]), 4),
            round(float(ds.attrs["ess_bulk_min"])), bool(int(ds.attrs["converged"])), round(cpu, 1)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sweeps", type=int, default=16384)
    parser.add_argument("--chains", type=int, default=4)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--N", type=int, nargs="+", default=[5, 10])
    args = parser.parse_args()
    cases = [(N, wall, p2) for N in args.N for wall in ("rigid", "piston") for p2 in P2]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(measure, *zip(*cases), [args.sweeps] * len(cases), [args.chains] * len(cases)))
    for row in rows:
        print(row, flush=True)
    columns = ["N", "wall", "p2", "sampler", "G edge", "err", "G centre", "err", "R-hat max", "bulk ESS min",
               "converged", "CPU s"]
    path = write_record("p2_limit", columns, rows,
                        caption=(f"G(i = N) on the cone's edge and at its centre against p2, p1 = F = 1; "
                                 f"{args.chains} chains of {args.sweeps} sweeps each"),
                        sweeps=args.sweeps, chains=args.chains)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
