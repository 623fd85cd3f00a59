"""Files of a finished run that the audits read."""
from pathlib import Path


def pilot_files(packing_folder: Path) -> list[Path]:
    """A packing's pilots: in its `pilots/` folder, or beside its chains in results written
    before the setup's job ran them."""
    return sorted(packing_folder.glob("pilots/pilot*.nc")) or sorted(packing_folder.glob("pilot*.nc"))
