"""Files of a finished run that the audits read."""
from pathlib import Path


def pilot_files(packing_folder: Path) -> list[Path]:
    """A packing's pilots: in its `pilots/` folder where the setup's job ran them, else each
    chain's own file beside the chains (`cost.pilots_apart`)."""
    return sorted(packing_folder.glob("pilots/pilot*.nc")) or sorted(packing_folder.glob("pilot*.nc"))
