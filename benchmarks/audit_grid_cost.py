"""What a grid's convergence costs, from the plans of a run: per packing, the sweeps per chain its
planning asked for (the second round's, where the packing has one), the CPU per sweep its
chains measured, and the CPU time that meeting the targets takes at that rate (pilots included).

Run by hand, on the results of a run (finished, or stopped part way):
    .venv/bin/python benchmarks/audit_grid_cost.py RESULTS --name NAME [--cores 2] [--code REV]
Reads every packing's production chains (chains/<packing>/chain*.nc: the attributes
required_sweeps, sweeps and cpu_seconds), its second round's plan (extension_plan.json:
required_sweeps) and the benchmark files of its setup and pilot jobs,
and writes the record NAME: one row per packing whose chains ran, the largest first, and a
last row with the total and the least wall time it allows on `cores` cores (CPU time over
cores). A plan above the run's cap is the cost of the targets, not of the run.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import xarray as xr
from _record import write_record
from _results import chain_attrs, cpu_per_sweep, job_benchmark

from hexresponse.layout import Layout
from hexresponse.planning import ExtensionPlan

COLUMNS = ["packing", "chains", "sweeps per chain planned", "sweeps run", "CPU ms per sweep",
           "setup and pilots CPU s", "CPU h to the targets"]


def _setup_and_pilot_seconds(results: Path, packing: str) -> float:
    """The CPU seconds of a packing's setup job and pilot jobs (snakemake's benchmark files)."""
    return sum(job_benchmark(tsv)["cpu_time"] for tsv in (results / "benchmarks" / "sample" / packing).glob("*.tsv")
               if tsv.stem == "setup" or tsv.stem.startswith("pilot"))


def _run_commit(results: Path) -> str:
    """The commit the run's code was at, from its response datasets' provenance."""
    for path in sorted((results / "response").glob("*.nc")):
        with xr.open_dataset(path) as ds:
            return str(ds.attrs.get("git_commit", "unknown"))[:7]
    return "unknown"


def _packing_row(results: Path, folder: Path) -> list | None:
    attrs = chain_attrs(folder)
    if not attrs:
        return None
    per_sweep = cpu_per_sweep(attrs)
    planned = max(float(a.get("required_sweeps") or a["sweeps"]) for a in attrs)
    extension = Path(Layout(str(results)).extension_plan(folder.name))
    if extension.exists():  # the second round's plan, from the production chains themselves
        planned = max(planned, float(ExtensionPlan.read(extension).required_sweeps or 0.0))
    setup = _setup_and_pilot_seconds(results, folder.name)
    hours = (len(attrs) * max(planned, float(attrs[0]["sweeps"])) * per_sweep + setup) / 3600
    return [folder.name, len(attrs), round(planned), int(attrs[0]["sweeps"]), round(1e3 * float(per_sweep), 2),
            round(setup, 1), round(float(hours), 3)]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("results", type=Path)
    parser.add_argument("--name", required=True)
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--code", help="the commit the run was made at, where no response dataset gives it")
    args = parser.parse_args()
    rows = [r for r in (_packing_row(args.results, f) for f in sorted((args.results / "chains").iterdir())) if r]
    rows.sort(key=lambda r: -r[-1])
    code = args.code or _run_commit(args.results)
    total = sum(r[-1] for r in rows)
    rows.append([f"all ({len(rows)} packings; on {args.cores} cores at least {total / args.cores:.2f} h wall)",
                 sum(r[1] for r in rows), "", "", "", round(sum(r[5] for r in rows), 1), round(total, 3)])
    for row in rows:
        print(row)
    write_record(args.name, COLUMNS, rows,
                 f"What converging the grid of {args.results} (run on {code}) takes: per packing, the sweeps "
                 "per chain its planning asked for (the second round's where it has one; where that is above "
                 "the run's cap, the run stopped short), the CPU per sweep its chains measured, and the CPU time "
                 "of its setup, pilots and chains at the planned length. A packing whose chains had not run is "
                 "not in it.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
