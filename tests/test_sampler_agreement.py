"""The two samplers agree with each other at N = 10, P = 21, p1 = p2 = 1, F = 10, rigid wall.

Slow (about 4 minutes on 2 cores): run by hand with `.venv/bin/python -m pytest -m slow`.
16 chains per sampler, so that the between-chain error of the slowly mixing Metropolis
is itself well estimated; |z| <= 4 is required on every grain.
"""
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from hexresponse.case import Case
from hexresponse.samplers import run_chain
from hexresponse.statistics import response_and_error, summarise

CHAINS = 16
SWEEPS = {"metropolis": 100_000, "hitandrun": 20_000}


def _chain(args):
    case, sampler, chain = args
    return run_chain(case, sampler, SWEEPS[sampler], SWEEPS[sampler] // 5, 128, 99, chain)


def response(case, sampler):
    out = []
    with ProcessPoolExecutor(2) as pool:
        for target in (case, case.unloaded()):
            results = list(pool.map(_chain, [(target, sampler, c) for c in range(CHAINS)]))
            out.append(summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                                 results[0].batch_size))
    loaded, unloaded = out
    G, err = response_and_error(loaded.mean, loaded.err, unloaded.mean, unloaded.err, case.F)
    return G, err, loaded.informative


@pytest.mark.slow
def test_metropolis_and_hitandrun_agree_under_pressure():
    case = Case.build(10, 1.0, 1.0, 10.0)
    G_m, e_m, inf = response(case, "metropolis")
    G_h, e_h, _ = response(case, "hitandrun")
    z = (G_m - G_h)[inf] / np.hypot(e_m, e_h)[inf]
    print(f"grains compared: {inf.sum()}, max |z| = {np.abs(z).max():.2f}, rms z = {np.sqrt(np.mean(z**2)):.2f}")
    assert inf.sum() > 200
    assert np.abs(z).max() <= 4.0
