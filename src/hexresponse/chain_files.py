"""Chain files: one chain's batch means, last state and provenance, and the summaries of a
packing's chains.

A chain file (`chain_dataset`) holds the batch means of W on the (i, j) grid, the per-sweep
variance of W, the last state (to continue the chain from), the snapshots' contact-force
counts, and how the chain was made: its case, sampler, lengths, seed stream, acceptance and
CPU time. A pilot, a production chain and an extension are all chain files; `join_extension`
makes one chain of a production chain and its extension. The summary of a packing's chains
(`chain_summary`, per grain) is computed once and stored (`summary_dataset`), so the merges
of the cases that share a packing reuse it.
"""
from __future__ import annotations

import json

import numpy as np
import xarray as xr

from .case import Case
from .forces import FORCE_BIN_WIDTH, FORCE_BINS, FORCE_CLASSES
from .io import provenance
from .layout import FORCE_CLASS_ATTRS
from .samplers import ChainResult, run_chain
from .statistics import ChainSummary, summarise


def chain_dataset(case: Case, result: ChainResult, seed: int, chain: int, stage: int = 0,
                  attrs: dict | None = None) -> xr.Dataset:
    """One chain as a dataset.

    Parameters
    ----------
    case : Case
        The case the chain sampled.
    result : samplers.ChainResult
        What the chain returned.
    seed, chain, stage : int
        The user seed, the chain index and the seed stage (`case.SeedStage`) of its stream.
    attrs : dict, optional
        More attributes (a production chain's plan), over the chain's own.

    Returns
    -------
    xarray.Dataset
        W_batch (batch, i, j), W_var (i, j), state (variable,) and force_counts (force_class,
        force_bin); the attributes say how it was made. `required_sweeps` (the sweeps per
        chain its plan estimated, 0 where none did) and `cap_hit` are always present.
    """
    pk = case.packing
    seq = case.seed_sequence(seed, chain, stage)
    counts = result.force_counts if result.force_counts is not None else np.zeros((len(FORCE_CLASSES), FORCE_BINS + 1),
                                                                                  np.int64)
    ds = xr.Dataset(
        {"W_batch": (("batch", "i", "j"), pk.to_grid(result.batch_means)),
         "W_var": (("i", "j"), pk.to_grid(result.W_var)),
         "state": ("variable", result.state),
         "force_counts": (("force_class", "force_bin"), counts,
                          {"long_name": "snapshots' contact forces f/<f> per class, counted per bin "
                                        f"(width {FORCE_BIN_WIDTH}, the last bin open)", "units": "1"})},
        coords={"batch": np.arange(result.batch_means.shape[0]), "i": np.arange(pk.N + 1), "j": np.arange(pk.P),
                "force_class": ("force_class", list(FORCE_CLASSES), FORCE_CLASS_ATTRS),
                "force_bin": ("force_bin", np.arange(FORCE_BINS + 1),
                              {"long_name": f"bin of f/<f>, width {FORCE_BIN_WIDTH}; the last is open", "units": "1"})},
        attrs={**case.as_dict(), "sampler": result.sampler, "sweeps": result.sweeps, "burn_in": result.burn_in,
               "batch_size": result.batch_size, "seed": int(seed), "chain": int(chain),
               "seed_entropy": json.dumps([int(v) for v in seq.entropy]),
               "seed_spawn_key": json.dumps(list(seq.spawn_key)), "acceptance": result.acceptance,
               "lateral_rejection": result.lateral_rejected / max(result.accepted + result.rejected, 1),
               "wall_seconds": result.wall_seconds, "cpu_seconds": result.cpu_seconds,
               "max_drift": result.max_drift, "stage": int(stage), "force_snapshots": int(result.force_snapshots),
               "required_sweeps": 0.0, "cap_hit": 0, **result.extra, **(attrs or {})})
    return ds


def sample_chain(case: Case, sampler: str, sweeps: int, burn_in: int, n_batches: int, seed: int, chain: int,
                 quiet: bool = True, start: np.ndarray | None = None, stage: int = 0,
                 attrs: dict | None = None, setup=None, options: dict | None = None) -> xr.Dataset:
    """Run one chain (`samplers.run_chain`, with the same arguments) and return its chain file
    (`chain_dataset`)."""
    result = run_chain(case, sampler, sweeps, burn_in, n_batches, seed, chain, quiet=quiet, start=start, stage=stage,
                       setup=setup, options=options)
    return chain_dataset(case, result, seed, chain, stage, attrs)


def join_extension(production: xr.Dataset, extension: xr.Dataset | None, required_sweeps: float | None = None,
                   cap_hit: bool = False) -> xr.Dataset:
    """One chain from its production run and its extension.

    Parameters
    ----------
    production : xarray.Dataset
        The production chain file.
    extension : xarray.Dataset or None
        Its extension (same batch size), or None or an empty one (no batches) where none ran.
    required_sweeps : float, optional
        The second planning round's estimate of the sweeps per chain needed, which replaces
        the first round's (None: no estimate, it stays).
    cap_hit : bool
        Whether that round's cap binds.

    Returns
    -------
    xarray.Dataset
        The batches concatenated, the per-sweep variance pooled about the joint mean, sweeps,
        CPU seconds and contact-force counts added, and the last state the extension's.
    """
    if required_sweeps is not None:
        production = production.assign_attrs(required_sweeps=float(required_sweeps),
                                             cap_hit=int(int(production.attrs["cap_hit"]) or cap_hit))
    if extension is None or "W_batch" not in extension or extension.sizes.get("batch", 0) == 0:
        return production
    if int(extension.attrs["batch_size"]) != int(production.attrs["batch_size"]):
        raise ValueError("an extension must keep its chain's batch size")
    n1, n2 = int(production.attrs["sweeps"]), int(extension.attrs["sweeps"])
    m1, m2 = production["W_batch"].mean("batch"), extension["W_batch"].mean("batch")
    m = (n1 * m1 + n2 * m2) / (n1 + n2)
    W_var = (n1 * (production["W_var"] + m1 ** 2) + n2 * (extension["W_var"] + m2 ** 2)) / (n1 + n2) - m ** 2
    batches = xr.concat([production["W_batch"], extension["W_batch"]], dim="batch")
    data = {"W_batch": batches.assign_coords(batch=np.arange(batches.sizes["batch"])),
            "W_var": W_var.clip(min=0.0), "state": extension["state"],
            "force_counts": production["force_counts"] + extension["force_counts"]}
    joined = xr.Dataset(data, attrs=dict(production.attrs))
    joined.attrs.update(sweeps=n1 + n2, extension_sweeps=n2,
                        cpu_seconds=float(production.attrs["cpu_seconds"]) + float(extension.attrs["cpu_seconds"]),
                        force_snapshots=int(production.attrs["force_snapshots"])
                        + int(extension.attrs["force_snapshots"]),
                        cap_hit=int(int(production.attrs["cap_hit"]) or int(extension.attrs["cap_hit"])))
    return joined


def chain_summary(chains: list[xr.Dataset], case: Case) -> ChainSummary:
    """The summary of a packing's chains (one batch size for all)."""
    pk = case.packing
    batch_means = np.stack([pk.from_grid(ds["W_batch"].values) for ds in chains])
    W_var = np.stack([pk.from_grid(ds["W_var"].values) for ds in chains])
    sizes = {int(ds.attrs["batch_size"]) for ds in chains}
    if len(sizes) != 1:
        raise ValueError(f"{case.describe()}: chains have different batch sizes {sorted(sizes)}")
    return summarise(batch_means, W_var, sizes.pop())


SUMMARY_FIELDS = {"mean": ("mean of W over the chains", "force"), "err": ("standard error of that mean", "force"),
                  "err_within": ("its within-chain estimate", "force"),
                  "err_between": ("its estimate from the chains' spread", "force"),
                  "rhat": ("rank-normalised split R-hat", "1"), "ess": ("var(W) / err^2", "sweeps"),
                  "ess_bulk": ("bulk effective sample size", "1"), "ess_tail": ("tail effective sample size", "1"),
                  "tau": ("integrated autocorrelation time", "sweeps"),
                  "ess_means": ("effective sample size of the batch means, var / err_within^2", "1"),
                  "ess_folded": ("effective sample size of the folded normal scores", "1")}


def _chains_key(chains: list[xr.Dataset]) -> str:
    """What identifies the chains a summary is of: each one's seed and sweeps, in order."""
    return json.dumps([[ds.attrs["seed_entropy"], ds.attrs["seed_spawn_key"], int(ds.attrs["sweeps"])]
                       for ds in chains])


def summary_dataset(summary: ChainSummary, chains: list[xr.Dataset], history: str | None = None) -> xr.Dataset:
    """A packing's chain summary as a dataset (per grain, in packing order), which the merge
    reuses for the very chains it names (`stored_summary`) instead of computing it again."""
    data = {name: ("grain", np.asarray(getattr(summary, name), dtype=float), {"long_name": long_name, "units": units})
            for name, (long_name, units) in SUMMARY_FIELDS.items()}
    data["informative"] = ("grain", np.asarray(summary.informative, dtype=np.int8),
                           {"long_name": "1 where W fluctuates (the grains the diagnostics judge)", "units": "1"})
    return xr.Dataset(data, attrs=provenance(history, chains_key=_chains_key(chains)))


def stored_summary(chains: list[xr.Dataset], case: Case, stored: xr.Dataset | None = None) -> ChainSummary:
    """`chain_summary(chains, case)`, read from `stored` (a `summary_dataset`) where it is of these
    chains, else computed: a chain joined with its extension has more sweeps, so it is not."""
    if stored is None or stored.attrs["chains_key"] != _chains_key(chains):  # of other chains
        return chain_summary(chains, case)
    return ChainSummary(**{name: stored[name].values for name in SUMMARY_FIELDS},
                        informative=stored["informative"].values.astype(bool))


