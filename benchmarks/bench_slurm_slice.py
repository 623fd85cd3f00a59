"""A slice of a cluster grid, run through the one-node SLURM cluster: each job's measured time
and memory against the cost model's estimate.

Run by hand, as root:  .venv/bin/python benchmarks/bench_slurm_slice.py [--config config/cluster.yaml]
                          [--no-run] [TARGET ...]
TARGETs are paths under the config's results (default: the first pilot of each N = 160 packing
of config/cluster.yaml, so the N = 160 setups and one pilot per regime). Runs
`profiles/slurm-local/run.sh CONFIG TARGET...` (which starts the cluster, submits every job
through snakemake's SLURM executor and stops the cluster), then reads snakemake's benchmark
file of every sampling job it ran and writes the record `slurm_slice`: per job, the CPU
seconds and peak memory measured, and `hexresponse.cost`'s estimate of both (the SLURM
profile asks for twice the estimated time and the estimated memory, `workflow/rules/common.smk`).
With --no-run it submits nothing and sets the jobs of the last slice (their benchmark files,
whose date the caption gives) beside today's cost model.
"""
from __future__ import annotations

import argparse
import datetime
import subprocess
import sys
import time
from pathlib import Path

import yaml
from _record import ROOT, write_record
from _results import job_benchmark

DEFAULT_TARGETS = ["chains/N160_P321_p1-1_p2-1_F10_rigid/pilot0.nc", "chains/N160_P321_p1-2_p2-0_F1_rigid/pilot0.nc"]
COLUMNS = ["packing", "job", "CPU s", "CPU s (estimate)", "peak MB", "MB (estimate)", "wall s"]


def _estimates(config: dict) -> dict:
    """Every packing's run (`grid.all_chain_runs`) and its cost estimate."""
    from hexresponse.grid import all_chain_runs, runs_from_config
    runs = all_chain_runs(runs_from_config(config, feasibility=False))
    return {name: (run, run.cost()) for name, run in runs.items()}


def _job_rows(results: Path, estimates: dict, limit: float) -> list[list]:
    from hexresponse.cost import setup_job_seconds
    rows = []
    for tsv in sorted((results / "benchmarks" / "sample").glob("*/*.tsv")):
        packing, job = tsv.parent.name, tsv.stem
        measured = job_benchmark(tsv)
        run, cost = estimates[packing]
        if job == "setup":  # with the pilots, where they are in its job
            seconds, mb = setup_job_seconds(cost, run.burn_in, limit), cost.setup_mb
        else:  # a pilot or a chain of burn_in sweeps (the slice runs no production chain)
            seconds, mb = run.burn_in * cost.sweep_seconds, cost.chain_mb
        rows.append([packing, job, round(measured["cpu_time"], 1), round(seconds, 1), round(measured["max_rss"]),
                     round(mb), round(measured["s"], 1)])
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", default="config/cluster.yaml")
    parser.add_argument("--no-run", action="store_true", help="re-estimate the last slice's jobs, submit nothing")
    parser.add_argument("targets", nargs="*", default=DEFAULT_TARGETS)
    args = parser.parse_args()
    config = yaml.safe_load((ROOT / args.config).read_text())
    results = ROOT / "results" / "slurm-local" / Path(args.config).stem
    if args.no_run:
        newest = max(p.stat().st_mtime for p in (results / "benchmarks").rglob("*.tsv"))
        when = datetime.datetime.fromtimestamp(newest, datetime.UTC).isoformat(timespec="minutes")
        how = f"measured by a run that ended {when}, set beside today's estimates"
    else:
        wall0 = time.perf_counter()
        run = subprocess.run(["bash", "profiles/slurm-local/run.sh", args.config, *args.targets], cwd=ROOT)
        wall = time.perf_counter() - wall0
        if run.returncode != 0:
            print(f"bench_slurm_slice: the SLURM run failed (status {run.returncode}) after {wall / 60:.1f} min",
                  file=sys.stderr)
            return 1
        how = f"{wall / 60:.1f} min in all for the targets {', '.join(args.targets)}"
    from hexresponse.grid import pilots_apart_seconds
    rows = _job_rows(results, _estimates(config), pilots_apart_seconds(config))
    for row in rows:
        print(row)
    write_record("slurm_slice", COLUMNS, rows,
                 f"Jobs of {args.config} run through the one-node SLURM cluster (profiles/slurm-local), {how}: "
                 "CPU seconds and peak memory per job, measured (snakemake's benchmark files) and as "
                 "hexresponse.cost estimates them.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
