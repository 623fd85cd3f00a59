"""A whole grid from nothing on this machine: its wall time, and every case's convergence.

Run by hand:  .venv/bin/python benchmarks/bench_grid.py config/extended.yaml [--name grid_extended]
                [--preset quick] [--cores 2]

Runs `snakemake -j<cores> --configfile <config>` into the config's results_dir, which must not
exist yet (from nothing: every setup, pilot, chain, merge, analysis and figure), and times it.
Then reads that run's convergence.csv and writes a record (default name: grid_<config stem>):
- the summary: cases, how many converged, the wall time, the CPU time every job used (the
  sum of snakemake's benchmark files), the worst R-hat, bulk ESS and G error over the grid;
- one row per case: converged, R-hat max, bulk ESS min, the largest G error, sweeps per chain
  and CPU seconds, as convergence.csv gives them.
`make docs` renders it into docs/performance.md.
"""
from __future__ import annotations

import argparse
import csv
import shutil
import subprocess
import sys
import time
from pathlib import Path

import yaml
from _record import ROOT, write_record

CASE_COLUMNS = ["case", "converged", "R-hat max", "bulk ESS min", "G error max", "sweeps per chain",
                "CPU s"]


def _cpu_seconds(results: Path) -> float:
    """The CPU seconds of every job, from snakemake's benchmark files (column cpu_time)."""
    total = 0.0
    for tsv in (results / "benchmarks").rglob("*.tsv"):
        with tsv.open() as fh:
            for row in csv.DictReader(fh, delimiter="\t"):
                value = row.get("cpu_time", "")
                total += float(value) if value not in ("", "NA", "-") else 0.0
    return total


def _case_rows(convergence: Path) -> list[list]:
    with convergence.open() as fh:
        rows = list(csv.DictReader(fh))

    return [[r["case"], r["converged"] == "True", round(float(r["rhat_max"]), 4), round(float(r["ess_bulk_min"]), 1),
             round(float(r["max_G_err"]), 5), int(r["sweeps_per_chain"]), round(float(r["cpu_seconds"]), 1)]
            for r in rows]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config")
    parser.add_argument("--name")
    parser.add_argument("--preset")
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args()
    config_path = Path(args.config)
    config = yaml.safe_load(config_path.read_text())
    results = ROOT / config.get("results_dir", "results")
    if results.exists():
        print(f"bench_grid: {results} exists; a run from nothing needs it absent (move it away first)",
              file=sys.stderr)
        return 2
    command = [str(Path(sys.executable).with_name("snakemake")), f"-j{args.cores}", "--workflow-profile",
               "profiles/default", "--configfile", str(config_path)]
    if args.preset:
        command += ["--config", f"preset={args.preset}"]
    print(" ".join(command), flush=True)
    wall0 = time.perf_counter()
    run = subprocess.run(command, cwd=ROOT)
    wall = time.perf_counter() - wall0
    convergence = results / "convergence.csv"
    if run.returncode != 0 or not convergence.exists():
        print(f"bench_grid: snakemake failed (status {run.returncode}) after {wall / 60:.1f} min", file=sys.stderr)
        return 1
    cases = _case_rows(convergence)
    converged = sum(1 for r in cases if r[1])
    summary = [[config_path.name, args.preset or config.get("preset", "quick"), len(cases), converged,
                round(wall / 60, 1), round(_cpu_seconds(results) / 3600, 2),
                max(r[2] for r in cases), min(r[3] for r in cases), max(r[4] for r in cases)]]
    print(summary[0])
    shutil.copy(convergence, results / "convergence_at_benchmark.csv")
    write_record(args.name or f"grid_{config_path.stem}",
                 ["config", "preset", "cases", "converged", "wall min", "CPU h (jobs)", "R-hat max",
                  "bulk ESS min", "G error max"], summary,
                 f"The grid from nothing with snakemake -j{args.cores}: wall time, the jobs' CPU time, and "
                 "the worst case of every target.",
                 tables=[{"title": "Per case (convergence.csv)", "columns": CASE_COLUMNS, "rows": cases}])
    return 0


if __name__ == "__main__":
    sys.exit(main())
