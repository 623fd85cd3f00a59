"""Exact responses: the reference table of docs/model.md, q-model rationals, sum rule and symmetry."""
from fractions import Fraction

import numpy as np
import pytest

from conftest import mirror
from hexresponse.case import Case
from hexresponse.exact import (
    MAX_EXACT_DIMENSION,
    TooLargeForExact,
    centroid,
    exact_response,
    polytope_dimension,
    qmodel_rationals,
)
from hexresponse.geometry import Packing

REFERENCE_TABLE = [
    ("rigid", 2, 2, "1/4 1/2 1/4"),
    ("rigid", 3, 2, "2/7 3/7 2/7"),
    ("rigid", 3, 3, "1/7 5/14 5/14 1/7"),
    ("piston", 3, 2, "5/16 3/8 5/16"),
    ("piston", 3, 3, "5/32 11/32 11/32 5/32"),
]


def edge_row(packing, values, i):
    left, right = packing.edge_column(i, "left"), packing.edge_column(i, "right")
    return [values[packing.grain_index(i, j)] for j in range(left, right + 1)]


@pytest.mark.parametrize("wall,N,layer,expected", REFERENCE_TABLE)
def test_reference_table_by_centroid(wall, N, layer, expected):
    case = Case.build(N, 2.0, 0.0, 1.0, right_wall=wall)
    G = exact_response(case.packing, case.loads, method="centroid")["G"]
    row = edge_row(case.packing, G, layer)
    want = [Fraction(s) for s in expected.split()]
    assert [Fraction(g).limit_denominator(1000) for g in row] == want
    assert np.allclose(row, [float(w) for w in want], atol=1e-10, rtol=0)


@pytest.mark.parametrize("wall,N,layer,expected", [r for r in REFERENCE_TABLE if r[0] == "rigid"])
def test_reference_table_by_qmodel_rationals(wall, N, layer, expected):
    packing = Packing(N, 2 * N + 1)
    exact = qmodel_rationals(packing)
    assert edge_row(packing, exact, layer) == [Fraction(s) for s in expected.split()]


@pytest.mark.parametrize("N,P", [(2, 5), (3, 7), (3, 5), (2, 3)])
def test_centroid_agrees_with_qmodel(N, P):
    case = Case.build(N, 2.0, 0.0, 1.0, P=P)   # P < 2N + 1: the triangle meets the walls
    G = exact_response(case.packing, case.loads, method="centroid")["G"]
    rationals = qmodel_rationals(case.packing)
    assert len(rationals) > 0
    for g, value in rationals.items():
        assert G[g] == pytest.approx(float(value), abs=1e-10)
    outside = np.setdiff1d(np.arange(case.packing.n_grains), list(rationals))
    assert np.all(np.abs(G[outside]) < 1e-12)


def test_qmodel_holds_throughout_unconstrained_regime():
    # F/p1 = sqrt3/2 exactly is the edge of the unconstrained regime: still the q-model.
    case = Case.build(3, 2 / np.sqrt(3), 0.0, 1.0)
    G = exact_response(case.packing, case.loads, method="centroid")["G"]
    for g, value in qmodel_rationals(case.packing).items():
        assert G[g] == pytest.approx(float(value), abs=1e-9)


REGIMES = [
    dict(N=3, P=7, p1=2.0, p2=0.0, F=1.0),   # unconstrained
    dict(N=3, P=7, p1=1.0, p2=0.0, F=3.0),   # constrained, F/p1 = 3
    dict(N=3, P=7, p1=1.0, p2=0.0, F=5.0),   # constrained, F/p1 = 5
    dict(N=2, P=5, p1=1.0, p2=1.0, F=1.0),   # pressure
    dict(N=2, P=5, p1=1.0, p2=1.0, F=3.0),
]


@pytest.mark.parametrize("wall", ["rigid", "piston"])
@pytest.mark.parametrize("regime", REGIMES, ids=lambda r: f"N{r['N']}P{r['P']}p1{r['p1']}p2{r['p2']}F{r['F']}")
def test_sum_rule_every_row(wall, regime):
    case = Case.build(right_wall=wall, **regime)
    G = exact_response(case.packing, case.loads)["G"]
    rows = np.add.reduceat(G, case.packing.row_start[:-1])
    assert np.allclose(rows, 1.0, atol=1e-10)


@pytest.mark.parametrize("regime", REGIMES, ids=lambda r: f"N{r['N']}p1{r['p1']}p2{r['p2']}F{r['F']}")
def test_piston_is_mirror_symmetric(regime):
    case = Case.build(right_wall="piston", **regime)
    G = exact_response(case.packing, case.loads)["G"]
    assert np.allclose(G, mirror(case.packing, G), atol=1e-9)


def test_rigid_wall_breaks_mirror_symmetry_when_constrained():
    unconstrained = Case.build(3, 2.0, 0.0, 1.0)
    G = exact_response(unconstrained.packing, unconstrained.loads)["G"]
    assert np.allclose(G, mirror(unconstrained.packing, G), atol=1e-10)
    constrained = Case.build(3, 1.0, 0.0, 3.0)
    G = exact_response(constrained.packing, constrained.loads)["G"]
    assert np.abs(G - mirror(constrained.packing, G)).max() > 0.05


def test_dimension_seven_polytope():
    case = Case.build(2, 1.0, 1.0, 1.0, P=5)
    assert polytope_dimension(case.system) == 7
    f = centroid(case.system)
    assert case.system.residual(f) < 1e-10
    assert f.min() > 0  # the centroid of a full-dimensional polytope is interior


def test_too_large_is_refused_clearly():
    case = Case.build(3, 1.0, 1.0, 1.0, P=7)
    assert polytope_dimension(case.system) > MAX_EXACT_DIMENSION
    with pytest.raises(TooLargeForExact, match="N=3"):
        centroid(case.system)


def test_auto_routes_the_qmodel_regime_to_the_rationals():
    inside = Case.build(4, 1.0, 0.0, 0.5, P=9)     # dimension 10: beyond the centroid's reach
    result = exact_response(inside.packing, inside.loads)
    assert result["method"] == "qmodel"
    pk = inside.packing
    assert result["G_rational"][pk.grain_index(4, pk.edge_column(4, "right"))] == "1/11"
    rows = np.add.reduceat(result["G"], inside.packing.row_start[:-1])
    assert np.allclose(rows, 1.0, atol=1e-14)
    constrained = Case.build(3, 1.0, 0.0, 3.0)     # F/p1 > sqrt3/2: laterals bind, the centroid
    assert exact_response(constrained.packing, constrained.loads)["method"] == "centroid"
    with pytest.raises(ValueError, match="outside the q-model regime"):
        exact_response(constrained.packing, constrained.loads, method="qmodel")


@pytest.mark.parametrize("N", range(1, 7))
def test_bottom_edge_follows_two_over_n_squared_plus_n_plus_two(N):
    # the bottom grain on a lattice direction: 1/2, 1/4, 1/7, 1/11, 1/16, 1/22 (N = 7, 8 by hand: 1/29, 1/37)
    packing = Packing(N, 2 * N + 1)
    rationals = qmodel_rationals(packing)
    for side in ("left", "right"):
        assert rationals[packing.grain_index(N, packing.edge_column(N, side))] == Fraction(2, N * N + N + 2)
    rows = {}
    for g, value in rationals.items():
        rows[packing.layer_of[g]] = rows.get(packing.layer_of[g], 0) + value
    assert set(rows.values()) == {1}   # the sum rule, exactly


def test_qmodel_refuses_beyond_its_reach():
    with pytest.raises(TooLargeForExact, match="N <= 8"):
        qmodel_rationals(Packing(9, 19))
