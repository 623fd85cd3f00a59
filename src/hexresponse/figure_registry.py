"""Every figure of the pipeline, one entry each: what it reads and which settings it takes.

The figure rules are generated from this registry (workflow/rules/figures.smk), the
figure job calls `hexresponse.figures.<name>` with the inputs an entry names, and the
output checker expects one PDF and one PNG per entry. Adding a figure is one entry here,
one function of that name in `figures`, and its caption in workflow/report/<name>.rst.
ANALYSES names the analysis results a figure may read; each is a rule with a json output.
This module imports nothing heavy, so the workflow can read it at parse time.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

FORMATS = ("pdf", "png")
ANALYSES = ("collapse", "penetration", "force_distribution", "friction")


def _no_params(config: dict) -> dict:
    return {}


@dataclass(frozen=True)
class FigureEntry:
    """One figure: `responses` names the figure group (grid.figure_groups) whose response
    datasets it draws, `state` whether it reads the Fig 1 state, `analyses` the JSON results it
    reads (each the rule of that name: collapse, penetration, force_distribution, friction), and `params`
    picks its settings from the config."""

    name: str
    responses: str | None = None
    state: bool = False
    analyses: tuple[str, ...] = ()
    params: Callable[[dict], dict] = field(default=_no_params, compare=False)
    optional: bool = False  # drawn only where the config's figures block names it (fig9: friction)

    def wanted(self, config: dict) -> bool:
        """Whether a run with this config draws the figure."""
        return not self.optional or self.responses in (config.get("figures") or {})


REGISTRY = (
    FigureEntry("fig1_model", state=True),
    FigureEntry("fig2_grain_forces"),
    FigureEntry("fig3a_interior_scaling", responses="fig3",
                params=lambda config: {"depths": config["analysis"]["interior_depths"]}),
    FigureEntry("fig3b_edge_collapse", responses="fig3", analyses=("collapse",)),
    FigureEntry("fig4a_profiles", responses="fig4a",
                params=lambda config: {"layers": config["figures"]["fig4"]["layers"]}),
    FigureEntry("fig4b_lattice_direction", responses="fig4b"),
    FigureEntry("fig5_thermodynamic_limit", responses="fig3", analyses=("collapse",)),
    FigureEntry("fig6_boundary_conditions", responses="fig6"),
    FigureEntry("fig7_penetration", analyses=("penetration",)),
    FigureEntry("fig8_force_distribution", responses="fig8", analyses=("force_distribution",)),
    FigureEntry("fig9_friction", responses="fig9", analyses=("friction",), optional=True),
)
FIGURES = {entry.name: entry for entry in REGISTRY}


def wanted(config: dict) -> tuple[FigureEntry, ...]:
    """The figures a run with this config draws, in registry order."""
    return tuple(entry for entry in REGISTRY if entry.wanted(config))
