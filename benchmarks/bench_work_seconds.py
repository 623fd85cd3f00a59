"""CPU seconds per unit of an engine's work, from the chains of a finished run.

Run by hand:  .venv/bin/python benchmarks/bench_work_seconds.py RESULTS [--name work_seconds]

A chain's `max_work` caps its sweeps times its engine's work per sweep (the grain or contact
updates it counts, recorded in every chain file as `work_per_sweep`). The budget turns that
cap into CPU time with `hexresponse.cost.WORK_SECONDS`, one figure per sampler; this measures
it. Nothing runs: for every packing of RESULTS (a results folder), its production chains and
extensions give the CPU seconds they took over the sweeps they ran; the row is the packing's
work per sweep, its CPU per sweep (the mean over its chains), their ratio in nanoseconds, and
the budget's figure beside it. `make docs` renders the record into docs/performance.md.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from _record import write_record
from _results import chain_attrs, cpu_per_sweep

from hexresponse.cost import WORK_SECONDS

COLUMNS = ["packing", "sampler", "chains", "sweeps per chain", "work per sweep", "CPU ms per sweep",
           "ns per unit of work", "ns per unit (budget)"]


def _row(packing: Path) -> list | None:
    """The packing's row, or None if it has no finished chain."""
    production = chain_attrs(packing)
    if not production:
        return None
    work, sampler = int(production[0]["work_per_sweep"]), str(production[0]["sampler"])
    every = production + chain_attrs(packing, "extension*.nc")
    per_sweep = cpu_per_sweep(every)
    sweeps = sum(int(a["sweeps"]) for a in every)
    return [packing.name, sampler, len(production), round(sweeps / len(production)), work,
            round(1e3 * per_sweep, 3), round(1e9 * per_sweep / work, 2), round(1e9 * WORK_SECONDS[sampler], 2)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path)
    parser.add_argument("--name", default="work_seconds")
    args = parser.parse_args()
    rows = [row for packing in sorted((args.results / "chains").iterdir()) if (row := _row(packing))]
    for row in rows:
        print(row)
    write_record(args.name, COLUMNS, rows,
                 f"CPU time per unit of the engine's work (`work_per_sweep`) in the production chains and "
                 f"extensions of a finished run ({args.results.name}/), beside the budget's figure per sampler "
                 "(`cost.WORK_SECONDS`), which turns a `max_work` cap into CPU time.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
