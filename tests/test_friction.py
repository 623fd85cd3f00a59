"""Coulomb friction: the system, its exact centroids on tiny packings, and the sampler against them."""
import numpy as np
import pytest
import scipy.sparse as sp

from hexresponse.case import Case
from hexresponse.cost import SIDEWAYS_FLOW_LAYERS, SIDEWAYS_FLOW_TIME, frictional_flows
from hexresponse.exact import exact_response
from hexresponse.feasibility import (
    _hinged_rows,
    analyse,
    analyse_lp,
    constructed_hull,
    constructed_state,
    dispersed_point,
    light_cone_hull,
    light_cone_support,
    proves_zero,
)
from hexresponse.forces import ForceSystem, FrictionalForceSystem
from hexresponse.samplers import prepare, run_chain
from hexresponse.samplers.directions import SIDEWAYS_FRAME_SCALES, WALL_FLOW
from hexresponse.statistics import summarise


def test_mu_zero_is_the_frictionless_model_exactly():
    frictionless = Case.build(3, 2.0, 0.0, 1.0)
    zero = Case.build(3, 2.0, 0.0, 1.0, mu=0.0)
    assert type(zero.system) is ForceSystem and zero == frictionless
    assert zero.name == frictionless.name and "mu" not in zero.as_dict()
    assert zero.seed_sequence(1, 0).entropy == frictionless.seed_sequence(1, 0).entropy
    a, b = (exact_response(c.packing, c.loads, "centroid", mu=c.mu)["G"] for c in (frictionless, zero))
    assert a.tobytes() == b.tobytes()
    rough = Case.build(3, 2.0, 0.0, 1.0, mu=0.3)
    assert rough.name.endswith("_mu0.3")
    assert rough.seed_sequence(1, 0).entropy != frictionless.seed_sequence(1, 0).entropy


@pytest.mark.parametrize("wall", ["rigid", "piston"])
def test_a_frictionless_state_is_a_frictional_one_and_the_rows_balance_force_and_torque(wall):
    case = Case.build(4, 1.0, 1.0, 2.0, P=9, right_wall=wall, mu=0.4)
    system = case.system
    assert isinstance(system, FrictionalForceSystem)
    assert system.A.shape == (3 * case.packing.n_grains, system.n_vars)
    frictionless = constructed_state(system.frictionless)
    state = system.embed(frictionless)
    assert np.abs(system.A @ state - system.b).max() < 1e-12
    assert np.allclose(system.W(state), system.frictionless.W(frictionless), atol=1e-12)
    assert np.allclose(system.normal_forces(state), frictionless[:system.n_contacts])
    assert np.abs(system.tangential_forces(state)).max() == 0.0
    # a pure tangential pair on one contact: its torque rows see t, its force rows the tangent
    x = np.zeros(system.n_vars)
    x[0], x[1] = 1.0, 0.0  # a = 1, c = 0: n = 1, t = mu
    a, b = case.packing.contacts[0]
    torque = (system.A @ x).reshape(-1, 3)[:, 2]
    assert torque[a] == pytest.approx(system.mu) and torque[b] == pytest.approx(system.mu)
    assert system.tangential_forces(x)[0] == pytest.approx(system.mu) and system.normal_forces(x)[0] == 1.0


# exact centroids (dimension <= 7), G on the layers below the top one, left to right
EXACT = [
    # (N, P, p1, p2, F, wall, mu, G rows)
    (1, 3, 1.0, 1.0, 1.0, "rigid", 0.3, [[0.6057, 0.3943]]),
    (1, 3, 1.0, 1.0, 1.0, "rigid", 1.0, [[0.4592, 0.5408]]),
    (1, 3, 1.0, 1.0, 1.0, "piston", 1.0, [[0.5, 0.5]]),
    (1, 5, 2.0, 0.0, 1.0, "rigid", 1.0, [[0.3344, 0.1656, 0.1656, 0.3344]]),
    (1, 5, 2.0, 0.0, 1.0, "piston", 1.0, [[0.3189, 0.1811, 0.1811, 0.3189]]),
    (2, 5, 2.0, 0.0, 1.0, "rigid", 0.3, [[0.0, 0.5, 0.5, 0.0], [0.0, 0.2604, 0.4792, 0.2604, 0.0]]),
    (2, 5, 2.0, 0.0, 1.0, "piston", 0.3, [[0.0, 0.5, 0.5, 0.0], [0.0, 0.2498, 0.5005, 0.2498, 0.0]]),
]


@pytest.mark.parametrize("N,P,p1,p2,F,wall,mu,rows", EXACT)
def test_exact_frictional_centroids_and_the_sum_rule(N, P, p1, p2, F, wall, mu, rows):
    case = Case.build(N, p1, p2, F, P=P, right_wall=wall, mu=mu)
    G = exact_response(case.packing, case.loads, "centroid", mu=mu)["G"]
    pk = case.packing
    for i in range(N + 1):
        assert G[pk.row_start[i]:pk.row_start[i + 1]].sum() == pytest.approx(1.0, abs=1e-12)
    for i, row in enumerate(rows, start=1):
        assert np.allclose(G[pk.row_start[i]:pk.row_start[i + 1]], row, atol=6e-5)
    if wall == "piston":  # mirror symmetry survives friction
        for i in range(N + 1):
            row = G[pk.row_start[i]:pk.row_start[i + 1]]
            assert np.allclose(row, row[::-1], atol=1e-9)


def test_the_frictionless_limit_is_singular_under_pressure_and_regular_without():
    """mu -> 0: the centroids converge, but under pressure to a limit other than mu = 0. The
    frictional polytope is a slab around the frictionless one whose thickness (the tangential
    freedom, ~mu n) varies along it, so the limit weighs the frictionless states unequally. At
    p2 = 0 here the limit is the frictionless response."""
    def layer1(case):
        G = exact_response(case.packing, case.loads, "centroid", mu=case.mu)["G"]
        return G[case.packing.row_start[1]:case.packing.row_start[2]]

    pressure = [layer1(Case.build(1, 1.0, 1.0, 1.0, P=3, mu=mu)) for mu in (0.0, 1e-3, 1e-5)]
    assert np.allclose(pressure[1], pressure[2], atol=1e-5)
    assert abs(pressure[2][0] - pressure[0][0]) > 0.04  # 0.7254 against 0.6830
    bare = [exact_response(c.packing, c.loads, "centroid", mu=c.mu)["G"]
            for c in (Case.build(2, 2.0, 0.0, 1.0, P=5, mu=mu) for mu in (0.0, 1e-4))]
    assert np.allclose(bare[0], bare[1], atol=1e-4)


@pytest.mark.parametrize("N,P", [(1, 5), (2, 5)])
def test_friction_spreads_load_beyond_the_triangle_only_above_tan_30_degrees(N, P):
    """With p2 = 0 a grain outside the loaded triangle can carry load only if a friction cone
    reaches past 30 degrees from a contact normal, mu > 1/sqrt3 = 0.577."""
    def carrying(mu):
        case = Case.build(N, 2.0, 0.0, 1.0, P=P, mu=mu)
        hull = analyse(case.system)
        return int((np.asarray(abs(case.system.W_map[:, hull.positive]).sum(axis=1)).ravel() > 0).sum())

    frictionless = carrying(0.0)
    assert carrying(0.3) == carrying(0.57) == frictionless
    assert carrying(0.58) > frictionless and carrying(1.0) == carrying(0.58)


@pytest.mark.parametrize("N,P,p1,p2,F,wall,mu,rows", EXACT)
def test_frictional_hitandrun_matches_the_exact_centroid(N, P, p1, p2, F, wall, mu, rows):
    case = Case.build(N, p1, p2, F, P=P, right_wall=wall, mu=mu)
    exact = exact_response(case.packing, case.loads, "centroid", mu=mu)
    for target, W_exact in ((case, exact["W"]), (case.unloaded(), exact["W0"])):
        if target.F == 0 and p2 == 0:
            continue
        setup = prepare(target, "hitandrun")
        results = [run_chain(target, "hitandrun", 16000, 1600, 64, 11, c, setup=setup) for c in range(4)]
        s = summarise(np.stack([r.batch_means for r in results]), np.stack([r.W_var for r in results]),
                      results[0].batch_size)
        inf = s.informative
        assert inf.sum() >= 2 and max(r.max_drift for r in results) < 1e-9
        z = (s.mean[inf] - W_exact[inf]) / s.err[inf]
        assert np.abs(z).max() <= 4.0, f"{target.describe()}: worst z = {np.abs(z).max():.2f}"
        assert np.allclose(s.mean[~inf], W_exact[~inf], atol=1e-9 * max(p1, p2, F))


def test_frictional_directions_span_the_null_space_and_are_self_stresses():
    case = Case.build(3, 1.0, 1.0, 2.0, P=7, mu=0.5)
    setup = prepare(case, "hitandrun")
    d = setup.directions
    assert d.n_patch > 0 and d.n_v > 0
    pos = np.flatnonzero(setup.hull.positive)
    A = case.system.A[:, pos].toarray()
    dirs = sp.csr_matrix((d.values, d.indices, d.indptr), shape=(d.n_directions, pos.size)).toarray()
    assert np.abs(A @ dirs.T).max() < 1e-9
    null = pos.size - np.linalg.matrix_rank(A)
    assert np.linalg.matrix_rank(dirs) == null


def test_the_drift_bound_scales_with_the_terms_that_cancel_not_the_loads():
    """At mu = 1000 round-off in A f is ~mu times larger than without friction; the chain must
    not pull back onto A f = b at every call for it (a pull-back is an lsqr solve)."""
    from hexresponse.samplers.base import BALANCE_TOLERANCE
    from hexresponse.samplers.hitandrun import HitAndRunEngine
    case = Case.build(10, 2.0, 0.0, 1.0, mu=1000.0)
    setup = prepare(case, "hitandrun")
    engine = HitAndRunEngine(case, setup, dispersed_point(setup.hull, np.random.default_rng(0)))
    grains = case.packing.n_grains
    for _ in range(100):
        engine.sweep(8, 0, np.zeros((1, grains)), np.zeros(grains))
    assert engine.max_drift > BALANCE_TOLERANCE * engine.scale   # a bound in the loads' scale would pull back
    assert engine.pull_backs == 0
    # and the state stays balanced to round-off relative to its terms
    residual = np.abs(engine.A @ engine.f - engine.b).max()
    assert residual <= BALANCE_TOLERANCE * (engine.abs_A @ engine.f).max()


def test_a_start_state_is_judged_by_the_terms_that_cancel_not_the_loads():
    """An extension starts from its chain's last state, whose round-off at mu = 1000 is ~mu times
    that without friction: it must be accepted, and a state off by more than round-off refused."""
    from hexresponse.samplers.base import SamplerError, balance_scale
    from hexresponse.samplers.chains import START_TOLERANCE
    case = Case.build(4, 2.0, 0.0, 1.0, mu=1000.0)
    system, setup = case.system, prepare(case, "hitandrun")
    state = setup.hull.interior
    terms = balance_scale(abs(system.A), state, 2.0)
    assert terms > 100 * 2.0   # the tangential terms are mu times the loads
    variable = int(np.flatnonzero(setup.hull.positive)[0])
    column = float(abs(system.A[:, variable]).max())
    for imbalance, accepted in ((10 * START_TOLERANCE * 2.0, True), (10 * START_TOLERANCE * terms, False)):
        start = state.copy()
        start[variable] += imbalance / column
        if accepted:
            run_chain(case, "hitandrun", 8, 0, 8, 1, 0, start=start, setup=setup)
        else:
            with pytest.raises(SamplerError, match="does not balance"):
                run_chain(case, "hitandrun", 8, 0, 8, 1, 0, start=start, setup=setup)


def test_frictional_chains_flow_under_pressure_and_above_tan_30_degrees():
    """The billiard flow, which the exact tests above check under pressure and at p2 = 0 with mu = 1,
    runs there, and not at p2 = 0 below tan 30 degrees, where the light cone holds."""
    for p1, p2, F, mu, flows in ((1.0, 1.0, 3.0, 0.5, True), (2.0, 0.0, 1.0, 0.5, False),
                                 (2.0, 0.0, 1.0, 0.58, True), (2.0, 0.0, 1.0, 1000.0, True)):
        case = Case.build(3, p1, p2, F, mu=mu)
        setup = prepare(case, "hitandrun")
        extra = run_chain(case, "hitandrun", 8, 0, 8, 1, 0, setup=setup).extra
        assert (setup.directions.flow[0] > 0) == flows and (extra["flow_reflections"] > 0) == flows, case.describe()
        # at p2 = 0 the flow runs over the patches alone; the V and strip modes only chord
        if flows and p2 == 0:
            d = setup.directions
            assert d.frame_scales == SIDEWAYS_FRAME_SCALES and d.n_v > 0 and d.n_strip > 0
            assert (d.frame_row_scale()[d.n_wheels + d.n_patch:] == 0).all()
            assert (d.groups()[1][2:4] > 0).all()
    # past SIDEWAYS_FLOW_LAYERS the flow's reflections cost more than the quick preset's cap allows
    assert frictional_flows(0.0, 1.0, SIDEWAYS_FLOW_LAYERS) and not frictional_flows(0.0, 1.0, SIDEWAYS_FLOW_LAYERS + 1)
    # where the contacts reflect less (mu = 1.5, 2) it runs further, at no more cost a sweep
    assert frictional_flows(0.0, 1.5, 20) and not frictional_flows(0.0, 1.5, 26) and frictional_flows(0.0, 2.0, 40)
    # without sliding (from mu = 3) they stay flat in N, and it runs at every N
    assert frictional_flows(0.0, 3.0, 80) and frictional_flows(0.0, 1000.0, 80)
    assert frictional_flows(1.0, 1.0, 80)
    # the cost model budgets the sliding flow over the flow's own time per sweep
    assert SIDEWAYS_FLOW_TIME == WALL_FLOW[0]


def test_the_flows_layer_limit_is_a_setting_that_reaches_the_setup_the_budget_and_the_caution(tmp_path):
    """sampling.sideways_flow_layers moves the limit of the flow where the contacts slide: past it
    the chords alone run and the config warns; within it the setup's set flows, and the budget
    counts the flow. It reaches only the cases it decides, so changing it reruns those alone."""
    import warnings

    from hexresponse.case import MixingCaution
    from hexresponse.grid import ChainSpec, Run
    from hexresponse.jobs import prepare_job
    from hexresponse.samplers import load_setup
    from hexresponse.samplers.chains import check_sampler

    sliding = Case.build(4, 2.0, 0.0, 1.0, mu=1.0)
    runs = {layers: Run(sliding, "hitandrun", 2, 64, 32, 32, 1, sideways_flow_layers=layers) for layers in (3, 4)}
    for layers, run in runs.items():
        spec = run.chain_spec()
        assert spec.params()["sideways_flow_layers"] == layers and ChainSpec.from_params(spec.params()) == spec
        assert Run.from_params(run.params()) == run
        prepare_job(spec, tmp_path / f"setup{layers}.npz")
        flow = load_setup(sliding, tmp_path / f"setup{layers}.npz").directions.flow
        assert (flow[0] > 0) == (layers >= 4)
    assert runs[4].cost().sweep_seconds > runs[3].cost().sweep_seconds
    with pytest.warns(MixingCaution, match="no more than at N = 3, mu = 1 \\(sideways_flow_layers"):
        check_sampler(sliding, "hitandrun", "case", 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_sampler(sliding, "hitandrun", "case", 4)
    # no sliding, or under pressure, or below tan 30 degrees: the limit decides nothing and is no parameter
    for other in (Case.build(4, 2.0, 0.0, 1.0, mu=1000.0), Case.build(4, 1.0, 1.0, 3.0, mu=1.0),
                  Case.build(4, 2.0, 0.0, 1.0, mu=0.5), Case.build(4, 2.0, 0.0, 1.0)):
        spec = ChainSpec(other, "hitandrun", 32, 32, 1, sideways_flow_layers=2)
        assert "sideways_flow_layers" not in spec.params() and spec.prepare_options() == {}


@pytest.mark.parametrize("p2, F", [(0.0, 1.0), (1.0, 3.0)])
def test_reaction_exchanges_trade_load_between_two_rows_of_the_rigid_wall_only(p2, F):
    from hexresponse.samplers.directions import exchange_modes
    case = Case.build(6, 2.0 if p2 == 0 else 1.0, p2, F, mu=0.3)
    system = case.system
    hull = analyse(system)
    pos = np.flatnonzero(hull.positive)
    modes = exchange_modes(system, hull.positive).toarray()
    assert modes.shape[0] >= 2
    assert np.abs(system.A[:, pos] @ modes.T).max() < 1e-9
    reactions = modes[:, np.searchsorted(pos, [system.wall_var(i) for i in range(case.N + 1)
                                                if hull.positive[system.wall_var(i)]])]
    # each mode trades reaction between rows (horizontal balance fixes the sum), and together
    # they reach every trade
    assert np.abs(reactions.sum(axis=1)).max() < 1e-9
    assert all(np.count_nonzero(np.abs(r) > 1e-9) >= 2 for r in reactions)
    assert np.linalg.matrix_rank(reactions, tol=1e-9) == reactions.shape[1] - 1
    piston = Case.build(6, 2.0 if p2 == 0 else 1.0, p2, F, mu=0.3, right_wall="piston")
    assert exchange_modes(piston.system, analyse(piston.system).positive).shape[0] == 0


def test_under_pressure_the_frictional_hull_needs_no_lp_and_agrees_with_it():
    """Every frictionless force > 0 in the constructed state: its embedding is interior, and
    the LP finds the same support (everything)."""
    system = Case.build(4, 1.0, 1.0, 3.0, mu=0.3).system
    hull = constructed_hull(system)
    assert hull is not None and hull.positive.all() and hull.margin > 0
    assert np.abs(system.A @ hull.interior - system.b).max() < 1e-12
    assert analyse_lp(system).positive.all()
    assert constructed_hull(Case.build(4, 2.0, 0.0, 1.0, mu=0.3).system) is None  # p2 = 0: the LP decides


@pytest.mark.parametrize("N,P,p1,wall", [(2, 5, 2.0, "piston"), (4, 9, 0.7, "rigid"), (6, 9, 2.0, "rigid"),
                                         (8, 17, 2.0, "rigid"), (6, 13, 2.0, "piston")])
@pytest.mark.parametrize("mu", [0.1, 0.45])
def test_light_cone_hull_is_the_lp_hull(N, P, p1, wall, mu):
    """Below tan 30 degrees the proven hull (no LP) is the one the LP finds, where it solves:
    both walls, both p1 regimes, and a packing narrower than the triangle (P < 2N + 1)."""
    system = Case.build(N, p1, 0.0, 1.0, P=P, right_wall=wall, mu=mu).system
    proven, lp = light_cone_hull(system), analyse_lp(system)
    assert proven is not None and np.array_equal(proven.positive, lp.positive)
    assert system.residual(proven.interior) < 1e-12 and proven.interior[proven.positive].min() > 0
    assert np.all(proven.interior[~proven.positive] == 0)


def test_the_light_cone_proof_can_fail():
    """The check is not vacuous: a motion that slows too little per layer closes a diagonal
    (mu = 0.5 needs kappa < 0.104), and at mu = 0.6 > tan 30 degrees, where load does leave
    the triangle (N = 1, P = 5), no rate proves it stays."""
    def proves(system, kappa):
        _, carried, positive = light_cone_support(system)
        return proves_zero(system, [_hinged_rows(system, carried, kappa)], positive)

    system = Case.build(4, 2.0, 0.0, 1.0, P=9, mu=0.5).system
    assert proves(system, 0.05)
    assert not proves(system, 0.2)
    leaking = Case.build(1, 2.0, 0.0, 1.0, P=5, mu=0.6).system
    assert light_cone_hull(leaking) is None
    assert not any(proves(leaking, kappa) for kappa in (1e-6, 1e-3, 0.1, 0.5))


def test_mu_half_at_p2_zero_has_the_frictionless_hull_where_the_lp_fails():
    """N = 12, mu = 0.5: the LP fails on this hull, the proof gives it, twice the frictionless
    support (both cone edges of every contact that can carry force)."""
    case = Case.build(12, 2.0, 0.0, 1.0, mu=0.5)
    hull, frictionless = analyse(case.system), analyse(case.system.frictionless)
    n_contact = int(frictionless.positive[:case.system.n_contacts].sum())
    assert hull.n_free == 2 * n_contact + int(frictionless.positive[case.system.n_contacts:].sum())
