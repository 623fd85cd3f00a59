"""The figure registry: one function and one caption per entry, and the job that draws it."""
import inspect
from pathlib import Path

import numpy as np
import pytest

from hexresponse import figures
from hexresponse.figure_registry import ANALYSES, REGISTRY
from hexresponse.geometry import Packing, layer_at

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("entry", REGISTRY, ids=lambda e: e.name)
def test_every_entry_has_its_function_and_caption(entry):
    draw = getattr(figures, entry.name)
    names = set(inspect.signature(draw).parameters)
    expected = {"stem", *entry.analyses} | {k for k, on in (("responses", entry.responses), ("state", entry.state))
                                            if on}
    assert expected <= names
    assert set(entry.analyses) <= set(ANALYSES)
    assert (ROOT / "workflow" / "report" / f"{entry.name}.rst").exists()


def test_no_figure_function_is_left_out_of_the_registry():
    drawn = {name for name, f in vars(figures).items() if name.startswith("fig") and callable(f)}
    assert drawn == {entry.name for entry in REGISTRY}


def test_layer_and_edge_lookups():
    assert layer_at(0.5, 10) == 5 and layer_at(0.55, 10) is None and layer_at(0.8, 30) == 24
    pk = Packing(6, 13)
    for i in range(1, 7):
        for side, sign in (("left", -1), ("right", 1)):
            assert pk.X[pk.grain_index(i, pk.edge_column(i, side))] == pk.X0 + sign * i / 2
    narrow = Packing(6, 5)   # the lattice directions leave the packing: the nearest end grain
    assert narrow.edge_column(6, "left") == 0 and narrow.edge_column(6, "right") == 4


def test_against_mu_draws_only_the_unconverged_cases_hollow():
    import matplotlib.pyplot as plt

    from hexresponse.figures import _against_mu
    cases = [{"edge": 0.12, "edge_err": 0.001}, {"edge": 0.09, "edge_err": 0.001}, {"edge": 0.04, "edge_err": 0.002}]
    fig, ax = plt.subplots()
    _against_mu(ax, cases, "edge", np.array([0.0, 0.3, 1.0]), np.array([True, True, False]), "C0", "edge")
    hollow = [line for line in ax.lines if line.get_markerfacecolor() in ("white", (1.0, 1.0, 1.0, 1.0))]
    assert len(hollow) == 1 and list(hollow[0].get_xdata()) == [1.0] and list(hollow[0].get_ydata()) == [0.04]
    plt.close(fig)


def test_fig10_draws_every_mu_and_n_and_marks_the_unconverged(tmp_path):
    from hexresponse.analysis import friction_width
    from test_analysis import _widening
    datasets = [_widening(N, lambda i: 0.2 * i, mu=mu) for N in (8, 16) for mu in (0.0, 0.5)]
    datasets[-1].attrs["converged"] = 0
    result = friction_width(datasets)
    figures.fig10_friction_width(datasets, result, tmp_path / "fig10")
    assert (tmp_path / "fig10.pdf").stat().st_size > 0 and (tmp_path / "fig10.png").stat().st_size > 0
    assert [c["converged"] for c in result["cases"] if c["N"] == 16] == [1, 0]


def test_fig10_says_no_beta_where_no_width_was_fitted(tmp_path, monkeypatch):
    """A case whose rows have no positive second moment has no β; its legend says so, never nan."""
    from hexresponse.analysis import friction_width
    from test_analysis import _widening
    datasets = [_widening(N, lambda i: 0.2 * i, mu=mu) for N in (8, 16) for mu in (0.0, 1000.0)]
    G = datasets[-1].G.values
    G[1:] = np.where(np.arange(G.shape[1]) == 0, -1.0, 2.0 / (G.shape[1] - 1))  # the far column below zero
    result = friction_width(datasets)
    assert not np.isfinite(result["cases"][-1]["beta"])
    legends = []
    monkeypatch.setattr(figures, "save", lambda fig, stem: legends.extend(
        t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()))
    figures.fig10_friction_width(datasets, result, tmp_path / "fig10")
    assert "μ = 1000: no β" in legends and not any("nan" in t for t in legends)
