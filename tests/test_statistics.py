"""Diagnostics against series whose answers are known."""
import numpy as np
import pytest

from hexresponse.statistics import converged, ess, ess_bulk, rhat, rhat_failure, split_rhat, summarise, sweeps_for_rhat


def ar1(rho, shape, seed):
    rng = np.random.default_rng(seed)
    x = np.zeros(shape)
    noise = rng.normal(size=shape)
    x[:, 0] = noise[:, 0] / np.sqrt(1 - rho ** 2)
    for t in range(1, shape[1]):
        x[:, t] = rho * x[:, t - 1] + noise[:, t]
    return x


@pytest.mark.parametrize("rho", [0.0, 0.5, 0.9])
def test_ess_of_ar1_matches_theory(rho):
    x = ar1(rho, (4, 20000), seed=1)
    expected = x.size * (1 - rho) / (1 + rho)
    assert ess(x) == pytest.approx(expected, rel=0.1)


def test_split_rhat_flags_chains_that_disagree():
    x = ar1(0.5, (4, 2000), seed=2)
    assert split_rhat(x[:, :, None])[0] < 1.01
    shifted = x + np.array([0, 0, 0, 1.0])[:, None]
    assert split_rhat(shifted[:, :, None])[0] > 1.05
    trending = x + np.linspace(0, 2, 2000)[None, :]
    assert split_rhat(trending[:, :, None])[0] > 1.05


def test_summary_error_sees_a_slow_mode_that_batch_means_miss():
    rng = np.random.default_rng(3)
    offsets = np.array([-1.0, 1.0, -1.0, 1.0])          # each chain stuck in one mode
    batch_means = offsets[:, None, None] + 0.01 * rng.normal(size=(4, 64, 1))
    s = summarise(batch_means, np.full((4, 1), 1.0), batch_size=10)
    assert s.err[0] == pytest.approx(s.err_between[0])
    assert s.err[0] > 10 * s.err_within[0]
    verdict = converged(s)
    assert not verdict.ok and verdict.rhat_max > 1.5


# --- the diagnostics at the grid's scale: 3000 grains, 4 chains of 1024 batch means -----
GRAINS, CHAINS, BATCHES = 3000, 4, 1024


def verdict_of(batch_means):
    s = summarise(batch_means, np.ones((batch_means.shape[0], batch_means.shape[2])), batch_size=1)
    return s, converged(s)


def ar1_batch_means(rho, batch_size, seed):
    """(CHAINS, BATCHES, GRAINS) batch means of AR(1) series of BATCHES * batch_size sweeps."""
    from scipy.signal import lfilter
    rng = np.random.default_rng(seed)
    out = np.empty((CHAINS, BATCHES, GRAINS))
    for block in np.array_split(np.arange(GRAINS), 30):
        noise = rng.normal(size=(CHAINS, block.size, BATCHES * batch_size))
        x = lfilter([1.0], [1.0, -rho], noise, axis=-1)
        out[:, :, block] = x.reshape(CHAINS, block.size, BATCHES, batch_size).mean(axis=-1).transpose(0, 2, 1)
    return out


@pytest.mark.parametrize("rho,batch_size", [(0.0, 1), (0.8, 32)])
def test_independent_and_ar1_chains_pass_on_every_grain(rho, batch_size):
    """Independent draws, and AR(1) chains with tau_int = 9 sweeps stored as batch means of 32
    sweeps (the pipeline's storage), pass R-hat <= 1.01 and bulk ESS >= 400 on all 3000 grains."""
    _, verdict = verdict_of(ar1_batch_means(rho, batch_size, seed=11))
    assert verdict.ok, verdict
    assert verdict.rhat_max < 1.01 and verdict.ess_bulk_min > 400


def test_a_planted_slow_mode_fails():
    """Chain means offset on 5 grains by 6 standard errors of a chain mean (R-hat <= 1.01 sees
    offsets of about 4.5 standard errors with 4 x 1024 batches), or a mode with an
    autocorrelation of 1000 batches: either fails, and the worst grain is a planted one."""
    rng = np.random.default_rng(12)
    planted = np.array([7, 100, 1500, 2222, 2999])
    se = 1 / np.sqrt(BATCHES)
    for slow in ("offset", "ar1"):
        x = rng.normal(size=(CHAINS, BATCHES, GRAINS))
        if slow == "offset":
            x[:, :, planted] += 6 * se * np.array([1.0, -1.0, 1.0, -1.0])[:, None, None]
        else:
            x[:, :, planted] = ar1(0.999, (CHAINS * planted.size, BATCHES), seed=13).reshape(
                CHAINS, planted.size, BATCHES).transpose(0, 2, 1)
        _, verdict = verdict_of(x)
        assert not verdict.ok, slow
        assert verdict.rhat_worst in planted or verdict.ess_worst in planted


def test_a_mode_too_small_for_rhat_is_absorbed_by_the_error_bar():
    """Offsets of 2 standard errors are invisible to R-hat on a few of 3000 grains (and to any
    test with 4 chains), but the error bar, the larger of within- and between-chain errors,
    grows with them: the true mean 0 stays within about 2 G_err."""
    rng = np.random.default_rng(14)
    x = rng.normal(size=(CHAINS, BATCHES, GRAINS))
    planted = np.arange(0, GRAINS, 100)
    x[:, :, planted] += 2 / np.sqrt(BATCHES) * np.array([1.0, -1.0, 1.0, -1.0])[:, None, None]
    s, verdict = verdict_of(x)
    assert verdict.rhat_max < 1.01                     # invisible to R-hat
    ratio = s.err / s.err_within
    assert np.median(ratio[planted]) > 1.8 and np.median(np.delete(ratio, planted)) < 1.1
    assert np.all(np.abs(s.mean[planted]) < 3.5 * s.err[planted])


@pytest.mark.slow
def test_independent_chains_pass_with_95_percent_probability():
    rng = np.random.default_rng(15)
    passed = sum(verdict_of(rng.normal(size=(CHAINS, BATCHES, GRAINS)))[1].ok for _ in range(40))
    assert passed >= 38


def test_rank_diagnostics_match_arviz_reference_values():
    """Values from arviz 0.23.4 (az.rhat, az.ess bulk and tail) on a fixed series; our
    estimators agreed with arviz to 1e-14 on 30 AR(1) and log-normal series."""
    from hexresponse.statistics import ess_bulk, ess_tail, rhat
    t = np.arange(200)
    x = np.stack([np.sin(0.1 * t + c) + 0.5 * np.cos(0.37 * t * (c + 1)) + 0.1 * c for c in range(4)])
    assert rhat(x)[0] == pytest.approx(REFERENCE["rhat"], rel=1e-10)
    assert ess_bulk(x)[0] == pytest.approx(REFERENCE["ess_bulk"], rel=1e-10)
    assert ess_tail(x)[0] == pytest.approx(REFERENCE["ess_tail"], rel=1e-10)


def test_ranks_share_ties_as_scipy_does():
    """The rank normalisation's ranks are scipy's average ranks, ties included."""
    from scipy.stats import rankdata

    from hexresponse.statistics import _average_ranks
    rng = np.random.default_rng(3)
    for x in (rng.normal(size=(500, 20)), rng.integers(0, 4, size=(300, 6)).astype(float), np.zeros((8, 2))):
        assert np.array_equal(_average_ranks(x), rankdata(x, axis=0, method="average"))


REFERENCE = {"rhat": 1.024989479633703, "ess_bulk": 55.43109190216889, "ess_tail": 245.19133205583765}


@pytest.mark.parametrize("rho", [0.0, 0.5])
def test_rhat_failure_model_against_simulated_chains(rho):
    """P(R-hat > 1.01) per grain from its bulk ESS (what the planning sums over grains):
    right for independent draws, and never below the simulated rate for AR(1) series."""
    from scipy.signal import lfilter
    rng = np.random.default_rng(21)
    n = 128 if rho == 0 else 256
    x = lfilter([np.sqrt(1 - rho ** 2)], [1.0, -rho], rng.normal(size=(CHAINS, 5000, n)), axis=-1).transpose(0, 2, 1)
    simulated = np.mean(rhat(x) > 1.01)
    modelled = np.mean(rhat_failure(ess_bulk(x), CHAINS, n))
    assert simulated > 0.01  # enough failures among 5000 grains to compare
    assert modelled >= 0.7 * simulated
    if rho == 0:
        assert modelled <= 1.5 * simulated


@pytest.mark.parametrize("lags", [(0.6, 0.0), (0.6, -0.4)], ids=["AR(1)", "oscillating AR(2)"])
def test_rhat_failure_from_its_own_series_ess_counts_the_failures_of_3000_grains(lags):
    """The second round's model: the bulk R-hat's noise from the batch means' ESS, the tail's
    from the folded scores' ESS (`ChainSummary.ess_means`, `ess_folded`). On 3000 grains of 4
    chains x 1024 draws it predicts how many grains exceed R-hat's 99th percentile (30) to within
    a factor 1.6, for AR(1) draws and for draws whose correlation turns negative, as the
    billiard flow's do (rho = 0.43, -0.14, -0.26 at lags 1-3 here). Geyer's bulk ESS, which
    stops at the first negative pair of lags and serves for both tests (what the first round
    uses), predicts 2.1x too many for AR(1) and 10x for the oscillating series (22 and 39
    against 64 and 305, for 30)."""
    from scipy.signal import lfilter
    a, b = lags
    rng = np.random.default_rng(5)
    x = lfilter([1.0], [1.0, -a, -b], rng.normal(size=(CHAINS, 3000, 1224)), axis=-1)[:, :, 200:].transpose(0, 2, 1)
    s = summarise(x, x.var(axis=1), 1)
    limit = np.quantile(s.rhat, 0.99)
    failed = np.sum(s.rhat > limit)
    own = rhat_failure(s.ess_means, CHAINS, 1024, limit, ess_folded=s.ess_folded).sum()
    geyer = rhat_failure(s.ess_bulk, CHAINS, 1024, limit).sum()
    assert failed / 1.6 <= own <= 1.6 * failed
    assert geyer > (1.8 if b == 0 else 6.0) * failed


def test_sweeps_for_rhat_plans_for_every_grain_and_grows_with_the_grain_count():
    """3000 equal grains need a bulk ESS of about 1900 each for R-hat to pass on all of them with
    95%; 30 slow grains among fast ones need less than that on the slow ones, and one grain
    alone about 840 (ESS per grain: 1 per sweep here)."""
    def planned_ess(ess_per_sweep):
        return sweeps_for_rhat(ess_per_sweep, 1.0, CHAINS, 1024, 0.95) * ess_per_sweep.min()

    equal = planned_ess(np.ones(3000))
    few_slow = planned_ess(np.r_[np.ones(30), np.full(3000, 10.0)])
    alone = planned_ess(np.ones(1))
    assert 1600 < equal < 2300
    assert alone < few_slow < 0.75 * equal
    assert 600 < alone < 1000
    assert sweeps_for_rhat(np.array([np.nan]), 100.0, CHAINS, 1024, 0.95) == 0.0
