"""Every figure of the pipeline, one entry each: what it reads, which settings it takes, and
which cases of the grid it draws.

The figure rules are generated from this registry (workflow/rules/figures.smk), the
figure job calls `hexresponse.figures.<name>` with the inputs an entry names, and the
output checker expects one PDF and one PNG per entry. Adding a figure is one entry here,
one function of that name in `figures`, and its caption in workflow/report/<name>.rst.
ANALYSES names the analysis results a figure may read; each is a rule with a json output.
`figure_groups` picks each group's cases from the grid by their parameters (the config's
figures block), and refuses a config that lacks one, naming it.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from .grid import ConfigError, Run

FORMATS = ("pdf", "png")
ANALYSES = ("collapse", "penetration", "force_distribution", "friction", "friction_width")


def _no_params(config: dict) -> dict:
    return {}


@dataclass(frozen=True)
class FigureEntry:
    """One figure: `responses` names the figure group (`figure_groups`) whose response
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
    FigureEntry("fig10_friction_width", responses="fig10", analyses=("friction_width",), optional=True),
)
FIGURES = {entry.name: entry for entry in REGISTRY}


def wanted(config: dict) -> tuple[FigureEntry, ...]:
    """The figures a run with this config draws, in registry order."""
    return tuple(entry for entry in REGISTRY if entry.wanted(config))


# --- which cases each figure draws ------------------------------------------------------
def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def figure_groups(runs: list[Run], figures: dict) -> dict[str, list[str]]:
    """Which cases each group of figures needs, by name; ConfigError if the config lacks them.
    fig3: the p2 = 0 cases of Fig 3 and the collapse; fig4a and fig4b: the pressure cases;
    fig6: both right walls; fig8: the P(f) cases, one per p1/p2. All at P = 2N + 1, without
    friction. fig9 (where configured): the friction cases, one per mu and regime; fig10 (where
    configured): the same at every N of its list."""
    f3, f4 = figures["fig3"], figures["fig4"]
    friction_runs = runs
    runs = [r for r in runs if not r.case.mu]                      # friction is Fig 9's alone
    standard = [r for r in runs if r.case.P == 2 * r.case.N + 1]   # other widths are for the width check
    fig3 = [r.name for r in standard if r.case.p2 == 0 and _close(r.case.p1, f3["p1"]) and _close(r.case.F, f3["F"])
            and r.case.right_wall == f3.get("right_wall", "rigid")]
    if len({r.case.N for r in runs if r.name in fig3}) < 2:
        raise ConfigError(f"figure fig3 and the collapse need p2 = 0 cases with p1 = {f3['p1']}, F = {f3['F']} "
                          f"for at least two N; the config has {len(fig3)} such case(s)")
    pressure = [r for r in standard if r.case.p2 > 0 and _close(r.case.p1, f4["p"]) and _close(r.case.p2, f4["p"])
                and r.case.right_wall == f4.get("right_wall", "rigid")]
    fig4b = [r.name for r in pressure if any(_close(r.case.F / f4["p"], k) for k in f4["F_over_p"])]
    fig4a = [r.name for r in pressure if _close(r.case.F / f4["p"], f4["profile_F_over_p"])]
    if not fig4a:
        raise ConfigError(f"figure fig4a needs cases with p1 = p2 = {f4['p']} and F/p = {f4['profile_F_over_p']}; "
                          "the config has none")
    if not fig4b:
        raise ConfigError(f"figure fig4b needs cases with p1 = p2 = {f4['p']} and F/p in {f4['F_over_p']}; "
                          "the config has none")
    return {"fig3": fig3, "fig4a": fig4a, "fig4b": fig4b, "fig6": _fig6_group(runs, figures["fig6"]),
            "fig8": _fig8_group(standard, figures["fig8"]),
            "fig9": _fig9_group(friction_runs, figures["fig9"]) if "fig9" in figures else [],
            "fig10": _fig10_group(friction_runs, figures["fig10"]) if "fig10" in figures else []}


def _case_named(runs: list[Run], N: int, p1: float, p2: float, F: float, P: int | None = None,
                right_wall: str = "rigid", mu: float = 0.0) -> str | None:
    """The name of the first run with these parameters (P = 2N + 1 unless given), or None."""
    P = 2 * N + 1 if P is None else P
    for r in runs:
        c = r.case
        if (c.N == N and c.P == P and c.right_wall == right_wall and _close(c.p1, p1) and _close(c.p2, p2)
                and _close(c.F, F) and _close(c.mu, mu)):
            return r.name
    return None


def _friction_cases(runs: list[Run], figure: str, why: str, sizes, regimes) -> list[str]:
    """One case per N of `sizes` (P = 2N + 1, rigid wall), regime (p1, p2, F, its mu list) and mu;
    ConfigError naming every missing one."""
    names, missing = [], []
    for N in sizes:
        for p1, p2, F, mus in regimes:
            for mu in mus:
                match = _case_named(runs, N, p1, p2, F, mu=mu)
                if match:
                    names.append(match)
                else:
                    missing.append(f"{{N: {N}, p1: {p1:g}, p2: {p2:g}, F: {F:g}, mu: {mu:g}}}")
    if missing:
        raise ConfigError(f"figure {figure} {why}; the config lacks the case(s) " + ", ".join(missing))
    return names


def _fig9_group(runs: list[Run], f9: dict) -> list[str]:
    """Fig 9: at one N, one case per mu in each regime: p2 = 0 with (p1, F) and its own mu list
    if it has one, and pressure p1 = p2 = p with F/p."""
    p = f9["pressure"]["p"]
    regimes = [(f9["p2_zero"]["p1"], 0.0, f9["p2_zero"]["F"], f9["p2_zero"].get("mu", f9["mu"])),
               (p, p, p * f9["pressure"]["F_over_p"], f9["mu"])]
    return _friction_cases(runs, "fig9", "compares friction coefficients", [f9["N"]], regimes)


def _fig10_group(runs: list[Run], f10: dict) -> list[str]:
    """Fig 10: for every N of its list, one case per mu in each regime: p2 = 0 with (p1, F), and
    pressure p1 = p2 = p with F/p; with a `limit` (N, mu), also the tiny mu and mu = 0 at that
    N in each regime, for the limit mu -> 0+ (`analysis.friction_limit`)."""
    p = f10["pressure"]["p"]
    loads = [(f10["p2_zero"]["p1"], 0.0, f10["p2_zero"]["F"]), (p, p, p * f10["pressure"]["F_over_p"])]
    names = _friction_cases(runs, "fig10", "compares friction across N and depth", f10["N"],
                            [(*load, f10["mu"]) for load in loads])
    if "limit" in f10:
        names += _friction_cases(runs, "fig10", "compares the limit mu -> 0+ with mu = 0", [f10["limit"]["N"]],
                                 [(*load, [0.0, f10["limit"]["mu"]]) for load in loads])
    return list(dict.fromkeys(names))


def _fig8_group(runs: list[Run], f8: dict) -> list[str]:
    """Fig 8: one rigid-wall pressure case per ratio p1/p2, at one N, p2 and F/p2."""
    names = []
    for ratio in f8["p1_over_p2"]:
        p1, p2, F = ratio * f8["p2"], f8["p2"], f8["F_over_p2"] * f8["p2"]
        match = _case_named(runs, f8["N"], p1, p2, F)
        if not match:
            raise ConfigError(f"figure fig8 needs the case {{N: {f8['N']}, p1: {p1:g}, p2: {p2:g}, F: {F:g}}} "
                              f"(p1/p2 = {ratio:g}); the config lacks it")
        names.append(match)
    return names


def _fig6_group(runs: list[Run], f6: dict) -> list[str]:
    """Fig 6: for each p2 = 0 ratio F/p1 and for the pressure case, one case per right wall."""
    wanted = [(f6["p1"], 0.0, f6["p1"] * r) for r in f6["F_over_p1"]]
    p = f6["pressure"]["p"]
    wanted.append((p, p, p * f6["pressure"]["F_over_p"]))
    names, missing = [], []
    for p1, p2, F in wanted:
        for wall in ("rigid", "piston"):
            match = _case_named(runs, f6["N"], p1, p2, F, right_wall=wall)
            if match:
                names.append(match)
            else:
                missing.append(f"{{N: {f6['N']}, p1: {p1:g}, p2: {p2:g}, F: {F:g}, right_wall: {wall}}}")
    if missing:
        raise ConfigError("figure fig6 compares both right walls; the config lacks the case(s) " + ", ".join(missing))
    return names


def width_check_cases(runs: list[Run], width: dict | None) -> list[str]:
    """The P-independence check: [the wide case, the same case at P = 2N + 1], or [] if not configured."""
    if not width:
        return []
    p, N = width["p"], width["N"]
    found = []
    for P in (width["P"], 2 * N + 1):
        match = _case_named(runs, N, p, p, p * width["F_over_p"], P=P)
        if not match:
            raise ConfigError(f"analysis.width_check needs the case {{N: {N}, P: {P}, p1: {p:g}, p2: {p:g}, "
                              f"F: {p * width['F_over_p']:g}}}; the config lacks it")
        found.append(match)
    return found
