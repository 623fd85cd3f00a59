"""A whole grid from nothing on this machine: its wall time, and every case's convergence.

Run by hand:  .venv/bin/python benchmarks/bench_grid.py config/extended.yaml [--name grid_extended]
                [--preset quick] [--cores 2]
              .venv/bin/python benchmarks/bench_grid.py config/config.yaml --against REV
              .venv/bin/python benchmarks/bench_grid.py config/friction.yaml --from-run DIR --wall-min M
                --code REV

Runs `snakemake -j<cores> --configfile <config>` into the config's results_dir, which must not
exist yet (from nothing: every setup, pilot, chain, merge, analysis and figure), and times it.
Then reads that run's convergence.csv and writes a record (default name: grid_<config stem>):
- the summary: cases, how many converged, the wall time, the CPU time every job used (the
  sum of snakemake's benchmark files), the worst R-hat, bulk ESS and G error over the grid;
- one row per case: converged, R-hat max, bulk ESS min, the largest G error, sweeps per chain
  and CPU seconds, as convergence.csv gives them.
With --against REV, the same grid runs twice, one run after the other: from fresh checkouts
of REV and of HEAD (git worktrees under a temporary folder, each with its own numba cache, on
this checkout's environment with the worktree's src first on PYTHONPATH), and the summary has
a row for each (record default name: grid_<config stem>_against); --keep DIR keeps HEAD's results
folder there (its analysis/findings.md is the findings page of that run).
With --from-run, nothing runs: the record is that of a run already made from nothing into
DIR (a results folder) at commit REV, which took M minutes of wall time by the clock of whoever
ran it (for example `time make findings-friction` in a fresh clone, whose results go to
results/, which this script will not run into while the repository's own results/ exists).
`make docs` renders it into docs/performance.md.
"""
from __future__ import annotations

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml
from _record import ROOT, write_record
from _results import job_benchmark

CASE_COLUMNS = ["case", "converged", "R-hat max", "bulk ESS min", "G error max", "sweeps per chain",
                "CPU s"]


def _cpu_seconds(results: Path) -> float:
    """The CPU seconds of every job, from snakemake's benchmark files (column cpu_time)."""
    return sum(job_benchmark(tsv)["cpu_time"] for tsv in (results / "benchmarks").rglob("*.tsv"))


def _case_rows(convergence: Path) -> list[list]:
    with convergence.open() as fh:
        rows = list(csv.DictReader(fh))

    return [[r["case"], r["converged"] == "True", round(float(r["rhat_max"]), 4), round(float(r["ess_bulk_min"]), 1),
             round(float(r["max_G_err"]), 5), int(r["sweeps_per_chain"]), round(float(r["cpu_seconds"]), 1)]
            for r in rows]


SUMMARY_COLUMNS = ["code", "config", "preset", "cases", "converged", "wall min", "CPU h (jobs)", "R-hat max",
                   "bulk ESS min", "G error max"]


def _run_grid(checkout: Path, config_path: Path, results: Path, cores: int, preset: str | None,
              env: dict | None = None) -> float | None:
    """The grid from nothing at `checkout` into `results`: its wall seconds (None if it failed)."""
    command = [str(Path(sys.executable).with_name("snakemake")), f"-j{cores}", "--workflow-profile",
               "profiles/default", "--configfile", str(config_path), "--config", f"results_dir={results}"]
    if preset:
        command.append(f"preset={preset}")
    print(" ".join(command), flush=True)
    wall0 = time.perf_counter()
    run = subprocess.run(command, cwd=checkout, env=env)
    wall = time.perf_counter() - wall0
    if run.returncode != 0 or not (results / "convergence.csv").exists():
        print(f"bench_grid: snakemake failed (status {run.returncode}) after {wall / 60:.1f} min", file=sys.stderr)
        return None
    return wall


def _summary(code: str, config_path: Path, preset: str, results: Path, wall: float) -> tuple[list, list[list]]:
    cases = _case_rows(results / "convergence.csv")
    converged = sum(1 for r in cases if r[1])
    return [code, config_path.name, preset, len(cases), converged, round(wall / 60, 1),
            round(_cpu_seconds(results) / 3600, 2), max(r[2] for r in cases), min(r[3] for r in cases),
            max(r[4] for r in cases)], cases


def _revision(rev: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", rev], capture_output=True, text=True,
                          check=True).stdout.strip()


def _against(config_path: Path, args) -> int:
    """The grid at REV, then at HEAD, each from a fresh worktree."""
    preset = args.preset or yaml.safe_load(config_path.read_text()).get("preset", "quick")
    summary, per_case = [], []
    with tempfile.TemporaryDirectory(prefix="bench_grid.") as tmp:
        for rev in (args.against, "HEAD"):
            code = _revision(rev)
            checkout = Path(tmp) / code
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(checkout), code], check=True)
            try:
                env = {**os.environ, "PYTHONPATH": str(checkout / "src")}
                results = checkout / "results" / "bench_grid"
                wall = _run_grid(checkout, config_path, results, args.cores, args.preset, env)  # its own config
                if wall is None:
                    return 1
                row, cases = _summary(code, config_path, preset, results, wall)
                summary.append(row)
                per_case += [[code, *r] for r in cases]
                print(row, flush=True)
                if args.keep and rev == "HEAD":
                    shutil.move(str(results), str(args.keep))
            finally:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(checkout)])
    write_record(args.name or f"grid_{config_path.stem}_against", SUMMARY_COLUMNS, summary,
                 f"The grid from nothing with snakemake -j{args.cores}, at {summary[0][0]} and then at "
                 f"{summary[1][0]}, one run after the other from fresh checkouts: wall time, the jobs' CPU "
                 "time, and the worst case of every target.",
                 tables=[{"title": "Per case (convergence.csv)", "columns": ["code", *CASE_COLUMNS],
                          "rows": per_case}])
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("config")
    parser.add_argument("--name")
    parser.add_argument("--preset")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--against", help="also run the grid at this earlier commit, first")
    parser.add_argument("--from-run", type=Path, help="record this results folder of a run already made")
    parser.add_argument("--wall-min", type=float, help="with --from-run: the wall minutes that run took")
    parser.add_argument("--code", help="with --from-run: the commit that run was made at")
    parser.add_argument("--keep", type=Path, help="with --against: move HEAD's results folder here (must not exist)")
    args = parser.parse_args()
    if args.keep and args.keep.exists():
        parser.error(f"--keep {args.keep} exists")
    config_path = Path(args.config)
    if args.against:
        return _against(config_path, args)
    config = yaml.safe_load(config_path.read_text())
    if args.from_run:
        if args.wall_min is None or args.code is None:
            parser.error("--from-run needs --wall-min and --code")
        return _record(args, config_path, config, args.from_run, 60 * args.wall_min, args.code)
    results = ROOT / config.get("results_dir", "results")
    if results.exists():
        print(f"bench_grid: {results} exists; a run from nothing needs it absent (move it away first)",
              file=sys.stderr)
        return 2
    wall = _run_grid(ROOT, config_path, results, args.cores, args.preset)
    if wall is None:
        return 1
    shutil.copy(results / "convergence.csv", results / "convergence_at_benchmark.csv")
    return _record(args, config_path, config, results, wall, _revision("HEAD"))


def _record(args, config_path: Path, config: dict, results: Path, wall: float, code: str) -> int:
    """The record of one run from nothing into `results`, at `code`, in `wall` seconds."""
    row, cases = _summary(code, config_path, args.preset or config.get("preset", "quick"), results, wall)
    print(row)
    how = (f"run by hand at {code} into {results} and recorded after (the wall time as its runner timed it)"
           if args.from_run else f"with snakemake -j{args.cores}")
    write_record(args.name or f"grid_{config_path.stem}", SUMMARY_COLUMNS, [row],
                 f"The grid from nothing, {how}: wall time, the jobs' CPU time, and the worst case of every target.",
                 tables=[{"title": "Per case (convergence.csv)", "columns": CASE_COLUMNS, "rows": cases}])
    return 0


if __name__ == "__main__":
    sys.exit(main())
