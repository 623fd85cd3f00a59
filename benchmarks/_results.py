"""Files of a finished run that the audits and benchmarks read."""
import csv
from pathlib import Path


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
