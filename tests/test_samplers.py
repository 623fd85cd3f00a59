"""Both samplers against the exact centroid on tiny cases, and their statistics."""
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from hexresponse import BLAS_CORETYPE, runs_blas_coretype
from hexresponse.case import Case
from hexresponse.exact import exact_response
from hexresponse.feasibility import dispersed_point
from hexresponse.io import OtherVersion
from hexresponse.samplers import SamplerError, dispersed_start, run_chain
from hexresponse.statistics import summarise

TINY_CASES = [
    # (N, P, p1, p2, F): p2 = 0 unconstrained, constrained (F/p1 = 3, 5), pressure
    (3, 7, 2.0, 0.0, 1.0),
    (3, 7, 1.0, 0.0, 3.0),
    (3, 7, 1.0, 0.0, 5.0),
    (2, 5, 1.0, 1.0, 1.0),
    (2, 5, 1.0, 1.0, 3.0),
    (3, 5, 1.0, 1.0, 1.0),
]
WALL_SAMPLERS = [("rigid", "metropolis"), ("rigid", "hitandrun"), ("piston", "hitandrun")]


def sampled_mean(case, sampler, sweeps, chains=4, seed=11):
    results = [run_chain(case, sampler, sweeps, sweeps // 10, 64, seed, c) for c in range(chains)]
    return summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                     results[0].batch_size)


@pytest.mark.parametrize("wall,sampler", WALL_SAMPLERS)
@pytest.mark.parametrize("N,P,p1,p2,F", TINY_CASES)
def test_sampler_matches_exact_centroid(wall, sampler, N, P, p1, p2, F):
    case = Case.build(N, p1, p2, F, P=P, right_wall=wall)
    if wall == "rigid" and (N, P) == (3, 5) and p2 > 0:
        pytest.skip("polytope dimension 10 is beyond the exact solver")
    exact = exact_response(case.packing, case.loads)
    for target, W_exact in ((case, exact["W"]), (case.unloaded(), exact["W0"])):
        if target.F == 0 and p2 == 0:
            continue
        s = sampled_mean(target, sampler, 16000)
        inf = s.informative
        assert inf.sum() >= 3
        z = (s.mean[inf] - W_exact[inf]) / s.err[inf]
        assert np.abs(z).max() <= 4.0, f"{target.describe()} {sampler}: worst z = {np.abs(z).max():.2f}"
        # the constant grains are exact too
        assert np.allclose(s.mean[~inf], W_exact[~inf], atol=1e-9 * max(p1, p2, F))


def test_metropolis_refuses_the_piston_wall_and_names_the_alternative():
    case = Case.build(3, 2.0, 0.0, 1.0, right_wall="piston")
    with pytest.raises(SamplerError, match="hitandrun"):
        run_chain(case, "metropolis", 100, 0, 32, 0, 0)


@pytest.mark.parametrize("sampler", ["metropolis", "hitandrun"])
def test_same_seed_same_stream_and_chains_differ(sampler):
    case = Case.build(4, 1.0, 1.0, 2.0, P=9)
    a = run_chain(case, sampler, 320, 10, 32, 5, 0)
    b = run_chain(case, sampler, 320, 10, 32, 5, 0)
    c = run_chain(case, sampler, 320, 10, 32, 5, 1)
    assert a.batch_means.tobytes() == b.batch_means.tobytes()
    assert not np.array_equal(a.batch_means, c.batch_means)


def test_balance_is_kept_over_a_long_chain():
    case = Case.build(5, 1.0, 1.0, 4.0, P=11)
    for sampler in ("metropolis", "hitandrun"):
        r = run_chain(case, sampler, 2000, 0, 32, 3, 0)
        assert r.max_drift < 1e-9
        W = r.batch_means.mean(axis=0)
        rows = np.add.reduceat(W, case.packing.row_start[:-1])
        assert np.allclose(rows, case.P * case.p2 + case.F, rtol=1e-10)


@pytest.mark.parametrize("wall,N,p2,F", [("rigid", 3, 0.0, 1.0), ("rigid", 6, 1.0, 5.0), ("piston", 6, 1.0, 5.0)])
def test_v_and_patch_modes_are_self_stresses_that_with_wheels_span_the_null_space(wall, N, p2, F):
    from hexresponse.feasibility import analyse
    from hexresponse.samplers import directions
    case = Case.build(N, 1.0, p2, F, right_wall=wall)
    hull = analyse(case.system)
    pos = np.flatnonzero(hull.positive)
    A = case.system.A[:, pos].toarray()
    v = directions.v_modes(case.system, hull.positive).toarray()
    all_wheels = directions.wheel_vectors(case.system)
    wheels = all_wheels[:, pos].toarray()
    wheels = wheels[np.abs(all_wheels[:, np.flatnonzero(~hull.positive)]).sum(axis=1).A1 == 0]
    assert v.shape[0] > 0
    assert np.abs(A @ v.T).max() < 1e-9
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0)
    null_dim = A.shape[1] - np.linalg.matrix_rank(A)
    assert np.linalg.matrix_rank(np.vstack([wheels, v])) == null_dim
    patches = directions.patch_modes(case.system, hull.positive).toarray()
    assert patches.shape[0] > 0 and np.abs(A @ patches.T).max() < 1e-9
    strips = directions.strip_modes(case.system, hull.positive).toarray()
    assert strips.shape[0] > 0 and np.abs(A @ strips.T).max() < 1e-9
    assert np.allclose(np.linalg.norm(strips, axis=1), 1.0)
    if p2 > 0:  # under pressure wheels and patches alone span it too (at p2 = 0 they need the complement)
        assert np.linalg.matrix_rank(np.vstack([wheels, patches])) == null_dim


def test_wall_strips_widen_with_the_rows_and_stay_self_stresses(monkeypatch):
    """Strips twice the last width join while one spans at most WIDE_STRIP_FRACTION of a row;
    with the fraction raised, a small packing gets them, and they balance every grain."""
    from hexresponse.cost import WIDE_STRIPS_FROM_P
    from hexresponse.feasibility import analyse
    from hexresponse.samplers import directions
    assert directions.strip_widths(81) == directions.STRIP_WIDTHS            # N = 40: none added
    # the cost model's Gram budget widens from the row length where the strips do
    assert directions.strip_widths(WIDE_STRIPS_FROM_P - 1) == directions.STRIP_WIDTHS
    assert directions.strip_widths(WIDE_STRIPS_FROM_P) != directions.STRIP_WIDTHS
    assert directions.strip_widths(161) == directions.STRIP_WIDTHS + ((32, 12),)
    assert directions.strip_widths(321) == directions.STRIP_WIDTHS + ((32, 12), (64, 24))
    case = Case.build(16, 1.0, 1.0, 10.0)
    hull = analyse(case.system)
    A = case.system.A[:, hull.positive].toarray()
    narrow = directions.strip_modes(case.system, hull.positive)
    monkeypatch.setattr(directions, "WIDE_STRIP_FRACTION", 1.0)
    assert directions.strip_widths(case.packing.P) == directions.STRIP_WIDTHS + ((32, 12),)
    wide = directions.strip_modes(case.system, hull.positive).toarray()
    assert wide.shape[0] > narrow.shape[0]
    assert np.abs(A @ wide.T).max() < 1e-9 and np.allclose(np.linalg.norm(wide, axis=1), 1.0)


@pytest.mark.parametrize("right_wall", ["rigid", "piston"])
def test_a_loaded_setup_from_its_baselines_direction_set_is_the_one_built_fresh(tmp_path, right_wall):
    from hexresponse.grid import ChainSpec
    from hexresponse.jobs import prepare_job
    from hexresponse.samplers import load_setup, prepare, save_setup
    case = Case.build(4, 1.0, 1.0, 3.0, right_wall=right_wall)
    save_setup(prepare(case.unloaded(), "hitandrun"), tmp_path / "baseline.npz")
    prepare_job(ChainSpec(case, "hitandrun", 32, 32, 1), tmp_path / "shared.npz", tmp_path / "baseline.npz")
    prepare_job(ChainSpec(case, "hitandrun", 32, 32, 1), tmp_path / "fresh.npz")
    shared, fresh = load_setup(case, tmp_path / "shared.npz"), load_setup(case, tmp_path / "fresh.npz")
    for name in ("indptr", "indices", "values"):
        assert np.array_equal(getattr(shared.directions, name), getattr(fresh.directions, name))
    for a, b in zip(shared.directions.groups(), fresh.directions.groups()):
        assert np.array_equal(a, b)
    assert (shared.directions.rates, shared.directions.flow) == (fresh.directions.rates, fresh.directions.flow)
    assert np.array_equal(shared.hull.interior, fresh.hull.interior)  # the hull is the loaded case's own
    baseline = load_setup(case.unloaded(), tmp_path / "baseline.npz")
    assert not np.array_equal(shared.hull.interior, baseline.hull.interior)


def test_a_setup_lends_its_direction_set_only_where_the_same_forces_can_be_positive():
    from hexresponse.samplers import prepare
    from hexresponse.samplers.directions import WALL_RATES
    from hexresponse.samplers.setups import Setup
    case = Case.build(4, 1.0, 1.0, 3.0)
    baseline = prepare(case.unloaded(), "hitandrun")
    assert prepare(case, "hitandrun", shared=baseline).directions is baseline.directions
    mask = baseline.hull.positive.copy()
    mask[np.flatnonzero(mask)[0]] = False  # a hull where one more force is forced to zero
    other = Setup(type(baseline.hull)(baseline.hull.system, mask, baseline.hull.interior, baseline.hull.margin),
                  baseline.directions)
    assert prepare(case, "hitandrun", shared=other).directions is not baseline.directions
    # friction and benchmark options build their own
    assert prepare(case, "hitandrun", {"rates": WALL_RATES}, shared=baseline).directions is not baseline.directions
    friction = Case.build(3, 1.0, 1.0, 3.0, mu=0.3)
    lent = prepare(friction.unloaded(), "hitandrun")
    assert prepare(friction, "hitandrun", shared=lent).directions is not lent.directions


@pytest.mark.parametrize("sampler", ["metropolis", "hitandrun"])
def test_a_saved_setup_and_a_continued_pilot_give_the_same_chain_as_a_fresh_one(tmp_path, sampler):
    from hexresponse.samplers import load_setup, prepare, save_setup
    case = Case.build(4, 1.0, 1.0, 3.0)
    save_setup(prepare(case, sampler), tmp_path / "setup.npz")
    setup = load_setup(case, tmp_path / "setup.npz")
    fresh = run_chain(case, sampler, 256, 0, 32, 5, 1)
    cached = run_chain(case, sampler, 256, 0, 32, 5, 1, setup=setup)
    assert np.array_equal(fresh.batch_means, cached.batch_means)
    # a continuation starts where the pilot stopped, on its own seed stream
    pilot = run_chain(case, sampler, 128, 0, 32, 5, 1, setup=setup)
    more = run_chain(case, sampler, 128, 0, 32, 5, 1, setup=setup, start=pilot.state, stage=1)
    again = run_chain(case, sampler, 128, 0, 32, 5, 1, setup=setup, start=pilot.state, stage=1)
    assert np.array_equal(more.batch_means, again.batch_means)
    assert not np.array_equal(more.batch_means, pilot.batch_means)
    with pytest.raises(SamplerError, match="does not balance"):
        run_chain(case, sampler, 128, 0, 32, 5, 1, setup=setup, start=pilot.state * 2)


@pytest.mark.parametrize("wall,p2,F", [("rigid", 0.0, 1.0), ("rigid", 1.0, 5.0), ("piston", 1.0, 5.0)])
def test_dispersed_starts_are_exact_states_far_apart_and_reproducible(wall, p2, F):
    from hexresponse.feasibility import analyse, dispersed_point
    case = Case.build(5, 1.0, p2, F, right_wall=wall)
    hull = analyse(case.system)
    starts = [dispersed_point(hull, np.random.default_rng(k)) for k in (1, 2)]
    for f in starts:
        assert case.system.residual(f) < 1e-9 * max(1.0, F)
        assert f[hull.positive].min() >= 0.1 * hull.margin * (1 - 1e-9) and np.all(f[~hull.positive] == 0)
    assert np.array_equal(starts[0], dispersed_point(hull, np.random.default_rng(1)))
    spread = np.abs(starts[0] - starts[1]).max()
    assert spread > 10 * np.abs(starts[0] - hull.interior).min()
    # a chain started there is exact too: it runs and keeps balance
    r = run_chain(case, "hitandrun", 320, 0, 32, 1, 0, start=starts[0])
    assert r.max_drift < 1e-9


@pytest.mark.parametrize("rule", ["curvature", "cone"])
@pytest.mark.parametrize("N,P,p1,p2,F", [(3, 7, 2.0, 0.0, 1.0), (3, 7, 1.0, 0.0, 3.0), (2, 5, 1.0, 1.0, 3.0)])
def test_random_walk_proposals_of_metropolis_are_exact(N, P, p1, p2, F, rule):
    """A small proposal scale puts every grain with a cone on the random-walk proposal; the
    chain must still match the exact centroid (|z| <= 4), under either width rule."""
    case = Case.build(N, p1, p2, F, P=P)
    exact = exact_response(case.packing, case.loads)["W"]
    options = {"proposal_scale": 0.5, "proposal_rule": rule}
    results = [run_chain(case, "metropolis", 16000, 1600, 64, 11, c, options=options) for c in range(4)]
    assert results[0].extra["random_walk_grains"] > 0
    s = summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                  results[0].batch_size)
    z = (s.mean[s.informative] - exact[s.informative]) / s.err[s.informative]
    assert np.abs(z).max() <= 4.0


@pytest.mark.parametrize("N,p1,p2,F", [(6, 2.0, 0.0, 1.0), (5, 1.0, 0.5, 3.0)])
def test_the_conditional_curvature_is_the_second_derivative_of_the_log_jacobian(N, p1, p2, F):
    """kappa_g, which sets the random walk's width, is minus the second derivative in q_g of
    sum log W over the free q's, at the reference state (finite differences, other q fixed)."""
    from hexresponse.qcoords import fixed_q
    from hexresponse.samplers import metropolis, prepare

    case = Case.build(N, p1, p2, F)
    setup = prepare(case, "metropolis")
    engine = metropolis.MetropolisEngine(case, setup, setup.hull.interior, proposal_scale=1.0)
    qmap, t = engine.qmap, engine.tables
    q = qmap.q_of(setup.hull.interior)
    W, _ = qmap.loads_and_laterals(q)
    jacobian = np.isnan(fixed_q(case.packing)) & (case.packing.layer_of < N) & (W > 0)
    kappa = metropolis._conditional_curvature(np.append(q, 0.0), np.append(W, 0.0), t.movable, t.row_start,
                                              t.upper_left, t.upper_right, t.layer_of, t.column_of)
    assert kappa.min() >= 0 and kappa.max() > 0
    for m, g in enumerate(t.movable):
        delta = 1e-4 * min(q[g], 1 - q[g])

        def log_jacobian(d, g=g):
            shifted = q.copy()
            shifted[g] += d
            return np.log(qmap.loads_and_laterals(shifted)[0][jacobian]).sum()

        second = (log_jacobian(delta) - 2 * log_jacobian(0.0) + log_jacobian(-delta)) / delta ** 2
        assert -second == pytest.approx(kappa[m], rel=1e-3, abs=1e-6 * kappa.max())
    # the width rule: half-width scale / sqrt(kappa), uniform where that reaches 1
    step = t.step[t.movable]
    assert np.array_equal(np.isinf(step), np.sqrt(kappa) <= 1.0)
    assert np.allclose(step[np.isfinite(step)], 1.0 / np.sqrt(kappa[np.isfinite(step)]))


@numba.njit
def _next_uniform():
    return np.random.random()


@pytest.mark.parametrize("N,P,p1,p2,F", [(6, 13, 2.0, 0.0, 1.0), (6, 13, 1.0, 0.0, 3.0), (5, 11, 1.0, 0.5, 3.0)])
def test_each_metropolis_move_is_the_jacobian_ratio_over_every_free_q(N, P, p1, p2, F):
    """Move by move against a reference in Python: a proposal that makes a lateral negative is
    rejected, otherwise it is accepted with probability min(1, prod W'/prod W) over every
    movable grain (in products, and summed in logarithms as after an underflow); an accepted
    move gives the forward pass's loads and laterals, a rejected one leaves the state bit for
    bit as it was."""
    from hexresponse.samplers import metropolis, prepare
    from hexresponse.samplers.base import _seed_numba

    case = Case.build(N, p1, p2, F, P=P)
    setup = prepare(case, "metropolis")
    engine = metropolis.MetropolisEngine(case, setup, dispersed_point(setup.hull, np.random.default_rng(1)))
    state, tables = engine.state_arrays, engine.tables
    checked = state.lateral if tables.check_laterals else None
    movable = tables.movable
    rng = np.random.default_rng(2)
    outcomes = []
    for trial in range(400):
        g = int(rng.choice(movable))
        q_new = float(rng.uniform())
        before = (state.q.copy(), state.W.copy(), state.lateral.copy())
        q_ref = before[0][:-1].copy()
        q_ref[g] = q_new
        W_ref, lateral_ref = engine.qmap.loads_and_laterals(q_ref)
        ratio = float(np.prod(W_ref[movable] / before[1][movable]))
        copy = [a.copy() for a in before]  # the same move summed in logarithms, as after an underflow
        _seed_numba(trial)
        in_logs = metropolis._metropolis_move(g, q_new, copy[0], copy[1], copy[2] if checked is not None else None,
                                              True, tables, engine.scratch)
        _seed_numba(trial)
        outcome = metropolis._metropolis_move(g, q_new, state.q, state.W, checked, None, tables, engine.scratch)
        _seed_numba(trial)
        u = _next_uniform()
        if abs(lateral_ref.min()) < 1e-12 or abs(ratio - u) < 1e-9:
            continue  # too close to call in floating point
        expected = 1 if lateral_ref.min() < 0 else (0 if ratio >= 1 or u < ratio else 2)
        assert outcome == expected, f"move {trial} of grain {g}: {outcome} instead of {expected} (ratio {ratio})"
        assert in_logs == outcome and np.allclose(copy[1], state.W, rtol=1e-12, atol=1e-14)
        outcomes.append(outcome)
        if outcome == 0:
            assert np.allclose(state.W[:-1], W_ref, rtol=1e-12, atol=1e-14)
            if checked is not None:
                assert np.allclose(state.lateral, lateral_ref, atol=1e-12)
        else:
            assert all(a.tobytes() == b.tobytes() for a, b in zip(before, (state.q, state.W, state.lateral)))
    assert outcomes.count(0) > 20 and outcomes.count(2) > 20
    assert (outcomes.count(1) > 20) == (checked is not None)


def test_metropolis_moves_the_free_q_of_every_loaded_grain_whatever_the_start():
    """The movable grains are the free q's of the grains that can carry load. A start's load
    down a lattice direction is a product of its q's (~1e-13 at layer 39 of N = 40), so a test
    on the start's loads once froze the deepest edge grains; and the loads a chain keeps are
    those of a fresh forward pass, to the last bit."""
    from hexresponse.qcoords import fixed_q
    from hexresponse.samplers import metropolis, prepare

    case = Case.build(40, 2.0, 0.0, 1.0)
    setup = prepare(case, "metropolis")
    pk = case.packing
    in_triangle = np.abs(pk.X - pk.X0) <= pk.layer_of / 2 + 1e-9
    expected = np.flatnonzero(in_triangle & np.isnan(fixed_q(pk)))
    for start in (setup.hull.interior, dispersed_point(setup.hull, np.random.default_rng(0))):
        engine = metropolis.MetropolisEngine(case, setup, start)
        assert np.array_equal(engine.tables.movable, expected)
        engine.sweep(64, 32, np.zeros((2, pk.n_grains)), np.zeros(pk.n_grains))
        assert engine.max_drift == 0.0


def test_a_sweep_moves_each_group_at_its_rate_with_the_flow_and_setups_keep_them(tmp_path):
    from hexresponse.samplers import load_setup, prepare, save_setup
    from hexresponse.samplers.directions import (
        FLOW_FRAME_SCALES,
        FLOW_RATES,
        FRICTION_PRESSURE_RATES,
        FRICTION_RATES,
        NO_FLOW,
        ONCE_EACH_RATES,
        WALL_FLOW,
        WALL_RATES,
    )
    case = Case.build(6, 1.0, 1.0, 3.0)
    setup = prepare(case, "hitandrun")
    d = setup.directions
    # frictionless: the flow moves along V and strip modes, the chords along the local ones
    assert d.rates == FLOW_RATES and d.flow == WALL_FLOW and d.n_v > 0 and d.n_strip > 0
    assert d.frame_rows == d.n_wheels + d.n_patch + d.n_v + d.n_strip
    # the flow's frame lengthens the V and strip rows; each row's scale is its group's
    assert d.frame_scales == FLOW_FRAME_SCALES
    scale = d.frame_row_scale()
    assert scale.shape == (d.frame_rows,) and scale[0] == 1.0
    assert (scale[d.n_wheels + d.n_patch:d.n_wheels + d.n_patch + d.n_v] == FLOW_FRAME_SCALES[2]).all()
    assert (scale[d.frame_rows - d.n_strip:] == FLOW_FRAME_SCALES[3]).all()
    start, moves = d.groups()
    assert list(np.diff(start)) == d.sizes
    assert list(moves) == [int(np.ceil(n * r)) for n, r in zip(d.sizes, FLOW_RATES)]
    assert moves[2] == moves[3] == 0 and moves[0] == d.n_wheels
    chords = prepare(case, "hitandrun", {"rates": WALL_RATES, "flow": NO_FLOW}).directions
    assert chords.groups()[1][3] == 8 * d.n_strip and chords.groups()[1][2] == -(-d.n_v // 2)
    assert prepare(case, "hitandrun", {"rates": ONCE_EACH_RATES}).directions.groups()[1][3] == d.n_strip
    # friction: the reaction exchanges and their wall rate, without flow, at p2 = 0 only; under
    # pressure the frictionless flow and rates, or the strips 4x where the flow is turned off
    pressure_case = Case.build(3, 1.0, 1.0, 3.0, mu=0.3)
    pressure = prepare(pressure_case, "hitandrun").directions
    no_top_case = Case.build(3, 2.0, 0.0, 1.0, mu=0.3)
    no_top = prepare(no_top_case, "hitandrun").directions
    assert pressure.rates == FLOW_RATES and no_top.rates == FRICTION_RATES
    assert pressure.flow == WALL_FLOW and pressure.frame_scales == FLOW_FRAME_SCALES and no_top.flow == NO_FLOW
    chords_only = prepare(pressure_case, "hitandrun", {"flow": NO_FLOW}).directions
    assert chords_only.rates == FRICTION_PRESSURE_RATES and chords_only.groups()[1][3] == 4 * chords_only.n_strip > 0
    assert no_top.n_strip > prepare(no_top_case, "hitandrun", {"with_exchange_modes": False}).directions.n_strip
    # a stored setup keeps its rates, flow and frame; one of another format version is refused
    save_setup(setup, tmp_path / "setup.npz")
    assert load_setup(case, tmp_path / "setup.npz").directions.rates == FLOW_RATES
    assert load_setup(case, tmp_path / "setup.npz").directions.flow == WALL_FLOW
    assert load_setup(case, tmp_path / "setup.npz").directions.frame_scales == FLOW_FRAME_SCALES
    with np.load(tmp_path / "setup.npz") as z:
        np.savez(tmp_path / "old.npz", **{k: z[k] for k in z.files if k != "format_version"})
    with pytest.raises(OtherVersion, match="old.npz was written by another version"):
        load_setup(case, tmp_path / "old.npz")


NO_STOP = np.zeros(1, np.uint8)  # the kernels' stop flag, never set here


def _frame_and_state(case):
    import scipy.sparse as sp

    from hexresponse.samplers import prepare
    from hexresponse.samplers.billiard import frame
    setup = prepare(case, "hitandrun")
    d = setup.directions
    pos = np.flatnonzero(setup.hull.positive)
    fr = frame(d.indptr, d.indices, d.values, d.frame_rows, len(pos), d.frame_row_scale())
    D = sp.csr_matrix((d.values, d.indices, d.indptr), shape=(d.n_directions, len(pos)))[:d.frame_rows].toarray()
    return setup, pos, fr, d.frame_row_scale()[:, None] * D


def _kernel(name, fr):
    """The flow kernel `name` over the frame fr, as f(f, u, w, time) -> reflections."""
    from hexresponse.samplers.billiard import _flow, _gram_flow, gram
    if name == "flow":
        return lambda f, u, w, time: _flow(f, fr, u, w, time, NO_STOP)
    G = gram(fr)
    return lambda f, u, w, time: _gram_flow(f, fr, G, u, w, time, NO_STOP)


@pytest.mark.parametrize("kernel", ["flow", "gram_flow"])
def test_the_billiard_flow_reflects_off_each_contact_and_runs_back_when_its_velocity_is_reversed(kernel):
    case = Case.build(6, 1.0, 1.0, 3.0)
    setup, pos, fr, D = _frame_and_state(case)
    flow = _kernel(kernel, fr)
    A = case.system.A[:, pos]
    f = setup.hull.interior[pos].copy()
    start = f.copy()
    u = np.random.default_rng(3).standard_normal(D.shape[0])
    w = D.T @ u
    speed = np.linalg.norm(u)
    reflections = flow(f, u, w, 1.0)
    assert reflections > 50
    assert f.min() >= -1e-12 and np.abs(A @ f - case.system.b).max() < 1e-9
    # reflections are orthogonal in c (|u| kept) and w stays D^T u
    assert np.isclose(np.linalg.norm(u), speed, rtol=1e-10)
    assert np.allclose(w, D.T @ u, atol=1e-9)
    assert np.abs(f - start).max() > 0.1
    # the flow is time-reversible: with -u it retraces its path back to the start
    u *= -1
    w *= -1
    assert flow(f, u, w, 1.0) == reflections
    assert np.allclose(f, start, atol=1e-8)


def test_the_gram_holds_the_frames_dot_products():
    """G[:, k] is how w = D^T u moves when u moves along D[:, k]; its diagonal, |D[:, k]|^2."""
    from hexresponse.samplers.billiard import gram
    _, _, fr, D = _frame_and_state(Case.build(5, 1.0, 1.0, 3.0))
    G = gram(fr)
    dense = np.zeros((D.shape[1], D.shape[1]))
    for k in range(D.shape[1]):
        rows = G.col_row[G.col_ptr[k]:G.col_ptr[k + 1]]
        assert np.all(np.diff(rows) > 0)  # each variable once, in order
        dense[rows, k] = G.col_value[G.col_ptr[k]:G.col_ptr[k + 1]]
    assert np.allclose(dense, D.T @ D, atol=1e-12)
    assert np.allclose(G.diagonal, np.diag(D.T @ D), rtol=1e-12)
    assert gram(fr, max_entries=G.col_ptr[-1] - 1) is None


def _plain_flow(f, fr, u, w, time, stop):
    """The flow as first written: every contact's hitting time by division, in order."""
    reflections = 0
    while True:
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(w < 0.0, -np.maximum(f, 0.0) / w, np.inf)
        k_hit = int(np.argmin(t))
        t_hit = t[k_hit]
        if t_hit >= time:
            f += time * w
            return reflections
        f += t_hit * w
        f[k_hit] = 0.0
        time -= t_hit
        reflections += 1
        rows = fr.col_row[fr.col_ptr[k_hit]:fr.col_ptr[k_hit + 1]]
        column = fr.col_value[fr.col_ptr[k_hit]:fr.col_ptr[k_hit + 1]]
        along = norm2 = 0.0
        for i, value in zip(rows, column):  # summed in the kernel's order, for the same rounding
            along += value * u[i]
            norm2 += value * value
        for i, value in zip(rows, column):
            du = 2.0 * along / norm2 * value
            u[i] -= du
            span = slice(fr.row_ptr[i], fr.row_ptr[i + 1])
            w[fr.row_var[span]] -= du * fr.row_value[span]


def test_the_blocked_search_of_the_flow_hits_the_same_contacts_as_a_plain_scan():
    """The kernel skips blocks of contacts that cannot reach zero first; over more than 100
    reflections and several blocks (the last one partial) it must end on the same forces, to
    the bit, as a scan of every contact's hitting time."""
    from hexresponse.samplers.billiard import SCAN_BLOCK, _flow
    case = Case.build(12, 1.0, 1.0, 5.0)
    setup, pos, fr, D = _frame_and_state(case)
    assert len(pos) > 3 * SCAN_BLOCK and len(pos) % SCAN_BLOCK
    u = np.random.default_rng(5).standard_normal(D.shape[0])
    states = [(setup.hull.interior[pos].copy(), u.copy(), D.T @ u) for _ in range(2)]
    reflections = [kernel(f, fr, u, w, 0.5, NO_STOP) for kernel, (f, u, w) in zip((_flow, _plain_flow), states)]
    assert reflections[0] == reflections[1] > 100
    assert all(np.array_equal(a, b) for a, b in zip(states[0], states[1]))


def test_the_lazy_gram_flow_hits_the_same_contacts_as_a_plain_scan():
    """`_gram_flow` moves each force only when its velocity changes and keeps the hitting times
    in blocks; over more than 100 reflections, several blocks (the last one partial) and several
    runs it must make the same reflections as a scan of every contact's hitting time, and end
    on the same forces up to rounding (the two add the same steps in a different order)."""
    from hexresponse.samplers.billiard import HIT_BLOCK
    case = Case.build(12, 1.0, 1.0, 5.0)
    setup, pos, fr, D = _frame_and_state(case)
    assert len(pos) > 3 * HIT_BLOCK and len(pos) % HIT_BLOCK
    flow = _kernel("gram_flow", fr)
    u = np.random.default_rng(5).standard_normal(D.shape[0])
    lazy, plain = [(setup.hull.interior[pos].copy(), u.copy(), D.T @ u) for _ in range(2)]
    for _ in range(3):
        reflections = flow(*lazy, 0.5), _plain_flow(plain[0], fr, plain[1], plain[2], 0.5, NO_STOP)
        assert reflections[0] == reflections[1] > 100
        for a, b in zip(lazy, plain):
            assert np.allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(b).max())


@pytest.mark.parametrize("wall,N,P,p1,p2,F,with_gram", [
    ("rigid", 2, 5, 1.0, 1.0, 3.0, True), ("piston", 3, 5, 1.0, 1.0, 1.0, True),
    ("rigid", 3, 7, 1.0, 0.0, 3.0, True), ("piston", 3, 7, 2.0, 0.0, 1.0, True),
    ("piston", 3, 5, 1.0, 1.0, 1.0, False), ("rigid", 3, 7, 1.0, 0.0, 3.0, False)])
def test_the_billiard_flow_alone_samples_the_exact_centroid(wall, N, P, p1, p2, F, with_gram, monkeypatch):
    """With every chord rate 0 only the flow moves the forces: it must keep the uniform measure
    by itself (|z| <= 4 against the exact centroid), with and without pressure, both walls, and
    with the frame's Gram matrix (the default) or without (above `GRAM_LIMIT_MB`)."""
    import dataclasses

    from hexresponse.samplers import hitandrun, prepare
    from hexresponse.samplers.setups import Setup
    if not with_gram:
        monkeypatch.setattr(hitandrun, "GRAM_LIMIT_MB", 0.0)
    case = Case.build(N, p1, p2, F, P=P, right_wall=wall)
    setup = prepare(case, "hitandrun")
    flow_only = Setup(setup.hull, dataclasses.replace(setup.directions, rates=(0.0,) * 5, flow=(0.3, 0.9)))
    results = [run_chain(case, "hitandrun", 8000, 800, 64, 17, c, setup=flow_only) for c in range(4)]
    assert results[0].extra["flow_reflections"] > 8000
    assert (results[0].extra["flow_gram_entries"] > 0) == with_gram
    s = summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                  results[0].batch_size)
    W_exact = exact_response(case.packing, case.loads)["W"]
    inf = s.informative
    z = (s.mean[inf] - W_exact[inf]) / s.err[inf]
    assert np.abs(z).max() <= 4.0, f"{case.describe()}: worst z = {np.abs(z).max():.2f}"


@pytest.mark.parametrize("wall", ["rigid", "piston"])
def test_hitandrun_mixes_the_apex_at_p2_zero(wall):
    """At p2 = 0 the billiard keeps its whole frame: shortening the rows whose chord is short at
    the setup's centre (as for a thin slab, 0 < p2 << p1) froze the apex's split, a worst-grain
    tau of ~1500 sweeps at N = 10 against ~20 (benchmarks/records/flow_width.json). 4 chains of
    2048 sweeps then have a bulk ESS of ~370 on the worst grain at N = 10 (rigid); frozen, 6."""
    from hexresponse.samplers import prepare
    case = Case.build(10, 2.0, 0.0, 1.0, right_wall=wall)
    setup = prepare(case, "hitandrun")
    chains = []
    for c in range(4):
        start = dispersed_start(case, setup.hull, 5, c)
        burnt = run_chain(case, "hitandrun", 1024, 0, 32, 5, c, start=start, setup=setup)
        chains.append(run_chain(case, "hitandrun", 2048, 0, 256, 5, c, start=burnt.state, setup=setup, stage=1))
    s = summarise(np.stack([r.batch_means for r in chains]), np.stack([r.W_var for r in chains]),
                  chains[0].batch_size)
    assert np.nanmin(s.ess_bulk[s.informative]) > 100


@pytest.mark.parametrize("N,p2,wall,mu", [(10, 0.0, "piston", 0.0), (16, 0.0, "rigid", 0.0), (10, 1.0, "rigid", 0.0),
                                         (4, 0.0, "rigid", 1.0), (6, 0.0, "rigid", 1.0), (10, 0.0, "rigid", 1.0),
                                         (8, 0.0, "rigid", 1.5), (8, 0.0, "rigid", 2.0), (8, 0.0, "rigid", 3.0),
                                         (8, 0.0, "rigid", 1000.0)])
def test_the_flow_work_estimate_follows_the_measured_reflections(N, p2, wall, mu):
    """`max_work` caps chains by the engine's work estimate, so the flow's expected reflections
    (`billiard.reflection_rate`: constant under pressure, ~N at p2 = 0, faster than e^(N/2) there
    with friction above tan 30 degrees where the contacts slide, constant without sliding) must follow
    what a chain does, within a factor 2 either way."""
    from hexresponse.samplers import prepare
    from hexresponse.samplers.billiard import reflection_rate
    case = Case.build(N, 2.0 if p2 == 0 else 1.0, p2, 1.0 if p2 == 0 else 10.0, right_wall=wall, mu=mu)
    setup = prepare(case, "hitandrun")
    result = run_chain(case, "hitandrun", 128 if mu else 512, 0, 32, 1, 0, setup=setup)  # the count covers every sweep
    n_vars = int(setup.hull.positive.sum())
    flow_time = setup.directions.flow[0]
    expected = reflection_rate(case.p2, case.N, case.mu) * n_vars * flow_time
    measured = result.extra["flow_reflections"] / result.sweeps
    assert 0.5 < measured / expected < 2.0


_SETUP_BITS = """
import hashlib, os
from hexresponse.case import Case
import numpy as np
from hexresponse.samplers import prepare
d = prepare(Case.build(10, 1.0, 1.0, 10.0), "hitandrun").directions
print(os.environ.get("OPENBLAS_CORETYPE"), hashlib.sha256(np.ascontiguousarray(d.values).tobytes()).hexdigest())
"""


@pytest.mark.skipif(not runs_blas_coretype(), reason="needs an x86-64 CPU with AVX2")
def test_a_setups_bits_do_not_depend_on_the_cpus_blas_kernels():
    """OpenBLAS would pick AVX-512 kernels where the CPU has them, whose rounding changes the
    direction set (and every chain); importing the package pins the AVX2 ones, so the default
    gives the bits that an explicit OPENBLAS_CORETYPE=Haswell gives."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    default, pinned = (subprocess.run([sys.executable, "-c", _SETUP_BITS], env=e, capture_output=True, text=True,
                                      check=True).stdout.split()
                       for e in (env, {**env, "OPENBLAS_CORETYPE": BLAS_CORETYPE}))
    assert default == pinned == [BLAS_CORETYPE, pinned[1]]
