"""response.py: chain-length plans, the precision target, and the merge that judges a case."""
import warnings

import numpy as np
import pytest
import xarray as xr
from hypothesis import given
from hypothesis import strategies as st

from hexresponse.case import Case
from hexresponse.forces import FORCE_BINS, FORCE_CLASSES
from hexresponse.response import (
    BILLIARD_RHAT_SHARE,
    FIRST_ROUND_SHARE,
    PLAN_SAFETY,
    NotConvergedWarning,
    PrecisionTarget,
    TargetMissedWarning,
    chain_layout,
    join_extension,
    merge_chains,
    plan_extension,
    plan_sweeps,
    sample_chain,
)


def test_plan_sweeps_scales_the_pilot_error_to_the_target():
    """Independent W: the merged error of C chains of n sweeps is sigma/sqrt(C n), so a
    target of half the pilot's error needs four times the pilot's (used) sweeps. The plan
    takes the worst grain of max(within, between), so it may ask for a little more."""
    case = Case.build(3, 2.0, 0.0, 1.0)
    pk = case.packing
    rng = np.random.default_rng(1)
    C, B, size = 48, 64, 20
    pilots = []
    for _ in range(C):
        W = rng.normal(1.0, 0.2, (B * size, pk.n_grains))
        batch = W.reshape(B, size, -1).mean(axis=1)
        pilots.append(xr.Dataset({"W_batch": (("batch", "i", "j"), pk.to_grid(batch)),
                                  "W_var": (("i", "j"), pk.to_grid(W.var(axis=0)))}, attrs={"batch_size": size}))
    n_used = B // 2 * size
    pilot_err = 0.2 / np.sqrt(C * n_used)
    plan = plan_sweeps(case, pilots, PrecisionTarget(abs_err=pilot_err / 2), 1.0, 1, 32, 10 ** 6, 32)
    assert 0.8 <= plan["required_sweeps"] / (4 * n_used * PLAN_SAFETY) <= 2.0
    assert plan["sweeps"] % 32 == 0 and not plan["cap_hit"]
    # past the cap, the first round runs its share of it and leaves the rest to the second
    capped = plan_sweeps(case, pilots, PrecisionTarget(abs_err=pilot_err / 100), 1.0, 1, 32, 4096, 32)
    assert capped["cap_hit"] and capped["first_round_cap"] == int(FIRST_ROUND_SHARE * 4096)
    assert capped["first_round_cap"] <= capped["sweeps"] < 4096
    none = plan_sweeps(case, pilots, PrecisionTarget(), 1.0, 1, 640, 4096, 32)
    assert none["sweeps"] == 640 and not none["cap_hit"]


@given(st.integers(1, 10 ** 6), st.sampled_from([32, 64, 1024]))
def test_a_chain_layout_reaches_the_sweeps_with_whole_batch_groups_and_little_to_spare(sweeps, batches):
    """At least the planned sweeps in `batches` to 2 `batches` batches, in groups of 32 (the
    coarse batches); with 1024 batches less than 1/32 past the plan, and never past what
    rounding up to a multiple of `batches` sweeps runs (5120 sweeps for a plan of 4097)."""
    size, n = chain_layout(sweeps, batches)
    assert size * n >= sweeps and batches <= n <= 2 * batches and n % 32 == 0
    assert size * n <= -(-sweeps // batches) * batches
    if batches == 1024 and sweeps >= batches:
        assert 32 * (size * n - sweeps) < sweeps


def test_a_plan_stores_its_batches_and_wastes_under_a_thirty_second():
    case = Case.build(3, 2.0, 0.0, 1.0)
    pilots = _chains(case, [0.0] * 4, B=64, size=20)
    plan = plan_sweeps(case, pilots, PrecisionTarget(), 1.0, 1, 4097, 10 ** 6, 1024)
    assert (plan["sweeps"], plan["batches"]) == (4 * 1056, 1056)
    chain = sample_chain(case, "hitandrun", plan["sweeps"], 0, plan["batches"], 1, 0)
    assert chain.sizes["batch"] == 1056 and int(chain.attrs["batch_size"]) == 4


def test_precision_target_checks_absolute_and_relative_errors():
    G = np.array([0.5, 0.1, 0.01, 0.2])
    err = np.array([0.004, 0.004, 0.004, 0.0])      # the last grain has no error bar
    assert PrecisionTarget(abs_err=0.005).check(G, err) == (True, pytest.approx(0.8))
    assert not PrecisionTarget(abs_err=0.003).check(G, err)[0]
    relative = np.array([False, True, False, True])
    met, worst = PrecisionTarget(abs_err=0.005, rel_err=0.03, relative=relative).check(G, err)
    assert not met and worst == pytest.approx(0.004 / 0.003)   # 3% of 0.1 on grain 1
    assert not PrecisionTarget().active and PrecisionTarget().check(G, err)[0]


# a synthetic chain's contact-force counts (P(f) is not what these tests are about)
NO_COUNTS = (("force_class", "force_bin"), np.zeros((len(FORCE_CLASSES), FORCE_BINS + 1), np.int64))


def _chains(case, offsets, seed=0, B=1024, size=2):
    """Synthetic chain datasets: independent normal W around 1 + offset per chain."""
    pk = case.packing
    rng = np.random.default_rng(seed)
    out = []
    for offset in offsets:
        W = 1.0 + offset + rng.normal(0.0, 0.1, (B * size, pk.n_grains))
        batch = W.reshape(B, size, -1).mean(axis=1)
        out.append(xr.Dataset({"W_batch": (("batch", "i", "j"), pk.to_grid(batch)),
                               "W_var": (("i", "j"), pk.to_grid(W.var(axis=0))), "force_counts": NO_COUNTS},
                              attrs={"batch_size": size, "sampler": "synthetic", "sweeps": B * size, "burn_in": 0,
                                     "seed": 0, "seed_entropy": "[0]", "seed_spawn_key": "[0]", "acceptance": 1.0,
                                     "cpu_seconds": 1.0}))
    return out


def test_merge_warns_once_through_warnings_when_chains_disagree():
    case = Case.build(3, 2.0, 0.0, 1.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        good = merge_chains(case, _chains(case, [0.0] * 4))
    assert int(good.attrs["converged"]) == 1 and not caught
    with pytest.warns(NotConvergedWarning, match="has NOT converged") as caught:
        bad = merge_chains(case, _chains(case, [0.0, 0.0, 0.0, 0.5]))
    assert len(caught) == 1 and int(bad.attrs["converged"]) == 0
    assert int(bad.attrs["sweeps_needed"]) == -1 and "planning estimates" not in str(caught[0].message)
    # with a plan, the report names the sweeps per chain the slowest packing's chains would need
    planned = [ds.assign_attrs(required_sweeps=r) for ds, r in zip(_chains(case, [0.0, 0.0, 0.0, 0.5]),
                                                                  (9000.5, 9000.5, 12000.2, 9000.5))]
    with pytest.warns(NotConvergedWarning, match="estimates 12001 sweeps per chain, against 2048 run"):
        assert int(merge_chains(case, planned).attrs["sweeps_needed"]) == 12001
    with pytest.warns(TargetMissedWarning, match="MISSED its error target"):
        merge_chains(case, _chains(case, [0.0] * 4), target=PrecisionTarget(abs_err=1e-6))


def test_response_dataset_follows_cf_conventions():
    case = Case.build(3, 1.0, 1.0, 2.0, P=5)
    loaded = [sample_chain(case, "hitandrun", 64, 0, 32, 1, c) for c in range(2)]
    unloaded = [sample_chain(case.unloaded(), "hitandrun", 64, 0, 32, 1, c) for c in range(2)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NotConvergedWarning)
        ds = merge_chains(case, loaded, unloaded, history="test")
    assert ds.attrs["Conventions"].startswith("CF-1.") and ds.attrs["history"] == "test"
    for key in ("title", "source", "references"):
        assert ds.attrs[key]
    for name in list(ds.data_vars) + list(ds.coords):
        assert {"long_name", "units"} <= set(ds[name].attrs), name
    assert ds.G.attrs["units"] == "1" and ds.W.attrs["units"] == "force"


def test_plan_sweeps_asks_for_the_ess_target():
    """Independent W: a pilot of C chains x n sweeps has an ESS of about C n on every grain,
    so an ESS target of 8 C n needs about 8 n sweeps per chain."""
    case = Case.build(3, 2.0, 0.0, 1.0)
    pilots = _chains(case, [0.0] * 8, B=64, size=20)
    n_used = 32 * 20
    plan = plan_sweeps(case, pilots, PrecisionTarget(), 1.0, 1, 32, 10 ** 6, 32, ess_wanted=8 * 8 * n_used)
    # the worst grain of max(within, between) errors over 8 chains asks for up to ~2x more
    assert 0.7 <= plan["required_sweeps"] / (8 * n_used) <= 3.0


def test_plan_sweeps_plans_for_rhat_to_pass_on_every_grain():
    """With only a trivial ESS floor the plan still asks for the length at which R-hat passes on
    every grain with 95% (`statistics.sweeps_for_rhat`): for independent W on the ~20 grains of
    this packing, a bulk ESS of about 1000-2000 each, with 1024 stored batches, and up to 2x
    more because the pilots' ESS, var(W) / max(within, between)^2, is noisy and errs low."""
    case = Case.build(3, 2.0, 0.0, 1.0)
    pilots = _chains(case, [0.0] * 8, B=64, size=20)
    n_used = 32 * 20
    plan = plan_sweeps(case, pilots, PrecisionTarget(), 1.0, 1, 32, 10 ** 6, 1024, ess_wanted=1.0)
    planned_ess = plan["required_sweeps"] / n_used * (8 * n_used)
    assert 700 <= planned_ess <= 4000


def test_the_first_round_plans_the_billiards_rhat_at_its_share_and_nothing_else():
    """The same pilots labelled hit-and-run (frictionless) plan R-hat at BILLIARD_RHAT_SHARE of
    what they plan labelled Metropolis, or with friction; an error target that binds plans the
    same either way."""
    case = Case.build(3, 1.0, 1.0, 2.0, P=5)
    frictional = Case.build(3, 1.0, 1.0, 2.0, P=5, mu=0.3)
    pilots = _chains(case, [0.0] * 8, B=64, size=20)

    def plan(sampler, target=None, on=case):
        labelled = [ds.assign_attrs(sampler=sampler) for ds in pilots]
        return plan_sweeps(on, labelled, target or PrecisionTarget(), 1.0, 1, 32, 10 ** 7, 1024, ess_wanted=1.0)

    whole = plan("metropolis")
    billiard = plan("hitandrun")
    assert whole["rhat_share"] == 1.0 and billiard["rhat_share"] == BILLIARD_RHAT_SHARE < 1.0
    assert billiard["required_sweeps"] == pytest.approx(BILLIARD_RHAT_SHARE * whole["required_sweeps"])
    assert plan("hitandrun", on=frictional)["required_sweeps"] == pytest.approx(whole["required_sweeps"])
    # an error target 10x tighter than the pilots' error needs ~100x their sweeps, far past R-hat's need
    tight = PrecisionTarget(abs_err=float(pilots[0]["W_var"].max()) ** 0.5 / np.sqrt(8 * 32 * 20) / 10)
    assert plan("hitandrun", tight)["required_sweeps"] == pytest.approx(plan("metropolis", tight)["required_sweeps"])
    assert plan("metropolis", tight)["required_sweeps"] > 10 * whole["required_sweeps"]


def test_extension_round_is_empty_for_good_chains_and_sized_for_bad_ones():
    case = Case.build(3, 2.0, 0.0, 1.0)
    good = _chains(case, [0.0] * 4)
    plan = plan_extension(case, good, PrecisionTarget(abs_err=1.0), 1.0, 1, 10 ** 6)
    assert plan["extra_sweeps"] == 0 and plan["target_met"]
    bad = _chains(case, [0.0, 0.0, 0.0, 0.2])
    plan = plan_extension(case, bad, PrecisionTarget(abs_err=1.0), 1.0, 1, 10 ** 6)
    assert plan["extra_sweeps"] > 0 and plan["extra_sweeps"] % 2 == 0     # whole batches of 2 sweeps
    capped = plan_extension(case, bad, PrecisionTarget(abs_err=1.0), 1.0, 1, 2048 + 100)
    assert capped["extra_sweeps"] == 100 and capped["cap_hit"]


def test_the_second_round_plans_r_hat_from_each_tests_own_series(monkeypatch):
    """The second round reads the bulk R-hat's noise from the batch means' ESS and the tail's
    from the folded scores' ESS, not the bulk ESS for both (what the first round must use)."""
    import hexresponse.response as response
    from hexresponse.response import chain_summary
    case = Case.build(3, 2.0, 0.0, 1.0)
    bad = _chains(case, [0.0, 0.0, 0.0, 0.2])
    seen = []

    def recording(ess_bulk, sweeps, chains, batches, passing, ess_folded=None):
        seen.append((np.asarray(ess_bulk), ess_folded))
        return 0.0
    monkeypatch.setattr(response, "sweeps_for_rhat", recording)
    plan_extension(case, bad, PrecisionTarget(abs_err=1.0), 1.0, 1, 10 ** 6, ess_wanted=1.0)
    s = chain_summary(bad, case)
    (bulk, folded), = seen
    assert np.array_equal(bulk, s.ess_means[s.informative])
    assert folded is not None and np.array_equal(folded, s.ess_folded[s.informative])


def test_an_extension_joins_its_chain_as_one_longer_chain():
    case = Case.build(3, 2.0, 0.0, 1.0)
    pk = case.packing
    rng = np.random.default_rng(3)
    W = 1.0 + rng.normal(0.0, 0.1, (64 * 10, pk.n_grains)) + np.linspace(0, 0.3, 640)[:, None]

    def chain(rows, stage):
        batch = W[rows].reshape(-1, 10, pk.n_grains).mean(axis=1)
        return xr.Dataset({"W_batch": (("batch", "i", "j"), pk.to_grid(batch)),
                           "W_var": (("i", "j"), pk.to_grid(W[rows].var(axis=0))),
                           "state": ("variable", np.full(3, float(stage))), "force_counts": NO_COUNTS},
                          attrs={"batch_size": 10, "sweeps": W[rows].shape[0], "cpu_seconds": 1.0, "stage": stage})
    joined = join_extension(chain(slice(0, 400), 1), chain(slice(400, 640), 2))
    whole = chain(slice(0, 640), 1)
    assert joined.sizes["batch"] == 64 and joined.attrs["sweeps"] == 640 and joined.attrs["cpu_seconds"] == 2.0
    assert np.allclose(joined["W_batch"].values, whole["W_batch"].values, equal_nan=True)
    assert np.allclose(joined["W_var"].values, whole["W_var"].values, equal_nan=True)
    assert float(joined["state"][0]) == 2.0
    assert join_extension(whole, whole.isel(batch=slice(0, 0))) is whole


@pytest.mark.parametrize("extra", [0, 64])
def test_extension_job_writes_a_chain_file_that_joins(tmp_path, extra):
    """Through the job and netCDF: an empty extension (no sweeps planned) and a real one."""
    import json

    from hexresponse.grid import ChainSpec
    from hexresponse.io import write_atomic
    from hexresponse.jobs import extension_job
    from hexresponse.samplers import prepare, save_setup
    case = Case.build(3, 1.0, 1.0, 2.0, P=5)
    spec = ChainSpec(case, "hitandrun", 32, 32, 1)
    save_setup(prepare(case, "hitandrun"), tmp_path / "setup.npz")
    write_atomic(sample_chain(case, "hitandrun", 64, 0, 32, 1, 0), tmp_path / "chain0.nc")
    plan = {"extra_sweeps": extra, "cap_hit": False, "required_sweeps": 1234.0}
    (tmp_path / "plan.json").write_text(json.dumps(plan))
    extension_job(spec, 0, tmp_path / "setup.npz", tmp_path / "chain0.nc", tmp_path / "plan.json",
                  tmp_path / "extension0.nc")
    joined = join_extension(xr.load_dataset(tmp_path / "chain0.nc"), xr.load_dataset(tmp_path / "extension0.nc"))
    assert joined.attrs["sweeps"] == 64 + extra and joined.sizes["batch"] == 32 + extra // 2
    # the second round's estimate of the sweeps needed rides on the joined chain, to the merge
    assert joined.attrs["required_sweeps"] == 1234.0


def test_a_second_round_without_extension_still_reports_its_estimate_and_cap(tmp_path):
    """A packing whose second round could add nothing (its cap leaves no room) runs no extension
    job; the merge reads that round's estimate of the sweeps needed, and its cap, from the plan."""
    import json

    from hexresponse.io import write_atomic
    from hexresponse.jobs import _chains as chain_files_joined
    case = Case.build(3, 2.0, 0.0, 1.0)
    paths = []
    for k, ds in enumerate(_chains(case, [0.0, 0.0, 0.0, 0.5])):
        paths.append(tmp_path / f"chain{k}.nc")
        write_atomic(ds.assign_attrs(cap_hit=0, required_sweeps=3000.0), paths[-1])
    plan = tmp_path / "extension_plan.json"
    plan.write_text(json.dumps({"extra_sweeps": 0, "required_sweeps": 5e5, "cap_hit": True}))
    with pytest.warns(NotConvergedWarning, match="500000 sweeps per chain"):
        merged = merge_chains(case, chain_files_joined(paths, [], str(plan)))
    assert int(merged.attrs["sweeps_needed"]) == 500000 and int(merged.attrs["cap_hit"]) == 1
    # without the plan, the first round's estimate is all there is
    with pytest.warns(NotConvergedWarning):
        first = merge_chains(case, chain_files_joined(paths, []))
    assert int(first.attrs["sweeps_needed"]) == 3000 and int(first.attrs["cap_hit"]) == 0


@pytest.mark.filterwarnings("ignore::hexresponse.response.NotConvergedWarning")
def test_the_merge_reuses_a_stored_summary_of_the_same_chains_and_only_of_them(tmp_path):
    """The second round stores the production chains' summary; the merge must give the same
    dataset from it as from the chains, read it only for the very chains it names (an extension
    adds sweeps), and really read it (a tampered summary shows)."""
    from hexresponse.io import write_atomic
    from hexresponse.response import chain_summary, summary_dataset
    case = Case.build(3, 1.0, 1.0, 2.0, P=5)
    loaded = [sample_chain(case, "hitandrun", 64, 0, 32, 1, c) for c in range(4)]
    unloaded = [sample_chain(case.unloaded(), "hitandrun", 64, 0, 32, 1, c) for c in range(4)]
    stored = []
    for name, chains, packing in (("loaded", loaded, case), ("unloaded", unloaded, case.unloaded())):
        write_atomic(summary_dataset(chain_summary(chains, packing), chains), tmp_path / f"{name}.nc")
        stored.append(xr.load_dataset(tmp_path / f"{name}.nc"))
    fresh = merge_chains(case, loaded, unloaded, history="test")
    reused = merge_chains(case, loaded, unloaded, history="test", summaries=tuple(stored))
    for name in fresh.data_vars:
        assert np.array_equal(fresh[name].values, reused[name].values, equal_nan=True), name
    assert fresh.attrs["rhat_max"] == reused.attrs["rhat_max"]
    # other chains (more sweeps, as a chain joined with its extension) are summarised afresh
    longer = [sample_chain(case, "hitandrun", 96, 0, 32, 1, c) for c in range(4)]
    assert np.array_equal(merge_chains(case, longer, unloaded, summaries=tuple(stored))["W"].values,
                          merge_chains(case, longer, unloaded)["W"].values, equal_nan=True)
    # and a summary of these chains is what the merge reads
    tampered = stored[0].copy(deep=True)
    tampered["mean"] += 1.0
    shifted = merge_chains(case, loaded, unloaded, summaries=(tampered, stored[1]))
    assert np.nanmax(np.abs(shifted["W"].values - fresh["W"].values - 1.0)) < 1e-12


def test_a_file_of_another_format_version_is_refused_by_name(tmp_path):
    """Files carry layout.FORMAT_VERSION; another version's (or one with none) is refused in one
    line naming it, where it is read, not misread."""
    from hexresponse.io import OtherVersion, read_dataset, write_atomic
    from hexresponse.layout import FORMAT_VERSION
    case = Case.build(2, 1.0, 1.0, 3.0)
    chain = sample_chain(case, "hitandrun", 32, 0, 32, 0, 0)
    write_atomic(chain, tmp_path / "chain.nc")
    assert int(read_dataset(tmp_path / "chain.nc").attrs["format_version"]) == FORMAT_VERSION
    for name, version in (("old.nc", FORMAT_VERSION - 1), ("none.nc", None)):
        ds = chain.assign_attrs(format_version=version) if version is not None else chain
        ds.to_netcdf(tmp_path / name)
        with pytest.raises(OtherVersion) as err:
            read_dataset(tmp_path / name)
        assert str(tmp_path / name) in str(err.value) and "delete it and rerun" in str(err.value)
