"""The response dataset (SPEC section 7), provenance attributes and atomic writes."""
from __future__ import annotations

import json
import os
import subprocess
import tempfile
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__
from .case import Case
from .statistics import response_and_error

PROVENANCE_PACKAGES = ("numpy", "numba", "scipy", "xarray", "netCDF4", "pandas", "matplotlib", "snakemake")


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
                             capture_output=True, text=True, timeout=10)
        return out.stdout.strip() if out.returncode == 0 else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def package_versions() -> str:
    versions = {}
    for name in PROVENANCE_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "absent"
    return json.dumps(versions, sort_keys=True)


def provenance(**extra) -> dict:
    attrs = {"hexresponse_version": __version__, "git_commit": git_commit(),
             "package_versions": package_versions()}
    for key, value in extra.items():
        attrs[key] = value if isinstance(value, (str, int, float, np.integer, np.floating)) else json.dumps(value, sort_keys=True)
    return attrs


def response_dataset(case: Case, W, W_err, W0, W0_err, attrs: dict, extra_vars: dict | None = None) -> xr.Dataset:
    """Per-grain arrays -> dataset on the (i, j) grid; NaN where no grain exists."""
    pk = case.packing
    grid = pk.to_grid
    G, G_err = response_and_error(W, W_err, W0, W0_err, case.F)
    dims = ("i", "j")
    data = {
        "G": (dims, grid(G), {"long_name": "response G(i,j) = (<W>_F - <W>_0)/F"}),
        "G_err": (dims, grid(G_err), {"long_name": "one standard error of G"}),
        "W": (dims, grid(W), {"long_name": "mean vertical force passed down, loaded"}),
        "W_err": (dims, grid(W_err)),
        "W0": (dims, grid(W0), {"long_name": "mean vertical force passed down, unloaded (F = 0)"}),
        "W0_err": (dims, grid(W0_err)),
    }
    for name, values in (extra_vars or {}).items():
        data[name] = (dims, grid(values))
    coords = {
        "i": np.arange(pk.N + 1), "j": np.arange(pk.P),
        "X": (dims, grid(pk.X), {"long_name": "horizontal position X"}),
        "x": (dims, grid(pk.x_reduced), {"long_name": "reduced position (X - X0)/N"}),
        "z": ("i", np.arange(pk.N + 1) / pk.N, {"long_name": "reduced depth i/N"}),
    }
    base = {"N": pk.N, "P": pk.P, "p1": case.p1, "p2": case.p2, "F": case.F,
            "right_wall": case.right_wall, "X0": pk.X0}
    return xr.Dataset(data, coords=coords, attrs={**base, **attrs})


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_file(path, suffix: str = ".part"):
    """Yield a temporary path beside `path`; on success it becomes `path` (umask permissions),
    on any error it is removed: never a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are meant to be shared
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_atomic(ds: xr.Dataset, path) -> None:
    """Write netCDF atomically."""
    with atomic_file(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")


def write_text_atomic(path, text: str) -> None:
    with atomic_file(path, suffix="") as tmp:
        Path(tmp).write_text(text)
