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


def test_plan_sweeps_scales_the_pilot_error_to_the_target():
    """Independent W: the merged error of C chains of n sweeps is sigma/sqrt(C n), so a
    target of half the pilot's error needs four times the pilot's (used) sweeps. The plan
    takes the worst grain of max(within, between), so it may ask for a little more."""
    from hexresponse.case import Case
    from hexresponse.response import PLAN_SAFETY, PrecisionTarget, plan_sweeps
    import xarray as xr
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
    capped = plan_sweeps(case, pilots, PrecisionTarget(abs_err=pilot_err / 100), 1.0, 1, 32, 4096, 32)
    assert capped["sweeps"] == 4096 and capped["cap_hit"]
    none = plan_sweeps(case, pilots, PrecisionTarget(), 1.0, 1, 640, 4096, 32)
    assert none["sweeps"] == 640 and not none["cap_hit"]


def test_precision_target_checks_absolute_and_relative_errors():
    from hexresponse.response import PrecisionTarget
    G = np.array([0.5, 0.1, 0.01, 0.2])
    err = np.array([0.004, 0.004, 0.004, 0.0])      # the last grain has no error bar
    assert PrecisionTarget(abs_err=0.005).check(G, err) == (True, pytest.approx(0.8))
    assert not PrecisionTarget(abs_err=0.003).check(G, err)[0]
    relative = np.array([False, True, False, True])
    met, worst = PrecisionTarget(abs_err=0.005, rel_err=0.03, relative=relative).check(G, err)
    assert not met and worst == pytest.approx(0.004 / 0.003)   # 3% of 0.1 on grain 1
    assert not PrecisionTarget().active and PrecisionTarget().check(G, err)[0]
