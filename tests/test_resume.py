"""An interrupted `snakemake -j2` loses no finished chain, and its rerun gives the same bits;
so do pilots cut into jobs of their own."""
import copy
import signal
import subprocess
import sys
import time
from base64 import urlsafe_b64encode
from pathlib import Path

import numpy as np
import pytest
import yaml

from hexresponse.case import Case
from hexresponse.io import read_dataset
from hexresponse.layout import Layout

ROOT = Path(__file__).resolve().parents[1]
CASE = Case.build(6, 1.0, 1.0, 5.0)  # a loaded packing and its baseline: 2 setups, 4 chains


def _workdir(tmp: Path, name: str, **settings) -> tuple[Path, Layout]:
    """A working directory of its own (snakemake locks the one it runs in) with the CI config
    and any top-level `settings` over it."""
    work = tmp / name
    work.mkdir()
    (work / "config").symlink_to(ROOT / "config")
    config = copy.deepcopy(yaml.safe_load((ROOT / "config" / "ci.yaml").read_text()))
    config.update(settings)
    config["results_dir"] = str(work / "results")
    (work / "run.yaml").write_text(yaml.safe_dump(config))
    return work, Layout(config["results_dir"])


def _snakemake(work: Path, layout: Layout, cores: int = 2) -> list[str]:
    return [sys.executable, "-m", "snakemake", layout.response(CASE.name), f"-j{cores}",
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


def _assert_same_response(a, b) -> None:
    """Every variable to the bit, and every attribute but the CPU time each run measured (NaN,
    where unset, equals itself)."""
    for name in b.data_vars:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    assert set(a.attrs) == set(b.attrs)
    for key in (k for k in b.attrs if "seconds" not in k):
        x, y = a.attrs[key], b.attrs[key]
        assert x == y or (isinstance(x, float) and np.isnan(x) and np.isnan(y)), key


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """CASE's response from one uninterrupted run."""
    work, layout = _workdir(tmp_path_factory.mktemp("resume"), "reference")
    subprocess.run(_snakemake(work, layout), check=True, capture_output=True, timeout=600)
    return read_dataset(layout.response(CASE.name))


def test_an_interrupted_run_resumes_without_losing_finished_chains(tmp_path, reference):
    work, layout = _workdir(tmp_path, "interrupted")
    # one job at a time, so that the jobs still to run after the first chain (the other chains,
    # the plans, the merge) leave seconds for the interrupt to land before the response exists
    proc = subprocess.Popen(_snakemake(work, layout, cores=1), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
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
    _assert_same_response(read_dataset(layout.response(CASE.name)), reference)


def test_pilots_as_jobs_of_their_own_give_the_same_response(tmp_path, reference):
    """scheduling.pilots_apart_seconds = 0 cuts every pilot into a job of its own (rules
    prepare_setup and pilot_chain instead of prepare_packing): the same response, to the bit."""
    work, layout = _workdir(tmp_path, "apart", scheduling={"pilots_apart_seconds": 0})
    out = subprocess.run(_snakemake(work, layout), capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    pilots = sorted(p.name for p in Path(layout.root).glob(f"chains/{CASE.name}/pilot*.nc"))
    assert pilots == [f"pilot{c}.nc" for c in range(len(pilots))] and len(pilots) >= 2
    assert not Path(layout.pilots(CASE.name)).exists()
    _assert_same_response(read_dataset(layout.response(CASE.name)), reference)
