"""Diagnostics against series whose answers are known."""
import numpy as np
import pytest

from hexresponse.statistics import converged, ess, split_rhat, summarise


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
    ok, rhat_max, _ = converged(s)
    assert not ok and rhat_max > 1.5
