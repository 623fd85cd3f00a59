"""An interrupted `snakemake -j2` loses no finished chain, and its rerun gives the same bits."""
import copy
import signal
import subprocess
import sys
import time
from base64 import urlsafe_b64encode
from pathlib import Path

import numpy as np
import yaml

from hexresponse.case import Case
from hexresponse.io import read_dataset
from hexresponse.layout import Layout

ROOT = Path(__file__).resolve().parents[1]
CASE = Case.build(6, 1.0, 1.0, 5.0)  # a loaded packing and its baseline: 2 setups, 4 chains


def _workdir(tmp: Path, name: str) -> tuple[Path, Layout]:
    """A working directory of its own (snakemake locks the one it runs in) with the CI config."""
    work = tmp / name
    work.mkdir()
    (work / "config").symlink_to(ROOT / "config")
    config = copy.deepcopy(yaml.safe_load((ROOT / "config" / "ci.yaml").read_text()))
    config["results_dir"] = str(work / "results")
    (work / "run.yaml").write_text(yaml.safe_dump(config))
    return work, Layout(config["results_dir"])


def _snakemake(work: Path, layout: Layout) -> list[str]:
    return [sys.executable, "-m", "snakemake", layout.response(CASE.name), "-j2",
            "--snakefile", str(ROOT / "Snakefile"), "--directory", str(work),
            "--workflow-profile", str(ROOT / "profiles" / "default"),
            "--configfile", str(work / "run.yaml"), "--quiet", "rules"]


def _recorded(work: Path, path: Path) -> bool:
    """Whether snakemake recorded the job of `path` finished: its metadata record exists (the
    output appears, atomically, a moment before the job ends and is recorded)."""
    key = urlsafe_b64encode(str(path).encode()).decode()
    parts = [key[i:i + 254] for i in range(0, len(key), 254)]
    return (work / ".snakemake" / "metadata").joinpath(*["@" + p for p in parts[:-1]], parts[-1]).exists()


def _chains(work: Path, layout: Layout) -> dict[str, tuple[int, int]]:
    """The finished chains: inode and modification time of each."""
    return {str(p): (p.stat().st_ino, p.stat().st_mtime_ns) for p in Path(layout.root).glob("chains/*/chain*.nc")
            if _recorded(work, p)}


def test_an_interrupted_run_resumes_without_losing_finished_chains(tmp_path):
    work, layout = _workdir(tmp_path, "reference")
    subprocess.run(_snakemake(work, layout), check=True, capture_output=True, timeout=600)
    reference = read_dataset(layout.response(CASE.name))

    work, layout = _workdir(tmp_path, "interrupted")
    proc = subprocess.Popen(_snakemake(work, layout), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 300
        while not _chains(work, layout) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before a chain was done: nothing was interrupted"
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    finished = _chains(work, layout)
    assert finished, "the finished chain was removed"
    assert not Path(layout.response(CASE.name)).exists()
    assert not list(Path(layout.root).rglob(".*.part"))  # no half-written file left

    subprocess.run(_snakemake(work, layout), check=True, capture_output=True, timeout=600)
    after = _chains(work, layout)
    for path, stamp in finished.items():
        assert after[path] == stamp, f"{path} was sampled again"
    resumed = read_dataset(layout.response(CASE.name))
    for name in reference.data_vars:
        np.testing.assert_array_equal(resumed[name].values, reference[name].values, err_msg=name)
    # every attribute too, but the CPU time each run measured (NaN, where unset, equals itself)
    kept = [k for k in reference.attrs if "seconds" not in k]
    assert set(resumed.attrs) == set(reference.attrs)
    for key in kept:
        a, b = resumed.attrs[key], reference.attrs[key]
        assert a == b or (isinstance(a, float) and np.isnan(a) and np.isnan(b)), key
