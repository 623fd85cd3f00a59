"""The scaling-collapse fits against synthetic responses whose exponents are known."""
import numpy as np
import pytest

from hexresponse.analysis import collapse, collapse_grains, edge_series, interior_profile
from hexresponse.case import Case
from hexresponse.io import response_dataset

NS = (10, 20, 40)


def synthetic(N, a=1.0, h=lambda z: 0.30 + 0.10 * z, c=lambda z: 0.20 + 0.0 * z, rel_err=1e-3):
    """A p2 = 0 dataset with G = N^-a g(x, z) inside the triangle (g linear in x, so the
    collapse's interpolation is exact) and G = h(z) + c(z)/N on both edges."""
    case = Case.build(N, 2.0, 0.0, 1.0)
    pk = case.packing
    x, z = pk.x_reduced, pk.z_reduced
    G = np.full(pk.n_grains, 1e-3)
    G[pk.interior] = N ** -a * ((1.0 + 0.5 * x) * (1.0 + z))[pk.interior]
    for side in ("left", "right"):
        edge = pk.edge_grains(side)
        G[edge] = h(z[edge]) + c(z[edge]) / N
    ds = response_dataset(case, G * case.F, rel_err * G * case.F, np.zeros_like(G), np.zeros_like(G),
                          {"converged": 1, "rhat_max": 1.0, "ess_min": 1e9})
    return ds


@pytest.mark.parametrize("a", [1.0, 0.7])
def test_interior_exponent_is_recovered(a):
    result = collapse([synthetic(N, a=a) for N in NS], interior_depths=(0.5, 0.8), edge_depths=(0.5,))
    assert result["interior"]["a"] == pytest.approx(a, abs=1e-9)
    assert result["interior"]["chi2_dof"] < 1e-12
    assert result["interior"]["depths"] == [0.5, 0.8]


def test_depth_that_is_not_a_layer_of_every_N_is_skipped():
    result = collapse([synthetic(N) for N in (10, 20)], interior_depths=(0.5, 0.55), edge_depths=(0.5,))
    assert result["interior"]["depths_not_shared"] == [0.55] and result["interior"]["depths"] == [0.5]


def test_edge_h_and_c_are_recovered():
    result = collapse([synthetic(N) for N in NS], interior_depths=(0.5,), edge_depths=(0.25, 0.5, 0.75))
    at = result["edge"]["h_plus_c_over_N"]["at"]
    for z in (0.25, 0.5, 0.75):
        assert at[f"{z:g}"]["h"] == pytest.approx(0.30 + 0.10 * z, abs=1e-9)
        assert at[f"{z:g}"]["c"] == pytest.approx(0.20, abs=1e-7)
    assert result["edge"]["h_plus_c_over_N"]["chi2_dof"] < 1e-9


def test_an_N_independent_edge_has_power_law_b_zero():
    result = collapse([synthetic(N, c=lambda z: 0.0 * z) for N in NS], interior_depths=(0.5,), edge_depths=(0.5,))
    assert result["edge"]["power_law"]["b"] == pytest.approx(0.0, abs=1e-9)


def test_edge_series_and_interior_read_the_packing_lookups():
    ds = synthetic(10)
    pk = Case.from_attrs(ds.attrs).packing
    i, z, G, _ = edge_series(ds, "left")
    assert list(i) == list(range(1, 11)) and np.allclose(z, i / 10)
    assert np.allclose(ds.X.values[i, pk.column_of[pk.edge_grains("left")]], pk.X0 - i / 2)
    x, _, _ = interior_profile(ds, 5)
    assert np.all(np.abs(x) < 0.25) and len(x) == 4   # layer 5: X0 - 2 .. X0 + 1 (odd row) minus the edges
    mask = collapse_grains(pk, (0.5,), (0.5,))
    assert mask.sum() == len(x) + 1   # the interior of layer 5 and the right edge at layer 5
