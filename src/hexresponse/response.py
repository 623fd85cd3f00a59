"""From chains to the response dataset: chain files, merging, exact datasets."""
from __future__ import annotations

import json
import sys

import numpy as np
import xarray as xr

from .case import Case
from .exact import exact_response
from .io import provenance, response_dataset
from .samplers import ChainResult, run_chain
from .statistics import converged, summarise


def chain_dataset(case: Case, result: ChainResult, seed: int, chain: int) -> xr.Dataset:
    """One chain: batch means of W on the (i, j) grid, and how they were made."""
    pk = case.packing
    seq = case.seed_sequence(seed, chain)
    ds = xr.Dataset(
        {"W_batch": (("batch", "i", "j"), pk.to_grid(result.batch_means)),
         "W_var": (("i", "j"), pk.to_grid(result.W_var))},
        coords={"batch": np.arange(result.batch_means.shape[0]), "i": np.arange(pk.N + 1), "j": np.arange(pk.P)},
        attrs={**case.as_dict(), "sampler": result.sampler, "sweeps": result.sweeps, "burn_in": result.burn_in,
               "batch_size": result.batch_size, "seed": int(seed), "chain": int(chain),
               "seed_entropy": json.dumps([int(v) for v in seq.entropy]), "seed_spawn_key": json.dumps(list(seq.spawn_key)),
               "acceptance": result.acceptance, "lateral_rejection": result.lateral_rejected / max(result.accepted + result.rejected, 1),
               "wall_seconds": result.wall_seconds, "cpu_seconds": result.cpu_seconds,
               "max_drift": result.max_drift, **{k: v for k, v in result.extra.items()}})
    return ds


def sample_chain(case: Case, sampler: str, sweeps: int, burn_in: int, n_batches: int, seed: int, chain: int,
                 quiet: bool = True) -> xr.Dataset:
    result = run_chain(case, sampler, sweeps, burn_in, n_batches, seed, chain, quiet=quiet)
    return chain_dataset(case, result, seed, chain)


def _stack(chains: list[xr.Dataset], case: Case):
    pk = case.packing
    batch_means = np.stack([pk.from_grid(ds["W_batch"].values) for ds in chains])
    W_var = np.stack([pk.from_grid(ds["W_var"].values) for ds in chains])
    sizes = {int(ds.attrs["batch_size"]) for ds in chains}
    if len(sizes) != 1:
        raise ValueError(f"{case.describe()}: chains have different batch sizes {sorted(sizes)}")
    return summarise(batch_means, W_var, sizes.pop())


def merge_chains(case: Case, loaded: list[xr.Dataset], unloaded: list[xr.Dataset] | None = None,
                 config: dict | None = None, warn=True) -> xr.Dataset:
    """Merge C loaded chains (and C unloaded ones where p2 > 0) into the response dataset."""
    s = _stack(loaded, case)
    n = case.packing.n_grains
    if case.p2 > 0:
        if not unloaded:
            raise ValueError(f"{case.describe()}: p2 > 0 needs the unloaded (F = 0) chains")
        s0 = _stack(unloaded, case.unloaded())
        W0, W0_err = s0.mean, s0.err
        ok0, rhat0, ess0 = converged(s0)
    else:
        W0, W0_err = np.zeros(n), np.zeros(n)
        ok0, rhat0, ess0 = True, 1.0, float("inf")
    ok, rhat_max, ess_min = converged(s)
    rhat_max = float(np.nanmax([rhat_max, rhat0]))
    ess_min = float(np.nanmin([ess_min, ess0]))
    first = loaded[0].attrs
    attrs = provenance(
        sampler=first["sampler"], sweeps=int(first["sweeps"]), burn_in=int(first["burn_in"]),
        batch_size=int(first["batch_size"]), chains=len(loaded), seed=int(first["seed"]),
        seeds=[json.loads(ds.attrs["seed_entropy"]) + json.loads(ds.attrs["seed_spawn_key"]) for ds in loaded + list(unloaded or [])],
        rhat_max=rhat_max, ess_min=ess_min, converged=int(ok and ok0),
        acceptance=float(np.mean([ds.attrs["acceptance"] for ds in loaded])),
        cpu_seconds=float(sum(ds.attrs["cpu_seconds"] for ds in loaded + list(unloaded or []))),
        config=config or {})
    ds = response_dataset(case, s.mean, s.err, W0, W0_err, attrs,
                          extra_vars={"rhat": s.rhat, "ess": s.ess, "tau": s.tau})
    if warn and not (ok and ok0):
        print(f"WARNING: {case.describe()} has NOT converged: rhat_max={rhat_max:.4f} (limit 1.01), "
              f"ess_min={ess_min:.0f} (limit 100); run longer chains", file=sys.stderr)
    return ds


def exact_dataset(case: Case) -> xr.Dataset:
    result = exact_response(case.packing, case.loads)
    zeros = np.zeros(case.packing.n_grains)
    attrs = provenance(sampler="exact", sweeps=0, chains=0, seed=0, rhat_max=1.0, ess_min=float("inf"), converged=1)
    return response_dataset(case, result["W"], zeros, result["W0"], zeros, attrs)
