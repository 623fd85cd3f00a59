"""Files of a finished run that the audits and benchmarks read."""
import csv
from pathlib import Path

import xarray as xr


def pilot_files(packing_folder: Path) -> list[Path]:
    """A packing's pilots: in its `pilots/` folder where the setup's job ran them, else each
    chain's own file beside the chains (`cost.pilots_apart`)."""
    return sorted(packing_folder.glob("pilots/pilot*.nc")) or sorted(packing_folder.glob("pilot*.nc"))


def job_benchmark(tsv: Path) -> dict[str, float]:
    """One job's snakemake benchmark file (its `benchmark:`): wall seconds s, cpu_time, max_rss
    in MB, ...; a value snakemake could not measure ("NA", "-" or empty) is 0."""
    with tsv.open() as fh:
        row = next(csv.DictReader(fh, delimiter="\t"))
    return {key: float(value) if value not in ("", "NA", "-") else 0.0 for key, value in row.items()
            if key != "h:m:s"}


def chain_attrs(packing_folder: Path, pattern: str = "chain*.nc") -> list[dict]:
    """The attributes of a packing's chain files: its production chains, or with
    pattern="extension*.nc" their extensions."""
    attrs = []
    for path in sorted(packing_folder.glob(pattern)):
        with xr.open_dataset(path) as ds:
            attrs.append(dict(ds.attrs))
    return attrs


def cpu_per_sweep(attrs: list[dict]) -> float:
    """The CPU seconds per sweep of chain files, from their attributes (`chain_attrs`)."""
    return sum(float(a["cpu_seconds"]) for a in attrs) / sum(int(a["sweeps"]) for a in attrs)
