"""From chains to the response dataset: chain files, chain-length plans, merging, exact datasets.

The merge is where a case's quality is judged, once: it checks convergence
(`statistics.converged`, on every fluctuating grain of the loaded and the baseline
chains) and the error target, records both in the dataset's attributes, and warns through
`warnings` (NotConvergedWarning, TargetMissedWarning) when either fails. Tables and
figures read the attributes; they do not warn again.
"""
from __future__ import annotations

import json
import warnings
from dataclasses import dataclass

import numpy as np
import xarray as xr

from .case import Case
from .exact import exact_response
from .forces import FORCE_BIN_WIDTH, FORCE_BINS, FORCE_CLASSES
from .io import provenance, response_dataset
from .samplers import ChainResult, run_chain
from .statistics import (
    ESS_LIMIT,
    RHAT_LIMIT,
    RHAT_PASS,
    ChainSummary,
    Convergence,
    converged,
    summarise,
    sweeps_for_rhat,
)


class NotConvergedWarning(UserWarning):
    """A case's chains fail R-hat or ESS on some grain: its error bars are not to be trusted."""


class TargetMissedWarning(UserWarning):
    """A case's merged errors exceed its error target."""


def chain_dataset(case: Case, result: ChainResult, seed: int, chain: int, stage: int = 0,
                  attrs: dict | None = None) -> xr.Dataset:
    """One chain: batch means of W on the (i, j) grid, its last state, and how they were made."""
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
               **result.extra, **(attrs or {})})
    return ds


def sample_chain(case: Case, sampler: str, sweeps: int, burn_in: int, n_batches: int, seed: int, chain: int,
                 quiet: bool = True, start: np.ndarray | None = None, stage: int = 0,
                 attrs: dict | None = None, setup=None) -> xr.Dataset:
    result = run_chain(case, sampler, sweeps, burn_in, n_batches, seed, chain, quiet=quiet, start=start, stage=stage,
                       setup=setup)
    return chain_dataset(case, result, seed, chain, stage, attrs)


@dataclass(frozen=True)
class PrecisionTarget:
    """Standard error wanted on G: at most `abs_err` on every grain, and at most
    `rel_err` |G| on the grains of `relative` (the collapse values); None: no target."""

    abs_err: float | None = None
    rel_err: float | None = None
    relative: np.ndarray | None = None

    @property
    def active(self) -> bool:
        return self.abs_err is not None or self.rel_err is not None

    def G_err_wanted(self, G: np.ndarray) -> np.ndarray:
        wanted = np.full(G.shape, np.inf if self.abs_err is None else float(self.abs_err))
        if self.rel_err is not None and self.relative is not None:
            wanted[self.relative] = np.minimum(wanted[self.relative], self.rel_err * np.abs(G[self.relative]))
        return wanted

    def check(self, G: np.ndarray, G_err: np.ndarray) -> tuple[bool, float]:
        """(met, worst ratio of error to wanted error) over grains with an error bar."""
        wanted = self.G_err_wanted(G)
        has = np.isfinite(G_err) & (G_err > 0) & np.isfinite(wanted)
        worst = float(np.max(G_err[has] / wanted[has])) if has.any() else 0.0
        return worst <= 1.0, worst


# Pilot error estimates are noisy, so the error target plans a quarter more. The ESS and R-hat
# plans need no margin: the smallest ESS over thousands of grains errs low already, and the
# R-hat plan passes every grain at 95% by the union bound.
PLAN_SAFETY = 1.25
# The pilots' R-hat plan errs long. Where it reaches the cap, the first round stops at this share
# of the cap and leaves the rest to the second round, which plans from the production chains
# themselves (docs/statistics.md, "How long R-hat needs"; history in CHANGELOG.md).
FIRST_ROUND_SHARE = 0.6
# For the frictionless billiard the plan errs long everywhere: its batch means anticorrelate at
# a few lags, which the pilots' one ESS cannot see. The first round plans R-hat at this share of
# the pilots' need; the error and ESS plans are kept whole, and Metropolis keeps all of its plan.
BILLIARD_RHAT_SHARE = 0.7


def rhat_plan_share(case: Case, sampler: str) -> float:
    """The share of the pilots' R-hat need that the first round plans (`BILLIARD_RHAT_SHARE`
    where it was measured: hit-and-run without friction; else all of it)."""
    return BILLIARD_RHAT_SHARE if sampler == "hitandrun" and not case.mu else 1.0


def _sweeps_needed(s, n_data: int, target: PrecisionTarget, F_ref: float, shares: int, ess_wanted: float | None,
                   ess_of_data: np.ndarray, chains: int, batches: int,
                   rhat_ess: tuple[np.ndarray, np.ndarray | None] | None = None, rhat_share: float = 1.0) -> float:
    """Sweeps per chain at which the merged chains meet the error target (with PLAN_SAFETY)
    and the ESS target on every grain, and, with an ESS target, every grain's R-hat passes
    with probability RHAT_PASS once they have mixed (`statistics.sweeps_for_rhat`, for
    `chains` chains of `batches` batches, from the ESS of R-hat's bulk and tail series
    `rhat_ess`, or from `ess_of_data` for both; `rhat_share` of that length). Errors scale as
    1/sqrt(n) and ESS as n, from data of n_data sweeps per chain."""
    need = 0.0
    if target.active:
        W_target = target.G_err_wanted(s.mean / F_ref) * F_ref / np.sqrt(shares)
        wanted = np.isfinite(W_target) & s.informative
        if wanted.any():
            need = float(np.max((s.err[wanted] / W_target[wanted]) ** 2)) * n_data * PLAN_SAFETY
    if ess_wanted:
        ess = ess_of_data[s.informative]
        ess = ess[np.isfinite(ess)]
        if ess.size:
            need = max(need, float(ess_wanted / max(ess.min(), 1e-9)) * n_data)
        # planning for convergence: R-hat too (a bare error target, as in CI, plans error alone)
        bulk, folded = rhat_ess or (ess_of_data, None)
        need = max(need, rhat_share * sweeps_for_rhat(bulk[s.informative], n_data, chains, batches, RHAT_PASS,
                                                      None if folded is None else folded[s.informative]))
    return need


def sweep_cap(chain: xr.Dataset, max_sweeps: int, max_work: float | None) -> int:
    """The most sweeps a chain may run: max_sweeps, and max_work / the engine's work per sweep
    (recorded in every chain file; a deterministic count, so plans stay reproducible)."""
    if not max_work:
        return int(max_sweeps)
    return int(min(max_sweeps, max_work / max(int(chain.attrs.get("work_per_sweep", 1)), 1)))


def pilot_summary(case: Case, pilots: list[xr.Dataset]) -> tuple[ChainSummary, int]:
    """The summary of the pilots' second halves (the first is burn-in), and the sweeps per chain
    it holds: what the first planning round reads."""
    pk = case.packing
    half = [pk.from_grid(ds["W_batch"].values)[ds.sizes["batch"] // 2:] for ds in pilots]
    batch_size = int(pilots[0].attrs["batch_size"])
    s = summarise(np.stack(half), np.stack([pk.from_grid(ds["W_var"].values) for ds in pilots]), batch_size)
    return s, half[0].shape[0] * batch_size


def plan_sweeps(case: Case, pilots: list[xr.Dataset], target: PrecisionTarget, F_ref: float, shares: int,
                min_sweeps: int, max_sweeps: int, batches: int, ess_wanted: float | None = None,
                max_work: float | None = None) -> dict:
    """First planning round: sweeps per chain so that the merged chains meet `target` on every
    grain's G and have an ESS of at least `ess_wanted` on every grain.

    G = (W - W0)/F_ref: the error budget F_ref * wanted / sqrt(shares) goes to W (shares = 2
    when a loaded and an unloaded W share it). From the second half of the pilots (the first
    is burn-in): err(n) = err_pilot * sqrt(n_pilot / n), err = max(within-chain batch means,
    spread of chain means), as in the merge, and ESS(n) = ESS_pilot * n / n_pilot with the
    pilot's ESS = var(W) / err^2 (the spread of the chains counts); R-hat's length from the same
    ESS, times `rhat_plan_share`. Returns the sweeps (the need, at least min_sweeps and at most
    the cap, rounded up by `chain_layout`), the batches they are stored in, the sweeps needed,
    and whether the cap binds.
    """
    s, n_pilot = pilot_summary(case, pilots)
    share = rhat_plan_share(case, str(pilots[0].attrs.get("sampler", "")))
    need = _sweeps_needed(s, n_pilot, target, F_ref, shares, ess_wanted, s.ess, len(pilots), batches,
                          rhat_share=share)
    cap = max(sweep_cap(pilots[0], max_sweeps, max_work), min_sweeps)
    first_round_cap = max(int(FIRST_ROUND_SHARE * cap), min_sweeps)
    batch_size, n_batches = chain_layout(int(np.ceil(min(max(need, min_sweeps), first_round_cap))), batches)
    return {"sweeps": batch_size * n_batches, "batches": n_batches, "required_sweeps": need,
            "cap_hit": bool(need > cap), "cap": int(cap), "first_round_cap": int(first_round_cap),
            "pilot_sweeps_used": int(n_pilot), "rhat_share": share}


def chain_layout(sweeps: int, batches: int) -> tuple[int, int]:
    """(batch size, number of batches) of a chain of at least `sweeps` sweeps that stores
    `batches` to 2 `batches` batch means, a multiple of 32 (the coarse batches of the error):
    the fewest batches that run less than 1/32 past `sweeps`, else the shortest chain. With
    1024 batches there always are such; rounding up to a multiple of `batches` sweeps instead
    ran 5120 sweeps for a plan of 4207."""
    best = None
    for groups in range(batches // 32, 2 * batches // 32 + 1):
        size = max(1, -(-sweeps // (32 * groups)))
        if best is None or size * 32 * groups < best[0] * best[1]:
            best = (size, 32 * groups)
        if 32 * (best[0] * best[1] - sweeps) < sweeps:
            break
    return best


def plan_extension(case: Case, chains: list[xr.Dataset], target: PrecisionTarget, F_ref: float, shares: int,
                   max_sweeps: int, ess_wanted: float | None = None, max_work: float | None = None,
                   summary: ChainSummary | None = None) -> dict:
    """Second planning round, from the production chains (and their `summary`, if already
    computed): extra sweeps per chain (a multiple of their batch size, so the extension's
    batches join theirs) when they missed the error target, R-hat or the ESS target; 0 when
    they met all. The total stays within max_sweeps."""
    s = summary if summary is not None else chain_summary(chains, case)
    done = int(chains[0].attrs["sweeps"])
    batch_size = int(chains[0].attrs["batch_size"])
    verdict = converged(s)
    met = target.check(s.mean / F_ref, s.err / F_ref * np.sqrt(shares))[0] if target.active else True
    plan = {"extra_sweeps": 0, "production_sweeps": done, "required_sweeps": float(done), "cap_hit": False,
            "rhat_max": verdict.rhat_max, "ess_bulk_min": verdict.ess_bulk_min, "target_met": bool(met)}
    if verdict.ok and met and (not ess_wanted or verdict.ess_bulk_min >= ess_wanted):
        return plan
    # ESS of the production series, in units of its own length; R-hat's noise falls as 1/ESS of
    # its own series (the batch means' and the folded scores', `statistics` docstring)
    need = _sweeps_needed(s, done, target, F_ref, shares, ess_wanted or 0.0, s.ess_bulk, len(chains),
                          int(chains[0].sizes["batch"]), rhat_ess=(s.ess_means, s.ess_folded))
    if not verdict.ok and verdict.rhat_max > 1.0:
        # R-hat - 1 scales as 1/n for a mode that mixes within the chains: grow until it is under the limit
        need = max(need, done * (verdict.rhat_max - 1.0) / (RHAT_LIMIT - 1.0))
    cap = sweep_cap(chains[0], max_sweeps, max_work)
    room = max(0, cap - done)
    # whole batches: up to the next batch above what is needed, never past the cap
    extra = min(-(-int(max(0.0, need - done)) // batch_size) * batch_size, room // batch_size * batch_size)
    plan.update(extra_sweeps=int(extra), required_sweeps=float(need), cap_hit=bool(need > cap), cap=int(cap))
    return plan


def join_extension(production: xr.Dataset, extension: xr.Dataset | None,
                   second_round: dict | None = None) -> xr.Dataset:
    """One chain from its production run and its extension (same batch size): batches
    concatenated, per-sweep variance pooled about the joint mean, sweeps and CPU added.

    The second planning round's estimate of the sweeps needed, and whether its cap binds, come
    from `second_round` (its plan, which exists whether or not it asked for an extension), else
    from the extension, which carries them."""
    record = second_round if second_round is not None else (extension.attrs if extension is not None else {})
    if "required_sweeps" in record:
        production = production.assign_attrs(
            required_sweeps=float(record["required_sweeps"]),
            cap_hit=int(int(production.attrs.get("cap_hit", 0)) or int(record.get("cap_hit", 0))))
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
            "W_var": W_var.clip(min=0.0), "state": extension["state"]}
    data["force_counts"] = production["force_counts"] + extension["force_counts"]
    joined = xr.Dataset(data, attrs=dict(production.attrs))
    joined.attrs["force_snapshots"] = (int(production.attrs.get("force_snapshots", 0))
                                       + int(extension.attrs.get("force_snapshots", 0)))
    joined.attrs.update(sweeps=n1 + n2, cpu_seconds=float(production.attrs["cpu_seconds"])
                        + float(extension.attrs["cpu_seconds"]), extension_sweeps=n2,
                        cap_hit=int(int(production.attrs.get("cap_hit", 0)) or int(extension.attrs.get("cap_hit", 0))))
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


FORCE_CLASS_ATTRS = {"long_name": "class of contacts (forces.force_classes: region and orientation)", "units": "1"}


def force_distribution(chains: list[xr.Dataset]) -> xr.Dataset:
    """P(f/<f>) per contact class, as a density, from the loaded chains' snapshot counts: the
    mean of the chains' densities, with the standard error of that mean from their spread."""
    edges = FORCE_BIN_WIDTH * np.arange(FORCE_BINS + 1)
    coords = {"force_class": ("force_class", list(FORCE_CLASSES), FORCE_CLASS_ATTRS),
              "f": ("f", edges[:-1] + FORCE_BIN_WIDTH / 2, {"long_name": "bin centre of f/<f>", "units": "1"})}
    attrs = {"long_name": "density P(f/<f>) of the normal contact forces, per class", "units": "1"}
    err_attrs = {"long_name": "standard error of P_f", "units": "1"}
    counts = np.stack([ds["force_counts"].values for ds in chains]).astype(float)   # (C, class, bin + 1)
    totals = counts.sum(axis=2, keepdims=True)
    # a class with no contact (a small packing has no bulk) is NaN throughout, silently
    with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        density = np.where(totals > 0, counts / totals / FORCE_BIN_WIDTH, np.nan)[:, :, :FORCE_BINS]
        P = np.nanmean(density, axis=0)
        err = (np.nanstd(density, axis=0, ddof=1) / np.sqrt(len(chains)) if len(chains) > 1
               else np.full_like(P, np.nan))
        overflow = np.nanmean(counts[:, :, -1] / totals[:, :, 0], axis=0)
    return xr.Dataset({"P_f": (("force_class", "f"), P, attrs),
                       "P_f_err": (("force_class", "f"), err, err_attrs),
                       "P_f_overflow": ("force_class", overflow,
                                        {"long_name": f"fraction of f/<f> >= {edges[-1]:g}", "units": "1"})},
                      coords=coords, attrs={})


def sweeps_needed(chains: list[xr.Dataset]) -> int:
    """The sweeps per chain the planning rounds estimate for every target (error, ESS, R-hat)
    of these chains' packings: the largest chain's `required_sweeps` (the second round's where
    it ran), at most the sweeps run where the targets were met; -1 where no plan was made."""
    need = max((float(ds.attrs.get("required_sweeps", 0.0)) for ds in chains), default=0.0)
    return int(np.ceil(need)) if need > 0 else -1


def merge_chains(case: Case, loaded: list[xr.Dataset], unloaded: list[xr.Dataset] | None = None,
                 config: dict | None = None, warn=True, target: PrecisionTarget | None = None,
                 history: str | None = None, summaries: tuple = (None, None)) -> xr.Dataset:
    """Merge C loaded chains (and C unloaded ones where p2 > 0) into the response dataset.
    `summaries`: the stored summaries of the loaded and the unloaded packings' production
    chains (`summary_dataset`), used where they are of the chains merged."""
    s = stored_summary(loaded, case, summaries[0])
    n = case.packing.n_grains
    verdicts = {"loaded": converged(s)}
    if case.p2 > 0:
        if not unloaded:
            raise ValueError(f"{case.describe()}: p2 > 0 needs the unloaded (F = 0) chains")
        s0 = stored_summary(unloaded, case.unloaded(), summaries[1])
        W0, W0_err = s0.mean, s0.err
        verdicts["baseline"] = converged(s0)
    else:
        W0, W0_err = np.zeros(n), np.zeros(n)
    overall, rhat_chains, ess_chains = Convergence.worst(verdicts)
    pk = case.packing

    def where(grain):
        return (int(pk.layer_of[grain]), int(pk.column_of[grain])) if grain >= 0 else (-1, -1)

    first = loaded[0].attrs
    attrs = provenance(
        history, sampler=first["sampler"], sweeps=int(first["sweeps"]),
        baseline_sweeps=int(unloaded[0].attrs["sweeps"]) if case.p2 > 0 else 0, burn_in=int(first["burn_in"]),
        batch_size=int(first["batch_size"]), chains=len(loaded), seed=int(first["seed"]),
        seeds=[json.loads(ds.attrs["seed_entropy"]) + json.loads(ds.attrs["seed_spawn_key"])
               for ds in loaded + list(unloaded or [])],
        rhat_max=overall.rhat_max, ess_min=overall.ess_bulk_min, ess_bulk_min=overall.ess_bulk_min,
        ess_tail_min=overall.ess_tail_min, converged=int(overall.ok),
        rhat_worst_i=where(overall.rhat_worst)[0], rhat_worst_j=where(overall.rhat_worst)[1],
        rhat_worst_chains=rhat_chains, ess_worst_i=where(overall.ess_worst)[0],
        ess_worst_j=where(overall.ess_worst)[1], ess_worst_chains=ess_chains,
        rhat_limit=RHAT_LIMIT, ess_limit=ESS_LIMIT,
        acceptance=float(np.mean([ds.attrs["acceptance"] for ds in loaded])),
        cpu_seconds=float(sum(ds.attrs["cpu_seconds"] for ds in loaded + list(unloaded or []))),
        sweeps_needed=sweeps_needed(loaded + list(unloaded or [])),
        config=config or {})
    ds = response_dataset(case, s.mean, s.err, W0, W0_err, attrs,
                          extra_vars={"rhat": s.rhat, "ess": s.ess, "ess_bulk": s.ess_bulk, "ess_tail": s.ess_tail,
                                      "tau": s.tau})
    ds = ds.merge(force_distribution(loaded))
    if case.p2 > 0:   # the baseline's: the bulk without the overload's peaks running through it
        ds = ds.merge(force_distribution(unloaded).rename({"P_f": "P_f0", "P_f_err": "P_f0_err",
                                                           "P_f_overflow": "P_f0_overflow"}))
    target = target or PrecisionTarget()
    G, G_err = case.packing.from_grid(ds.G.values), case.packing.from_grid(ds.G_err.values)
    met, worst = target.check(G, G_err)
    ds.attrs.update(target_abs_err=float("nan") if target.abs_err is None else float(target.abs_err),
                    target_rel_err=float("nan") if target.rel_err is None else float(target.rel_err),
                    target_met=int(met) if target.active else -1, target_worst_ratio=worst,
                    cap_hit=int(any(int(d.attrs.get("cap_hit", 0)) for d in loaded + list(unloaded or []))))
    if warn and target.active and not met:
        warnings.warn(f"{case.describe()} MISSED its error target: its worst G error is {worst:.2f} times the "
                      f"target (abs {target.abs_err}, rel {target.rel_err})"
                      + ("; the sweep cap max_sweeps was hit" if ds.attrs["cap_hit"] else ""),
                      TargetMissedWarning, stacklevel=2)
    if warn and not overall.ok:
        warnings.warn(f"{case.describe()} has NOT converged: rhat_max={overall.rhat_max:.4f} (limit {RHAT_LIMIT}) "
                      f"at grain {where(overall.rhat_worst)} of the {rhat_chains} chains, bulk ess_min="
                      f"{overall.ess_bulk_min:.0f} (limit {ESS_LIMIT:.0f}) at grain {where(overall.ess_worst)} of the "
                      f"{ess_chains} chains; run longer chains"
                      + (f" (the planning estimates {attrs['sweeps_needed']} sweeps per chain, against "
                         f"{attrs['sweeps']} run)" if attrs["sweeps_needed"] > 0 else ""),
                      NotConvergedWarning, stacklevel=2)
    return ds


def exact_dataset(case: Case, history: str | None = None) -> xr.Dataset:
    """The exact response as a dataset; in the q-model regime it also holds the rationals,
    as strings "p/q" on the (i, j) grid ("" where G = 0 or no grain exists)."""
    result = exact_response(case.packing, case.loads, mu=case.mu)
    zeros = np.zeros(case.packing.n_grains)
    attrs = provenance(history, sampler="exact", sweeps=0, chains=0, seed=0, rhat_max=1.0, ess_min=float("inf"),
                       ess_bulk_min=float("inf"), ess_tail_min=float("inf"), converged=1,
                       exact_method=result["method"])
    ds = response_dataset(case, result["W"], zeros, result["W0"], zeros, attrs)
    if result["G_rational"] is not None:
        grid = np.full((case.packing.N + 1, case.packing.P), "", dtype=object)
        grid[case.packing.layer_of, case.packing.column_of] = result["G_rational"]
        ds["G_rational"] = (("i", "j"), grid, {"long_name": "response G as an exact rational p/q", "units": "1"})
    return ds
