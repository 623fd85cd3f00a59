"""The claims' measures on synthetic responses whose answers are known, and one claim sampled:
the piston wall's mirror symmetry under pressure."""
import numpy as np
import pytest

from conftest import mirror
from hexresponse.case import Case
from hexresponse.claims import (
    chi2_agreement,
    contrast,
    double_peak,
    findings_markdown,
    peaks_penetrate_deeper,
    penetration_depth,
)
from hexresponse.io import response_dataset
from hexresponse.samplers import run_chain
from hexresponse.statistics import summarise


def dataset(N, G_of, p1=2.0, p2=0.0, F=1.0, err=1e-3, converged=1, P=None):
    """A response dataset with G = G_of(layer, X - X0) and one error everywhere."""
    case = Case.build(N, p1, p2, F, P=P)
    pk = case.packing
    G = np.array([G_of(i, x) for i, x in zip(pk.layer_of, pk.X - pk.X0)])
    return response_dataset(case, G * F, np.full_like(G, err * F), np.zeros_like(G), np.zeros_like(G),
                            {"converged": converged, "rhat_max": 1.0, "ess_bulk_min": 1e9})


def peaked(i, x, amplitude=0.2, decay=None):
    """A flat interior 1/(i+1) plus a one-grain peak on both lattice directions."""
    base = 1.0 / (i + 1)
    on_edge = abs(abs(x) - i / 2) < 1e-9
    a = amplitude if decay is None else amplitude * np.exp(-i / decay)
    return base + a if on_edge and abs(x) <= i / 2 else (base if abs(x) <= i / 2 else 0.0)


def test_contrast_of_a_one_grain_peak():
    ds = dataset(20, peaked)
    c, c_err, shoulder, _ = contrast(ds, 10, "left")
    assert c == pytest.approx(0.2) and shoulder == pytest.approx(0.0) and c_err == pytest.approx(np.sqrt(2) * 1e-3)
    assert double_peak(ds).verdict == "holds"


def test_a_flat_or_wide_profile_is_no_one_grain_peak():
    assert double_peak(dataset(20, lambda i, x: peaked(i, x, amplitude=0.0))).verdict.startswith("contradicted")

    def wide(i, x):   # the peak spreads over two grains: the shoulder is as large as the step
        return peaked(i, x) + (0.2 if abs(abs(x) - (i / 2 - 1)) < 1e-9 and i > 2 else 0.0)

    assert double_peak(dataset(20, wide)).verdict.startswith("contradicted")
    assert double_peak(dataset(20, peaked, converged=0)).verdict == "holds (unconverged inputs)"


def test_chi2_agreement_accepts_equal_and_rejects_different_responses():
    a, b = dataset(20, peaked, p1=1, p2=1, F=10), dataset(30, peaked, p1=1, p2=1, F=10)
    chi2, dof, p = chi2_agreement([a, b], 15)
    assert chi2 == pytest.approx(0.0, abs=1e-12) and dof > 100 and p == pytest.approx(1.0)
    shifted = dataset(30, lambda i, x: peaked(i, x) + 0.005, p1=1, p2=1, F=10)   # 3.5 sigma on every grain
    chi2, dof2, p = chi2_agreement([a, shifted], 15)
    assert dof2 == dof and chi2 == pytest.approx(dof * 0.005 ** 2 / (2 * 1e-6)) and p < 1e-100


def test_penetration_depth_grows_with_the_decay_length():
    short = dataset(40, lambda i, x: peaked(i, x, decay=3.0), p1=1, p2=1, F=5)
    long = dataset(40, lambda i, x: peaked(i, x, decay=8.0), p1=1, p2=1, F=10)
    d_short, d_long = penetration_depth(short)[0], penetration_depth(long)[0]
    # the contrast 0.2 exp(-i/l) drops below 3 sqrt2 1e-3 at i = l log(0.2/0.00424)
    assert d_short == int(3.0 * np.log(0.2 / (3 * np.sqrt(2) * 1e-3)))
    assert d_long == int(8.0 * np.log(0.2 / (3 * np.sqrt(2) * 1e-3)))
    assert peaks_penetrate_deeper([long, short]).verdict == "holds"
    assert peaks_penetrate_deeper([dataset(40, lambda i, x: peaked(i, x, decay=3.0), p1=1, p2=1, F=10),
                                   long.assign_attrs(F=5.0)]).verdict.startswith("contradicted")


def test_findings_markdown_has_one_row_per_claim():
    rows = [{"claim": "c", "measure": "m", "value": "v", "case": "k", "verdict": "holds", "note": ""}] * 3
    page = findings_markdown(rows, "# title")
    assert page.count("\n| c |") == 3 and page.startswith("# title")


def test_piston_is_mirror_symmetric_under_pressure_sampled():
    """The piston wall's response is mirror-symmetric (exact at N = 3); sampled at N = 10 under
    pressure, every grain's W differs from its mirror image by |z| <= 4, with the error of the
    difference from the chains (mirror grains are correlated). The rigid wall, whose left and
    right differ, must fail the same test."""
    zs = {}
    for wall in ("piston", "rigid"):
        case = Case.build(10, 1.0, 1.0, 10.0, right_wall=wall)
        results = [run_chain(case, "hitandrun", 4000, 1000, 64, 11, c) for c in range(4)]
        batch = np.stack([r.batch_means for r in results])
        diff = batch - mirror(case.packing, batch.transpose(2, 0, 1)).transpose(1, 2, 0)
        W_var = np.stack([r.W_var for r in results])
        s = summarise(diff, W_var + mirror(case.packing, W_var.T).T, results[0].batch_size)
        pk = case.packing
        off_axis = np.abs(pk.X - pk.X0) > 0.25          # a grain on the axis is its own mirror image
        use = s.informative & off_axis & (s.err > 0)
        zs[wall] = s.mean[use] / s.err[use]
    assert zs["piston"].size > 150 and np.abs(zs["piston"]).max() <= 4.0
    assert np.abs(zs["rigid"]).max() > 4.0


def test_the_extrapolation_row_holds_within_three_errors_and_says_when_it_did_not_run():
    from hexresponse.claims import edge_extrapolates
    test = {"z": 0.5, "N": 80, "fitted_N": [10, 20, 40], "fit_chi2_dof": 1.3, "G": 0.30, "G_err": 0.002,
            "predicted": 0.302, "predicted_err": 0.001, "pull": -0.9}
    collapse = {"N": [10, 20, 40, 80], "extrapolation": [test]}
    assert edge_extrapolates(collapse, []).verdict == "holds"
    assert edge_extrapolates({**collapse, "extrapolation": [{**test, "pull": 4.2}]}, []).verdict == \
        "contradicted at these sizes"
    # a fit that misses the small N (chi^2/dof 40 on one dof) is the wrong model, whatever its pull
    assert edge_extrapolates({**collapse, "extrapolation": [{**test, "fit_chi2_dof": 40.0}]}, []).verdict == \
        "contradicted at these sizes"
    two_sizes = {**test, "fitted_N": [20, 40], "fit_chi2_dof": float("nan")}
    assert edge_extrapolates({**collapse, "extrapolation": [two_sizes]}, []).verdict == "holds"
    assert edge_extrapolates({"N": [10, 20, 40], "extrapolation": []}, []).verdict == "not run"


def test_the_friction_rows_report_beta_and_the_collapse_or_say_they_did_not_run():
    from hexresponse.claims import friction_collapse, friction_widening
    case = {"regime": "p2 = 0", "N": 40, "mu": 0.3, "beta": 0.52, "beta_err": 0.02, "fit_layers": [2, 30],
            "picture": "diffusive", "converged": 1}
    result = {"cases": [case, {**case, "N": 20}],
              "collapse": [{"regime": "p2 = 0", "mu": 0.3, "chi2": 40.0, "dof": 10, "p_value": 1e-5}]}
    row = friction_widening(result, "p2 = 0")
    assert row.verdict == "measured" and "β = 0.520 ± 0.020 (i 2-30), diffusive" in row.value and row.case == "N = 40"
    assert friction_collapse(result, "p2 = 0").verdict == "contradicted at these sizes"
    assert friction_widening(result, "pressure").verdict == friction_collapse(result, "pressure").verdict == "not run"
    assert row.note == ""   # no mu = 0 to compare with
    frictionless = {**case, "mu": 0.0, "beta": 0.75, "picture": "none"}
    lowered = friction_widening({**result, "cases": [frictionless, case]}, "p2 = 0").note
    assert "lowers β, away from the elastic" in lowered and "(-8.1σ)" in lowered
    assert "raises β, towards" in friction_widening(
        {**result, "cases": [{**frictionless, "beta": 0.3}, case]}, "p2 = 0").note
    assert "leaves β where it is" in friction_widening(
        {**result, "cases": [{**frictionless, "beta": 0.55}, case]}, "p2 = 0").note
    # a case without a width fit says so, and an unconverged one says it loudly, in both rows
    unfitted = {**case, "mu": 1000.0, "beta": float("nan"), "beta_err": float("nan"), "converged": 0,
                "layers": [1, 29, 31]}
    row = friction_widening({**result, "cases": [case, unfitted]}, "p2 = 0")
    assert "μ=1000: no β: a width on 1 of layers 2-30, where a fit needs 3" in row.value
    assert row.value.endswith("from its negative values) (NOT CONVERGED)")
    assert "nan" not in row.value and row.verdict == "measured (unconverged inputs)"
    unconverged = {**result, "cases": [{**c, "converged": 0} for c in result["cases"]]}
    assert "(p = 1e-05) (NOT CONVERGED inputs)" in friction_collapse(unconverged, "p2 = 0").value
