"""Extreme but valid inputs: scale invariance, the limit p2 -> 0+, large friction, bounded time,
signals and damaged files (docs/model.md, "Units"; docs/statistics.md, "Extreme inputs")."""
import math
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from hexresponse.case import MAX_MU, Case, CaseError
from hexresponse.chain_files import sample_chain
from hexresponse.cost import TooLargeCase
from hexresponse.exact import exact_response
from hexresponse.feasibility import InfeasibleCase, check_feasible
from hexresponse.forces import Loads
from hexresponse.geometry import SQRT3
from hexresponse.io import DamagedFile, read_dataset, read_json
from hexresponse.merge import merge_chains
from hexresponse.samplers import SamplerError, default_sampler, load_setup, prepare, run_chain, save_setup

ROOT = Path(__file__).resolve().parents[1]
REFUSALS = (CaseError, InfeasibleCase, SamplerError, TooLargeCase)

# (N, p1, p2, F, wall): both regimes, both walls
CASES = [(3, 2.0, 0.0, 1.0, "rigid"), (3, 1.0, 1.0, 5.0, "rigid"),
         (3, 2.0, 0.0, 1.0, "piston"), (3, 1.0, 1.0, 5.0, "piston")]


def scaled(case: Case, c: float) -> Case:
    return Case.build(case.N, case.p1 * c, case.p2 * c, case.F * c, P=case.P, right_wall=case.right_wall,
                      mu=case.mu)


@pytest.mark.parametrize("loads", [(1.0, 1.0, 10.0), (2.0, 0.0, 1.0), (0.0, 0.0, 3.0), (1e-9, 3e-9, 1.0)])
def test_the_unit_is_a_power_of_two_that_scales_with_the_loads(loads):
    base = Loads(*loads)
    mantissa, _ = math.frexp(base.unit)
    assert mantissa == 0.5  # a power of two
    for k in (-40, -3, 7, 40):
        c = math.ldexp(1.0, k)
        copy = Loads(*(v * c for v in loads))
        assert copy.unit == base.unit * c
        assert copy.in_units() == base.in_units()  # bit for bit
    assert 0.5 ** 0.5 <= max(base.in_units().p1, base.in_units().p2) < 2 ** 0.5 or max(loads[:2]) == 0


def test_seed_streams_follow_the_loads_in_their_unit():
    case = Case.build(4, 1.0, 1.0, 10.0)
    copy = scaled(case, 2.0 ** -20)
    assert copy.seed_sequence(0, 1).entropy == case.seed_sequence(0, 1).entropy
    tiny, zero = Case.build(4, 1.0, 1e-9, 1.0), Case.build(4, 1.0, 0.0, 1.0)
    assert tiny.seed_sequence(0, 1).entropy != zero.seed_sequence(0, 1).entropy
    assert scaled(case, 3.0).seed_sequence(0, 1).entropy != case.seed_sequence(0, 1).entropy


@pytest.mark.parametrize("params", CASES, ids=lambda p: f"N{p[0]}-p2{p[2]:g}-{p[4]}")
@pytest.mark.parametrize("c", [2.0 ** -30, 2.0 ** 30])
def test_a_power_of_two_copy_samples_the_same_bits(params, c):
    N, p1, p2, F, wall = params
    case = Case.build(N, p1, p2, F, right_wall=wall)
    sampler = default_sampler(case)
    a = run_chain(case, sampler, 64, 32, 32, 3, 1)
    b = run_chain(scaled(case, c), sampler, 64, 32, 32, 3, 1)
    assert np.array_equal(b.batch_means, a.batch_means * c)
    assert np.array_equal(b.W_var, a.W_var * c * c)
    assert np.array_equal(b.state, a.state * c)
    assert np.array_equal(b.force_counts, a.force_counts)


def _response(case: Case, sweeps: int, chains: int = 4):
    """G and its error from `chains` chains merged as the pipeline merges them."""
    sampler = default_sampler(case)
    runs = [[sample_chain(t, sampler, sweeps, 256, 128, 5, k) for k in range(chains)]
            for t in ([case] + ([case.unloaded()] if case.p2 > 0 else []))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # short chains: the verdict is not what is tested
        ds = merge_chains(case, runs[0], runs[1] if len(runs) > 1 else None, warn=False)
    G, err = ds["G"].values, ds["G_err"].values
    return G[~np.isnan(G)], err[~np.isnan(G)]


@pytest.mark.parametrize("params", CASES, ids=lambda p: f"N{p[0]}-p2{p[2]:g}-{p[4]}")
@pytest.mark.parametrize("c", [3e-9, 7e8])
def test_any_scale_gives_the_same_response_within_errors(params, c):
    """Not a power of two: other bits and another seed stream, the same physics."""
    N, p1, p2, F, wall = params
    case = Case.build(N, p1, p2, F, right_wall=wall)
    (G, err), (G_c, err_c) = _response(case, 4096), _response(scaled(case, c), 4096)
    # G is a fraction of F: 1e-9 is round-off on the grains no chain moves (zero error)
    assert np.all(np.abs(G - G_c) <= 5.0 * np.hypot(err, err_c) + 1e-9)


@pytest.mark.parametrize("wall", ["rigid", "piston"])
@pytest.mark.parametrize("N,P,F", [(2, 5, 1.0), (2, 5, 2.5), (3, 5, 1.0)])
def test_the_centroid_at_small_p2_tends_to_the_p2_zero_response(wall, N, P, F):
    """Exact: G(p2 = eps) - G(p2 = 0) shrinks in proportion to eps, in the free and in the
    constrained regime (F/p1 > sqrt3/2): the limit p2 -> 0+ is continuous. Below eps ~1e-5
    qhull's round-off on the thin slab can exceed the difference, and at 1e-3 it misses a vertex
    of one of these cases, so the test takes 1e-4 and 1e-5."""
    if wall == "rigid" and N == 3:
        pytest.skip("dimension 10 at p2 > 0: beyond the exact solver")
    zero = Case.build(N, 1.0, 0.0, F, P=P, right_wall=wall)
    G0 = exact_response(zero.packing, zero.loads, method="centroid")["G"]
    gaps = []
    for eps in (1e-4, 1e-5):
        case = Case.build(N, 1.0, eps, F, P=P, right_wall=wall)
        G = exact_response(case.packing, case.loads, method="centroid")["G"]
        gaps.append(np.abs(G - G0).max())
        assert gaps[-1] <= 0.5 * eps * max(F, 1.0)
    assert gaps[1] <= 0.2 * gaps[0] + 1e-12  # linear in eps


@pytest.mark.parametrize("p2", [0.0, 1.0])
def test_the_no_sliding_limit_runs(p2):
    """mu = MAX_MU (1e6) is the no-sliding limit to ~1e-6; the self-stress checks are relative."""
    case = Case.build(3, 1.0, p2, 1.0, mu=MAX_MU)
    result = run_chain(case, "hitandrun", 64, 32, 32, 0, 0)
    W = result.batch_means.mean(axis=0)
    assert np.all(np.isfinite(W))
    pk = case.packing
    rows = np.array([W[pk.layer_of == i].sum() for i in range(pk.N + 1)])
    top = case.loads.top_load(pk).sum()
    np.testing.assert_allclose(rows, top, rtol=1e-14 * MAX_MU)


def test_the_no_sliding_limit_is_reached_as_one_over_mu_exactly():
    """Exact N = 1 under pressure: G at mu = 1e4 and 1e5 agree to 1e-4, at mu = 10 and 1e5 not."""
    G = {}
    for mu in (10.0, 1e4, 1e5):
        case = Case.build(1, 1.0, 1.0, 1.0, P=3, mu=mu)
        G[mu] = exact_response(case.packing, case.loads, method="centroid", mu=mu)["G"]
    assert np.abs(G[1e4] - G[1e5]).max() < 1e-4
    assert np.abs(G[10.0] - G[1e5]).max() > 1e-3


def test_friction_beyond_the_limit_is_refused_in_one_line():
    with pytest.raises(CaseError) as err:
        Case.build(5, 1.0, 1.0, 1.0, mu=1e9)
    assert "mu must be <= 1e+06" in str(err.value) and "\n" not in str(err.value)


# --- bounded time over the whole valid domain --------------------------------------------
FIRST_SWEEPS_SECONDS = 60.0  # setup and 64 sweeps of any accepted case (N <= 12), compilation aside


@st.composite
def valid_inputs(draw):
    N = draw(st.integers(1, 12))
    P = draw(st.sampled_from([None, 3, 2 * N + 1, 4 * N + 1]))
    P = P if P is None or P <= 4 * N + 1 else 4 * N + 1
    p2 = draw(st.one_of(st.just(0.0), st.floats(1e-12, 1e3)))
    bound = max(p2 / SQRT3 * (1.0 + 1e-6), 1e-9)  # the end grains' bound, or a tiny p1 at p2 = 0
    p1 = math.exp(draw(st.floats(math.log(bound), math.log(1e3))))
    # F/p up to 20: beyond what a narrow packing carries, so refusals are drawn too
    F = max(p1, p2) * math.exp(draw(st.floats(math.log(1e-9), math.log(20.0))))
    mu = draw(st.one_of(st.just(0.0), st.floats(1e-6, 1e9)))  # above MAX_MU: refused
    wall = draw(st.sampled_from(["rigid", "piston"]))
    return N, P, p1, p2, F, mu, wall


def _first_sweeps(N, P, p1, p2, F, mu, wall):
    """Refuse with one line, or sample 64 sweeps: finite G that obeys the sum rule."""
    try:
        case = Case.build(N, p1, p2, F, P=P, right_wall=wall, mu=mu)
        targets = [case] + ([case.unloaded()] if p2 > 0 else [])
        for target in targets:
            check_feasible(target.system)
        sampler = default_sampler(case)
        results = [run_chain(t, sampler, 64, 0, 32, 0, 0) for t in targets]
    except REFUSALS as err:
        assert "\n" not in str(err) and str(err).startswith("case N=")
        return None
    W = [r.batch_means.mean(axis=0) for r in results]
    G = (W[0] - (W[1] if len(W) > 1 else 0.0)) / F
    assert np.all(np.isfinite(G))
    pk = case.packing
    rows = np.array([G[pk.layer_of == i].sum() for i in range(pk.N + 1)])
    # the sum rule holds state by state. Round-off is relative to the largest load over F, and
    # grows with mu: a tangential force mu (a - c) cancels terms mu times larger than itself
    tolerance = (1e-7 + 1e-14 * mu) * max(p1, p2 * pk.P, F) / F
    np.testing.assert_allclose(rows, 1.0, atol=tolerance)
    return G


# no shrinking: a failing example is printed as drawn, and shrinking one (each costs a setup)
# takes many minutes
@settings(max_examples=24, deadline=None, derandomize=True, phases=(Phase.explicit, Phase.generate),
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(valid_inputs())
def test_every_valid_input_samples_or_refuses_in_bounded_time(inputs):
    start = time.perf_counter()
    _first_sweeps(*inputs)
    assert time.perf_counter() - start < FIRST_SWEEPS_SECONDS, inputs


@pytest.mark.parametrize("args,code", [
    ("--N 5 --p1 1 --p2 1e-6 --F 1", 0), ("--N 5 --p1 1 --p2 1e-9 --F 1", 0),
    ("--N 5 --p1 1 --p2 1 --F 1 --mu 1e6", 0), ("--N 5 --p1 1 --p2 1 --F 1 --mu 1e9", 2)])
def test_the_reported_inputs_finish_in_seconds_or_refuse(tmp_path, args, code):
    out = tmp_path / "r.nc"
    start = time.perf_counter()
    run = subprocess.run([sys.executable, "-m", "hexresponse", "response", *args.split(), "--sweeps", "200",
                          "--batches", "32", "--chains", "2", "--quiet", "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == code, run.stderr
    if code:
        assert run.stderr.count("\n") == 1 and run.stderr.startswith("error: case N=5") and not out.exists()
        return
    assert time.perf_counter() - start < 120
    ds = read_dataset(out)
    assert np.isfinite(ds["G"].values[~np.isnan(ds["G"].values)]).all()


# --- signals -------------------------------------------------------------------------------
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
@pytest.mark.parametrize("args", ["--N 12 --p1 1 --p2 1 --F 10", "--N 30 --p1 2 --p2 0 --F 1"])
def test_a_signal_stops_a_running_chain_within_a_second(tmp_path, sig, args):
    out = tmp_path / "chain.nc"
    proc = subprocess.Popen([sys.executable, "-m", "hexresponse", "sample", *args.split(), "--sweeps", "10000000",
                             "--batches", "32", "--out", str(out)], stderr=subprocess.PIPE, text=True)
    try:
        for line in proc.stderr:  # the first progress line: the kernel is running
            if "sweeps/s" in line:
                break
        time.sleep(0.5)
        sent = time.perf_counter()
        proc.send_signal(sig)
        proc.wait(timeout=30)
        elapsed = time.perf_counter() - sent
    finally:
        proc.kill()
    assert proc.returncode == 130
    assert elapsed < 1.0
    assert not out.exists() and not list(tmp_path.glob(".chain.nc*"))


# --- damaged files --------------------------------------------------------------------------
def _truncate(path: Path, keep: float = 0.5) -> None:
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * keep)])


@pytest.fixture(scope="module")
def chain_files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("damaged")
    case = Case.build(3, 1.0, 1.0, 5.0)
    setup = prepare(case, "hitandrun")
    save_setup(setup, folder / "setup.npz")
    from hexresponse.io import write_atomic
    write_atomic(sample_chain(case, "hitandrun", 64, 0, 32, 0, 0, setup=setup), folder / "chain0.nc")
    (folder / "plan.json").write_text('{"sweeps": 64, "batches": 32}')
    return case, folder


@pytest.mark.parametrize("keep", [0.0, 0.3, 0.9])
def test_a_damaged_file_gets_one_message_naming_it(chain_files, tmp_path, keep):
    case, folder = chain_files
    for name in ("chain0.nc", "setup.npz", "plan.json"):
        path = tmp_path / name
        path.write_bytes((folder / name).read_bytes())
        _truncate(path, keep)
        with pytest.raises(DamagedFile) as err:
            if name.endswith(".nc"):
                read_dataset(path)
            elif name.endswith(".npz"):
                load_setup(case, path)
            else:
                read_json(path)
        message = str(err.value)
        assert str(path) in message and "delete it and rerun" in message and "\n" not in message


def test_a_job_with_a_damaged_input_exits_with_that_message(chain_files, tmp_path):
    from hexresponse.jobs import log_to
    _, folder = chain_files
    path = tmp_path / "chain0.nc"
    path.write_bytes((folder / "chain0.nc").read_bytes())
    _truncate(path)
    log = tmp_path / "job.log"
    with pytest.raises(SystemExit) as err:
        with log_to(log):
            read_dataset(path)
    assert str(path) in str(err.value) and str(err.value).startswith("error: ")
    assert "delete it and rerun" in log.read_text()


def test_a_sliding_flow_past_what_a_float_holds_is_costed_inf_and_refused():
    """The sliding flow's reflections grow as e^(a + b N + c N^2) (`cost.sliding_reflection_rate`),
    past a float from N ~ 270: the caution and the budget then say inf, never an OverflowError,
    and a CPU limit refuses such a case in one line."""
    from hexresponse.cost import TooLargeCase, check_budget, estimate, unmixed_caution
    case = Case.build(400, 2.0, 0.0, 1.0, mu=1.0)
    assert "budgeted at inf CPU s here" in unmixed_caution(case)
    cost = estimate(case, "hitandrun", 4, 256, 100, sideways_flow_layers=400)
    assert math.isinf(cost.sweep_seconds) and math.isinf(cost.cpu_hours)
    with pytest.raises(TooLargeCase) as err:
        check_budget(cost, memory_mb=math.inf, cpu_hours=1e6)
    assert "may need inf CPU hours" in str(err.value) and "\n" not in str(err.value)
