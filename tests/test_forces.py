"""Force system and q-coordinates: balance, sum rule and round trips on random states."""
import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from hexresponse.case import Case
from hexresponse.feasibility import analyse
from hexresponse.geometry import SQRT3, Packing
from hexresponse.qcoords import QMap

cases = st.builds(
    lambda N, half_P, p2, F, wall: (N, 2 * half_P + 1, p2, F, wall),
    st.integers(1, 5), st.integers(1, 5), st.sampled_from([0.0, 0.5, 1.0]),
    st.floats(0.1, 10.0), st.sampled_from(["rigid", "piston"]))


def random_state(case, rng):
    """A random point of the polytope: from the interior point along a random chord."""
    hull = analyse(case.system)
    pos = hull.positive
    basis = scipy.linalg.null_space(case.system.A[:, pos].toarray())
    f = hull.interior.copy()
    if basis.shape[1] == 0:
        return f
    for _ in range(3):
        v = np.zeros_like(f)
        v[pos] = basis @ rng.normal(size=basis.shape[1])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -f / v
        lo, hi = t[v > 0].max(initial=-np.inf), t[v < 0].min(initial=np.inf)
        f = f + (lo + (hi - lo) * rng.random()) * v
    return np.clip(f, 0, None)


@settings(max_examples=40, deadline=None)
@given(cases, st.integers(0, 2**32 - 1))
def test_random_feasible_states_balance_and_sum_rule(params, seed):
    N, P, p2, F, wall = params
    p1 = 2.0 * (P * p2 + F) / SQRT3 + 0.1   # large enough for every case to be feasible
    case = Case.build(N, p1, p2, F, P=P, right_wall=wall)
    f = random_state(case, np.random.default_rng(seed))
    system = case.system
    assert f.min() >= 0
    assert system.residual(f) < 1e-9 * max(p1, F)
    W = system.W(f)
    rows = np.add.reduceat(W, case.packing.row_start[:-1])
    assert np.allclose(rows, P * p2 + F, rtol=1e-10)


@settings(max_examples=40, deadline=None)
@given(cases, st.integers(0, 2**32 - 1))
def test_q_round_trip_is_identity(params, seed):
    N, P, p2, F, _ = params
    p1 = 2.0 * (P * p2 + F) / SQRT3 + 0.1
    case = Case.build(N, p1, p2, F, P=P)
    qmap = QMap(case.system)
    q = qmap.with_fixed(np.random.default_rng(seed).random(case.packing.n_grains))
    f = qmap.forces(q)
    assert f.min() >= -1e-12                      # p1 this large keeps every lateral positive
    assert case.system.residual(f) < 1e-10 * p1
    W = case.system.W(f)
    carries = W > 1e-12
    assert np.allclose(qmap.q_of(f)[carries], q[carries], atol=1e-10)
    assert np.allclose(qmap.forces(qmap.q_of(f)), f, atol=1e-10 * p1)


def test_named_forces_on_a_bulk_grain():
    case = Case.build(4, 3.0, 0.5, 1.0, P=7)
    pk, system = case.packing, case.system
    f = random_state(case, np.random.default_rng(1))
    forces = system.grain_forces(f)
    g = pk.grain_index(2, 3)
    F1, F2, F3, F4, F5, F6 = forces[g]
    # the paper's Eq. (1): F5 = F2 + (F4 - F3), F6 = F1 - (F4 - F3)
    assert F5 == pytest.approx(F2 + F4 - F3, abs=1e-10)
    assert F6 == pytest.approx(F1 - (F4 - F3), abs=1e-10)
    # the end grains of even rows lack their outer diagonals
    assert np.isnan(forces[pk.grain_index(2, 0), [0, 4]]).all()
    assert np.isnan(forces[pk.grain_index(2, 6), [1, 5]]).all()


def test_geometry_counts():
    pk = Packing(3, 7)
    assert list(pk.row_lengths) == [7, 6, 7, 6]
    assert pk.X[pk.grain_index(1, 0)] == 0.5
    assert pk.grain_index(2, 4) == 7 + 6 + 4
    assert (pk.layer_of[pk.grain_index(2, 4)], pk.column_of[pk.grain_index(2, 4)]) == (2, 4)
    # every contact has unit length
    a, b = pk.contacts.T
    assert np.allclose(np.hypot(pk.X[a] - pk.X[b], pk.y[a] - pk.y[b]), 1.0)
