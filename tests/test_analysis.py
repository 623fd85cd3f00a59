"""The scaling-collapse fits against synthetic responses whose exponents are known."""
import numpy as np
import pytest

from hexresponse.analysis import (
    collapse,
    collapse_grains,
    edge_series,
    fit_peak_decay,
    interior_profile,
    peak_width,
    penetration,
    penetration_table,
    width_exponent,
)
from hexresponse.case import Case
from hexresponse.io import response_dataset

NS = (10, 20, 40)


def synthetic(N, a=1.0, h=lambda z: 0.30 + 0.10 * z, c=lambda z: 0.20 + 0.0 * z, d=lambda z: 0.0 * z,
              interior_d=0.0, edge=None, rel_err=1e-3, converged=1):
    """A p2 = 0 dataset with G = N^-a g(x, z) (1 + interior_d/N) inside the triangle and
    G = h(z) + c(z)/N + d(z)/N^2 on both edges (or edge(z, N) if given)."""
    case = Case.build(N, 2.0, 0.0, 1.0)
    pk = case.packing
    x, z = pk.x_reduced, pk.z_reduced
    G = np.full(pk.n_grains, 1e-3)
    G[pk.interior] = N ** -a * ((1.0 + 0.5 * x) * (1.0 + z))[pk.interior] * (1 + interior_d / N)
    for side in ("left", "right"):
        grains = pk.edge_grains(side)
        zg = z[grains]
        G[grains] = edge(zg, N) if edge else h(zg) + c(zg) / N + d(zg) / N ** 2
    ds = response_dataset(case, G * case.F, rel_err * G * case.F, np.zeros_like(G), np.zeros_like(G),
                          {"converged": converged, "rhat_max": 1.0, "ess_bulk_min": 1e9})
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
    at = result["edge"]["at"]
    for z in (0.25, 0.5, 0.75):
        assert at[f"{z:g}"]["h"] == pytest.approx(0.30 + 0.10 * z, abs=1e-9)
        assert at[f"{z:g}"]["c"] == pytest.approx(0.20, abs=1e-7)
    assert at["0.25"]["N_used"] == [20, 40]            # z = 1/4 is no layer of N = 10
    assert result["edge"]["preferred"] == "h + c/N"    # the quadratic fits as well, with one parameter more
    assert result["edge"]["models"]["h + c/N"]["chi2_dof"] < 1e-9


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


NS4 = (10, 20, 30, 40)


def test_edge_quadratic_correction_is_preferred_and_recovered():
    data = [synthetic(N, c=lambda z: -0.5 + 0 * z, d=lambda z: 4.0 + 0 * z) for N in NS4]
    result = collapse(data, interior_depths=(0.5,), edge_depths=(0.5,))
    edge = result["edge"]
    assert edge["preferred"] == "h + c/N + d/N^2"
    assert edge["models"]["h + c/N"]["chi2_dof"] > 10
    assert edge["at"]["0.5"]["h"] == pytest.approx(0.35, abs=1e-9)
    assert edge["shared_depths"] == pytest.approx([k / 10 for k in range(1, 10)])


def test_power_law_edge_is_preferred_and_falls_to_zero():
    data = [synthetic(N, edge=lambda z, N: (0.5 - 0.3 * z) * N ** -0.3) for N in NS4]
    result = collapse(data, interior_depths=(0.5,), edge_depths=(0.5,))
    edge = result["edge"]
    assert edge["preferred"] == "A N^-b"
    assert edge["power_law"]["b"] == pytest.approx(0.3, abs=1e-9)
    assert edge["at"]["0.5"]["h"] == 0.0                # b > 0: no finite edge as N -> infinity


def test_interior_correction_recovers_a_and_d():
    data = [synthetic(N, interior_d=3.0) for N in NS4]
    interior = collapse(data, interior_depths=(0.5, 0.8), edge_depths=(0.5,))["interior"]
    plain = next(f for f in interior["models"] if f["model"] == "N^-a g" and f["subset"] == "all N")
    corrected = next(f for f in interior["models"] if f["model"] == "N^-a g (1 + d/N)" and f["subset"] == "all N")
    assert abs(plain["a"] - 1.0) > 0.05                 # the correction biases the plain fit
    assert corrected["a"] == pytest.approx(1.0, abs=1e-6) and corrected["d"] == pytest.approx(3.0, abs=1e-4)
    assert interior["preferred"] == "N^-a g (1 + d/N)" and interior["a"] == pytest.approx(1.0, abs=1e-6)
    assert {f["subset"] for f in interior["models"]} == {"all N", "N >= 20"}


def test_unconverged_cases_are_left_out_while_three_remain():
    data = [synthetic(N, converged=int(N != 30)) for N in NS4]
    result = collapse(data, interior_depths=(0.5,), edge_depths=(0.5,))
    assert result["N"] == [10, 20, 40] and result["N_excluded_unconverged"] == [30]
    few = [synthetic(N, converged=int(N == 10)) for N in (10, 20, 40)]
    result = collapse(few, interior_depths=(0.5,), edge_depths=(0.5,))
    assert result["N"] == [10, 20, 40] and result["unconverged_inputs"] == [20, 40]


# --- penetration and width under pressure ------------------------------------------------------
def test_decay_fits_recover_length_and_exponent():
    i = np.arange(1, 31, dtype=float)
    err = np.full_like(i, 1e-4)
    G = 0.4 * np.exp(-i / 6.0) + 0.02
    result = fit_peak_decay(i, G, err)
    assert result["preferred"] == "A exp(-i/l) + B"
    fit = result["fits"]["A exp(-i/l) + B"]
    assert fit["l"] == pytest.approx(6.0, rel=1e-6) and fit["B"] == pytest.approx(0.02, abs=1e-7)
    power = fit_peak_decay(i, 0.5 * i ** -0.7, err)
    assert power["preferred"] == "A i^-c" and power["fits"]["A i^-c"]["c"] == pytest.approx(0.7, rel=1e-6)


def pressure_dataset(N, G_of, err=1e-4):
    case = Case.build(N, 1.0, 1.0, 10.0)
    pk = case.packing
    G = np.array([G_of(i, x) for i, x in zip(pk.layer_of, pk.X - pk.X0)])
    return response_dataset(case, G * case.F, np.full_like(G, err * case.F), np.zeros_like(G), np.zeros_like(G),
                            {"converged": 1, "rhat_max": 1.0, "ess_bulk_min": 1e9})


def test_width_of_a_one_grain_peak_and_of_a_gaussian():
    def sharp(i, x):
        return 0.01 + (0.2 if abs(abs(x) - i / 2) < 1e-9 else 0.0)

    i, width, _ = peak_width(pressure_dataset(30, sharp), "left")
    assert list(i) == list(range(8, 31)) and np.allclose(width, 0.0)

    def gaussian(i, x):
        d, s = abs(x) - i / 2, 0.25 * np.sqrt(max(i, 1))
        return 0.01 + 0.2 * np.exp(-d * d / (2 * s ** 2))

    i, width, err = peak_width(pressure_dataset(30, gaussian), "right")
    # the 3-grain window trims a wider peak's tails: within 2% up to 0.87 grain (i = 12),
    # 5% low at 1 grain (i = 16), 19% low at 1.4 grains (i = 30), as the docstring says
    narrow = i <= 12
    assert np.allclose(width[narrow], 0.25 * np.sqrt(i[narrow]), rtol=0.02) and np.all(err > 0)
    assert width[i == 16][0] == pytest.approx(0.95, abs=0.01)
    assert width[-1] / (0.25 * np.sqrt(30)) == pytest.approx(0.81, abs=0.01)
    exponent = width_exponent(i[narrow], width[narrow], err[narrow])
    assert exponent["beta"] == pytest.approx(0.5, abs=0.05)


def test_the_width_exponent_error_covers_a_scatter_larger_than_the_points_errors():
    """Points whose real scatter is 10 times their stated errors: over many draws, beta spreads
    as its Birge-scaled error says, not as the stated errors alone would (10 times less)."""
    rng = np.random.default_rng(7)
    i = np.arange(2.0, 16.0)
    err = 1e-3 * 0.8 * np.sqrt(i)
    fits = [width_exponent(i, 0.8 * np.sqrt(i) * np.exp(rng.normal(0, 10e-3, i.size)), err) for _ in range(400)]
    spread = np.std([f["beta"] for f in fits])
    assert np.median([f["beta_err"] for f in fits]) == pytest.approx(spread, rel=0.15)
    assert np.median([f["beta_err_stat"] for f in fits]) == pytest.approx(spread / 10, rel=0.15)
    # where the stated errors are the real ones, the error is not scaled down below them
    honest = width_exponent(i, 0.8 * np.sqrt(i) * np.exp(rng.normal(0, 1e-3, i.size)), err)
    assert honest["beta_err"] >= honest["beta_err_stat"] and honest["beta"] == pytest.approx(0.5, abs=0.01)


def test_penetration_reports_every_case_and_side():
    ds = pressure_dataset(20, lambda i, x: 0.01 + (0.3 * np.exp(-i / 5) if abs(abs(x) - i / 2) < 1e-9 else 0.0))
    result = penetration([ds])
    side = result["cases"][0]["sides"]["left"]
    assert side["decay"]["layers"] == [1, 15]   # i <= 0.75 N
    assert side["decay"]["preferred"] == "A exp(-i/l) + B"
    assert side["decay"]["fits"]["A exp(-i/l) + B"]["l"] == pytest.approx(5.0, rel=1e-6)
    rows = penetration_table(result)
    assert {r["side"] for r in rows} == {"left", "right"} and len(rows) == 2 * (3 + 1)


def test_the_friction_numbers_are_read_at_z_one_half():
    from hexresponse.analysis import contrast, friction
    from hexresponse.case import Case
    from hexresponse.merge import exact_dataset

    case = Case.build(4, 2.0, 0.0, 1.0)
    ds = exact_dataset(case)
    (row,) = friction([ds])["cases"]
    pk = case.packing
    edges = [ds.G.values[2, pk.edge_column(2, side)] for side in ("left", "right")]
    assert row["regime"] == "p2 = 0" and row["layer"] == 2 and row["mu"] == 0.0
    assert row["edge"] == pytest.approx(np.mean(edges)) and row["edge"] > 0
    assert row["contrast"] == pytest.approx(np.mean([contrast(ds, 2, s)[0] for s in ("left", "right")]))
    assert row["centre"] == pytest.approx(ds.G.values[2, pk.grain_index(2, pk.j0) - pk.row_start[2]])
    assert np.isnan(row["width"])  # a 3-grain window needs layers 8 and deeper


def test_the_edge_fit_from_n40_predicts_larger_n_and_sees_a_wrong_model():
    """h + c/N fitted on N <= 40 predicts N = 80 exactly where the edge is h + c/N (pull ~ 0).
    Where it is not (a 1/N^2 term), the fit misses the small N already: its chi^2/dof is large,
    and the Birge ratio widens the prediction's error to cover the miss at N = 80."""
    from hexresponse.analysis import edge_extrapolation
    Ns = (10, 20, 40, 80)
    right = {N: synthetic(N) for N in Ns}
    tests = edge_extrapolation(right, (0.25, 0.5))
    assert [(t["z"], t["N"]) for t in tests] == [(0.25, 80), (0.5, 80)]
    assert tests[0]["fitted_N"] == [20, 40] and tests[1]["fitted_N"] == [10, 20, 40]
    assert all(abs(t["pull"]) < 1e-6 and t["predicted_err"] > 0 for t in tests)
    wrong = {N: synthetic(N, d=lambda z: 30.0 + 0.0 * z) for N in Ns}
    (miss,) = edge_extrapolation(wrong, (0.5,))
    assert miss["fit_chi2_dof"] > 100 and abs(miss["pull"]) < 3
    assert abs(miss["G"] - miss["predicted"]) > 10 * miss["G_err"]
    assert edge_extrapolation({N: right[N] for N in (10, 20, 40)}, (0.5,)) == []   # nothing beyond N = 40


def _widening(N, width, p2=0.0, mu=0.3, err=1e-4):
    """A response whose every row is a Gaussian about the load's column of width `width(i)`
    grains (G summing to 1 per row, as the sum rule has it)."""
    case = Case.build(N, 2.0 if p2 == 0 else 1.0, p2, 1.0 if p2 == 0 else 10.0, mu=mu)
    pk = case.packing
    G = np.zeros(pk.n_grains)
    for i in range(N + 1):
        row = pk.layer_of == i
        X = pk.X[row] - pk.X0
        g = np.exp(-X ** 2 / (2 * max(width(i), 0.3) ** 2))
        G[row] = g / g.sum()
    return response_dataset(case, G * case.F, np.full(pk.n_grains, err * case.F), np.zeros_like(G),
                            np.zeros_like(G), {"converged": 1, "rhat_max": 1.0, "ess_bulk_min": 1e9})


@pytest.mark.parametrize("beta,picture", [(0.5, "diffusive"), (1.0, "elastic")])
def test_the_width_exponent_and_picture_of_a_single_peak_are_recovered(beta, picture):
    from hexresponse.analysis import friction_width
    # narrow enough to stay clear of the walls at every fitted layer (sigma <= 6 of 40 grains)
    result = friction_width([_widening(N, lambda i: 0.2 * i ** beta if beta == 1.0 else 0.8 * i ** beta)
                             for N in (20, 40)])
    for case in result["cases"]:
        assert case["beta"] == pytest.approx(beta, abs=0.03) and case["picture"] == picture
        assert not case["double_peak"] and case["fit_layers"] == [2, int(0.75 * case["N"])]
    # sigma ~ i collapses at fixed z (sigma/N = 0.2 z); sigma ~ sqrt(i) does not (sigma/N ~ 1/sqrt N)
    (collapse,) = result["collapse"]
    assert collapse["N"] == [20, 40] and (collapse["p_value"] > 1e-3) == (beta == 1.0)


def test_a_row_without_a_positive_second_moment_is_left_out_and_not_counted_as_agreeing():
    """G may take negative values (noise; load taken off the grains by the walls); where a row's
    second moment is then not positive it has no width. The collapse must skip that depth, not
    take an error of 1e13 as agreement."""
    from hexresponse.analysis import friction_width
    cases = [_widening(N, lambda i: 0.2 * i) for N in (10, 20)]
    noisy = cases[1]
    pk = Case.from_attrs(noisy.attrs).packing
    i = 10                                           # z = 1/2, a depth of both N
    columns = pk.column_of[pk.layer_of == i]
    X = pk.X[pk.layer_of == i] - pk.X0
    G = np.where(np.abs(X) < 0.6, 1.0, 0.0) - 0.2 * (np.abs(X) == np.abs(X).max())
    noisy.G.values[i, columns] = G                   # sums to 0.6 > 0, second moment < 0
    result = friction_width(cases)
    widened = {c["N"]: c for c in result["cases"]}
    assert i not in widened[20]["layers"] and i - 1 in widened[20]["layers"]
    assert np.isfinite(widened[20]["width_err"]).all() and max(widened[20]["width_err"]) < 1
    (collapse,) = result["collapse"]
    assert 0.5 not in [d["z"] for d in collapse["depths"]] and collapse["dof"] == len(collapse["depths"])
    assert collapse["p_value"] > 1e-3                # sigma ~ i collapses at every other depth


def test_two_propagating_peaks_are_told_from_an_elastic_one():
    """G on the two lattice directions only: sigma = i/2 as for an elastic beta = 1, but both
    contrasts say two peaks remain."""
    from hexresponse.analysis import friction_width
    case = Case.build(20, 2.0, 0.0, 1.0, mu=0.3)
    pk = case.packing
    G = np.zeros(pk.n_grains)
    G[pk.grain_index(0, pk.j0)] = 1.0
    for side in ("left", "right"):
        G[pk.edge_grains(side)] = 0.5
    ds = response_dataset(case, G, np.full(pk.n_grains, 1e-4), np.zeros_like(G), np.zeros_like(G),
                          {"converged": 1, "rhat_max": 1.0, "ess_bulk_min": 1e9})
    (case,) = friction_width([ds])["cases"]
    assert case["double_peak"] and case["picture"].startswith("propagating")
    assert case["beta"] == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("p2", [0.0, 1.0])
def test_the_limit_mu_to_zero_is_compared_with_mu_zero_and_with_the_exact_tiny_case(p2):
    from hexresponse.analysis import friction_width
    from hexresponse.claims import friction_limit
    same = [_widening(10, lambda i: 0.8 * i ** 0.5, p2=p2, mu=mu) for mu in (0.0, 0.001)]
    wider = _widening(10, lambda i: 0.9 * i ** 0.5, p2=p2, mu=0.001)
    (agree,) = friction_width(same)["limit"]
    (differ,) = friction_width([same[0], wider])["limit"]
    assert agree["mu"] == 0.001 and agree["p_value"] > 0.5 and agree["largest_z"] < 1e-9
    assert differ["p_value"] < 1e-3 and differ["largest_z"] > 10
    exact = agree["exact"]["layer_1_G"]
    # the exact limit: the frictionless split under pressure is not friction's mu -> 0+ one; at p2 = 0 it is
    assert np.allclose(exact["0"], exact["0.001"], atol=1e-4) == (p2 == 0)
    row = friction_limit(friction_width([same[0], wider]))
    assert row.verdict == "measured" and "differs" in row.note
    assert friction_width([same[0]])["limit"] == [] and friction_limit({"limit": []}).verdict == "not run"


def test_the_edge_limit_error_covers_a_scatter_larger_than_the_points_errors():
    """Edge points of six N whose scatter is 10 times their stated errors: over many draws, h's
    spread is what its Birge-scaled error says, and a fit of two N (no dof) is not scaled."""
    from hexresponse.analysis import _fit_edge_model
    rng = np.random.default_rng(11)
    Ns = np.array([10.0, 20, 30, 40, 60, 80])
    exact = 0.35 + 0.2 / Ns
    err = np.full(Ns.size, 1e-3)
    fits = [_fit_edge_model("h + c/N", Ns, exact + rng.normal(0, 1e-2, Ns.size), err) for _ in range(400)]
    spread = np.std([f["h"] for f in fits])
    assert np.sqrt(np.mean([f["h_err"] ** 2 for f in fits])) == pytest.approx(spread, rel=0.15)
    two = _fit_edge_model("h + c/N", Ns[:2], exact[:2] + [0.05, -0.05], err[:2])
    assert two["h_err"] == pytest.approx(_fit_edge_model("h + c/N", Ns[:2], exact[:2], err[:2])["h_err"])
