"""Scaling benchmark: setup CPU seconds and peak memory, and CPU microseconds per sweep,
against N, for the paper's Metropolis (p2 = 0) and hit-and-run (under pressure).

Run by hand:  .venv/bin/python benchmarks/bench_scale.py [--N 10 20 40 80] [--sweeps 200]
Each (case, sampler) runs in a fresh process (so its peak resident memory is its own), one
after the other. The numbers calibrate `hexresponse.cost` (docs/performance.md, "Scale").
"""
from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

CASES = {"metropolis": (2.0, 0.0, 1.0), "hitandrun": (1.0, 1.0, 10.0)}


def _measure(N: int, sampler: str, sweeps: int) -> dict:
    from hexresponse.case import Case
    from hexresponse.samplers import prepare, run_chain
    p1, p2, F = CASES[sampler]
    case = Case.build(N, p1, p2, F)
    cpu0 = time.process_time()
    setup = prepare(case, sampler)
    setup_cpu = time.process_time() - cpu0
    setup_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    run_chain(case, sampler, 32, 8, 32, 1, 0, setup=setup)  # compile
    result = run_chain(case, sampler, sweeps, 0, 32, 1, 0, setup=setup)
    shares = ""
    if setup.directions is not None:  # each direction class's share of a sweep's work (entries touched)
        d = setup.directions
        bounds, moves = d.groups()
        work = [(d.indptr[bounds[k + 1]] - d.indptr[bounds[k]]) / max(bounds[k + 1] - bounds[k], 1) * moves[k]
                for k in range(len(moves))]
        shares = " ".join(f"{name} {w / sum(work):.0%}" for name, w in
                          zip(("wheels", "patches", "V", "strips", "boundary"), work))
    return {"N": N, "sampler": sampler, "grains": case.packing.n_grains, "setup_cpu": setup_cpu, "shares": shares,
            "setup_mb": setup_mb, "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "us_per_sweep": 1e6 * result.cpu_seconds / result.sweeps,
            "work_per_sweep": result.extra["work_per_sweep"]}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--N", type=int, nargs="+", default=[10, 20, 40, 80])
    parser.add_argument("--samplers", nargs="+", default=list(CASES))
    parser.add_argument("--sweeps", type=int, default=256)
    parser.add_argument("--one", nargs=2, help=argparse.SUPPRESS)  # internal: N sampler
    args = parser.parse_args()
    if args.one:
        print(json.dumps(_measure(int(args.one[0]), args.one[1], args.sweeps)))
        return 0
    print(f"{'sampler':<11} {'N':>4} {'grains':>7} {'setup s':>8} {'setup MB':>8} {'peak MB':>8} "
          f"{'us/sweep':>9} {'work/sweep':>10}  work by direction class")
    for sampler in args.samplers:
        for N in args.N:
            out = subprocess.run([sys.executable, __file__, "--one", str(N), sampler, "--sweeps", str(args.sweeps)],
                                 capture_output=True, text=True)
            if out.returncode:
                print(f"{sampler:<11} {N:>4} failed: {out.stderr.strip().splitlines()[-1:]}")
                continue
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{sampler:<11} {N:>4} {r['grains']:>7} {r['setup_cpu']:>8.2f} {r['setup_mb']:>8.0f} "
                  f"{r['peak_mb']:>8.0f} {r['us_per_sweep']:>9.0f} {r['work_per_sweep']:>10}  {r['shares']}",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
