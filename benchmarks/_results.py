"""Files of a finished run that the audits read."""
from pathlib import Path


def pilot_files(packing_folder: Path) -> list[Path]:
    """A packing's pilots, in its `pilots/` folder."""
    return sorted(packing_folder.glob("pilots/pilot*.nc"))
