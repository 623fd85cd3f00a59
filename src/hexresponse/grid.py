"""The config grid: cases with their sampling settings, the shared baselines and which
cases each figure needs, checked before any job runs.

A config is validated once, here, against `config.schema.yaml` (types, ranges, known
keys); what a schema cannot express follows (odd P and finite loads through
`Case.build`, cross-field sampling checks, feasibility of the loads). Every problem is one
`ConfigError` naming the case.

Jobs get typed objects: `ChainSpec` (what one chain depends on) and `Run` (a case with
everything its plan and merge depend on). The workflow passes them to jobs as the plain
dicts of `.params()`, so that snakemake sees a changed setting and reruns exactly what
it affects; `.from_params()` turns them back.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from .case import Case, CaseError
from .cost import CostEstimate, TooLargeCase, check_budget, estimate
from .feasibility import InfeasibleCase, check_feasible
from .layout import FORMAT_VERSION, Layout
from .samplers import default_sampler, metropolis_refusal, sampling_problems

SCHEMA = Path(__file__).with_name("config.schema.yaml")
CASE_KEYS = ("N", "P", "p1", "p2", "F", "right_wall", "mu")
TARGET_KEYS = ("target_abs_err", "target_rel_err", "target_ess")  # any of them makes chain lengths planned
# The pilots' batch means: 16, so that the plan's half (8 per chain) are batches of 32 sweeps
# at the default burn_in of 512, as long as a few autocorrelation times of the slowest grains.
PILOT_BATCHES = 16


class ConfigError(ValueError):
    """A bad config entry; the message names the case and the problem."""


@lru_cache(maxsize=1)
def _validator():
    import jsonschema
    import yaml
    return jsonschema.Draft202012Validator(yaml.safe_load(SCHEMA.read_text()))


def validate_config(config: dict) -> None:
    """Check the config against the schema; ConfigError naming the first bad entry."""
    errors = sorted(_validator().iter_errors(config), key=lambda e: [str(p) for p in e.absolute_path])
    if not errors:
        return
    error = errors[0]
    path = list(error.absolute_path)
    if len(path) >= 2 and path[0] in ("cases", "extra_cases"):
        number = path[1] + 1 + (len(config["cases"]) if path[0] == "extra_cases" else 0)
        where = f"config case #{number} {config[path[0]][path[1]]!r}"
        if len(path) > 2:
            where += f", key {'.'.join(map(str, path[2:]))}"
    else:
        where = f"config key {'.'.join(map(str, path))}" if path else "config"
    raise ConfigError(f"{where}: {error.message}")


@dataclass(frozen=True)
class ChainSpec:
    """What one pilot or production chain depends on (its length comes from the plan file),
    so a new error target replans and resamples but keeps the pilots."""

    case: Case
    sampler: str
    burn_in: int
    batches: int
    seed: int

    def params(self) -> dict:
        """The chain's settings as a plain dict (snakemake reruns a rule whose params change): the
        file format's version is one, so a new version resamples."""
        return {**self.case.as_dict(), "sampler": self.sampler, "burn_in": self.burn_in, "batches": self.batches,
                "seed": self.seed, "format_version": FORMAT_VERSION}

    @classmethod
    def from_params(cls, p: dict) -> ChainSpec:
        # Fig 1's state settings name no batches (its chain keeps only its last state)
        return cls(Case.from_attrs(p), str(p["sampler"]), int(p["burn_in"]), int(p.get("batches", PILOT_BATCHES)),
                   int(p["seed"]))


@dataclass(frozen=True)
class Run:
    """One case of the grid with its sampling settings."""

    case: Case
    sampler: str
    chains: int
    sweeps: int
    burn_in: int
    batches: int
    seed: int
    target_abs_err: float | None = None
    target_rel_err: float | None = None   # on the collapse grains of p2 = 0 cases
    max_sweeps: int | None = None
    F_ref: float | None = None            # G's F for the error budget (a baseline: the smallest sharing F)
    collapse_depths: tuple = ((), ())      # (interior, edge) depths, for the relative target
    target_ess: float | None = None        # bulk ESS wanted on every grain, planned with the error target
    max_work: float | None = None          # cap on sweeps x work per sweep, per chain

    @property
    def name(self) -> str:
        return self.case.name

    @property
    def targeted(self) -> bool:
        return any(getattr(self, k) is not None for k in TARGET_KEYS)

    @property
    def shares(self) -> int:
        """How many independent means share G's error budget: W and W0 under pressure."""
        return 2 if self.case.p2 > 0 else 1

    @property
    def longest_chain(self) -> int:
        """The most sweeps a chain of this run may take: the pilot plus the planned cap."""
        return self.burn_in + (int(self.max_sweeps) if self.targeted and self.max_sweeps else self.sweeps)

    def cost(self) -> CostEstimate:
        return estimate(self.case, self.sampler, self.chains, self.batches, self.longest_chain)

    def chain_spec(self) -> ChainSpec:
        return ChainSpec(self.case, self.sampler, self.burn_in, self.batches, self.seed)

    def params(self) -> dict:
        p = {**self.chain_spec().params(), "chains": self.chains, "sweeps": self.sweeps}
        if self.targeted:
            relative = self.target_rel_err is not None and self.case.p2 == 0
            p.update(target_abs_err=self.target_abs_err, target_rel_err=self.target_rel_err if relative else None,
                     max_sweeps=self.max_sweeps, F_ref=self.F_ref if self.F_ref is not None else self.case.F,
                     shares=self.shares, target_ess=self.target_ess, max_work=self.max_work,
                     collapse_depths=[list(d) for d in self.collapse_depths] if relative else None)
        return p

    @classmethod
    def from_params(cls, p: dict) -> Run:
        spec = ChainSpec.from_params(p)
        depths = tuple(tuple(d) for d in p["collapse_depths"]) if p.get("collapse_depths") else ((), ())
        return cls(case=spec.case, sampler=spec.sampler, chains=int(p["chains"]), sweeps=int(p["sweeps"]),
                   burn_in=spec.burn_in, batches=spec.batches, seed=spec.seed,
                   target_abs_err=p.get("target_abs_err"), target_rel_err=p.get("target_rel_err"),
                   max_sweeps=p.get("max_sweeps"), F_ref=p.get("F_ref"), collapse_depths=depths,
                   target_ess=p.get("target_ess"), max_work=p.get("max_work"))


def _settings(entry: dict, defaults: dict, label: str) -> dict:
    """A case's sampling settings, and the cross-field checks the schema cannot make."""
    merged = {**defaults, **{k: v for k, v in entry.items() if k not in CASE_KEYS}}
    problems = sampling_problems(merged["sweeps"], merged["batches"], merged["burn_in"], merged["chains"], min_chains=2)
    if any(merged.get(k) is not None for k in TARGET_KEYS):
        cap = merged.get("max_sweeps")
        if cap is None or cap < merged["sweeps"]:
            problems.append(f"an error target needs max_sweeps, an integer >= sweeps ({merged['sweeps']}), got {cap!r}")
    if problems:
        raise ConfigError(f"{label}: " + "; ".join(problems))
    return merged


def all_cases(config: dict) -> list[dict]:
    """The grid: `cases`, then `extra_cases` (which a second config file can add, e.g.
    `--configfile config/friction.yaml`, since snakemake replaces lists when it merges configs)."""
    return list(config["cases"]) + list(config.get("extra_cases") or [])


def check_run_budget(run: Run, config: dict, label: str) -> CostEstimate:
    """The run's cost estimate; ConfigError naming the case, the estimate and the limit if it
    exceeds limits.memory_mb (default 90% of this machine's memory) or limits.cpu_hours."""
    limits = config.get("limits") or {}
    try:
        return check_budget(run.cost(), limits.get("memory_mb"), limits.get("cpu_hours"), label,
                            "limits.memory_mb", "limits.cpu_hours")
    except TooLargeCase as err:
        raise ConfigError(str(err)) from None


def runs_from_config(config: dict, feasibility: bool = True) -> list[Run]:
    """Every case of the config with its settings; raises ConfigError naming the first bad one.
    Each case is first costed (a closed form: an oversized case is refused before anything is
    built), then checked for feasibility (milliseconds, or one cached LP)."""
    validate_config(config)
    cache = Path(Layout(config.get("results_dir", "results")).feasibility_cache())
    defaults = dict(config["sampling"])
    preset = config.get("preset")
    if preset is not None:
        presets = config.get("presets") or {}
        if preset not in presets:
            raise ConfigError(f"preset {preset!r} is not defined; the config defines {', '.join(presets) or 'none'}")
        defaults.update(presets[preset])
    analysis = config["analysis"]
    depths = (tuple(analysis["interior_depths"]), tuple(analysis["edge_depths"]))
    runs, seen = [], set()
    for n, entry in enumerate(all_cases(config)):
        try:
            case = Case.build(entry["N"], entry["p1"], entry["p2"], entry["F"], P=entry.get("P"),
                              right_wall=entry.get("right_wall", "rigid"), mu=entry.get("mu", 0.0))
        except CaseError as err:
            raise ConfigError(f"config case #{n + 1}: {err}") from None
        label = f"config case #{n + 1} ({case.describe()})"
        s = _settings(entry, defaults, label)
        sampler = default_sampler(case) if s["sampler"] == "auto" else s["sampler"]  # the schema's enum
        if sampler == "metropolis" and (problem := metropolis_refusal(case)):
            raise ConfigError(f"{label}: {problem}")
        if case.name in seen:
            raise ConfigError(f"{label} is listed twice")
        seen.add(case.name)
        run = Run(case=case, sampler=sampler, chains=s["chains"], sweeps=s["sweeps"], burn_in=s["burn_in"],
                  batches=s["batches"], seed=s["seed"], target_abs_err=s.get("target_abs_err"),
                  target_rel_err=s.get("target_rel_err"), max_sweeps=s.get("max_sweeps"), collapse_depths=depths,
                  target_ess=s.get("target_ess"), max_work=s.get("max_work"))
        check_run_budget(run, config, label)
        if feasibility:
            for target in (case, case.unloaded()) if case.p2 > 0 else (case,):
                try:
                    check_feasible(target.system, cache)
                except InfeasibleCase as err:
                    raise ConfigError(f"config case #{n + 1}: {err}") from None
        runs.append(run)
    return runs


def baselines(runs: list[Run]) -> dict[str, Run]:
    """The unloaded (F = 0) baseline of every p2 > 0 case, sampled once per packing and
    shared by every F; it takes the longest settings among the cases that share it."""
    out: dict[str, Run] = {}
    for run in runs:
        if run.case.p2 == 0:
            continue
        base = run.case.unloaded()
        candidate = replace(run, case=base, target_rel_err=None, F_ref=run.case.F, collapse_depths=((), ()))
        old = out.get(base.name)
        if old is None or (candidate.sweeps, candidate.chains) > (old.sweeps, old.chains):
            out[base.name] = candidate
    # the smallest F sharing a baseline needs the smallest baseline error
    smallest_F = {}
    for run in runs:
        if run.case.p2 > 0:
            name = run.case.unloaded().name
            smallest_F[name] = min(smallest_F.get(name, np.inf), run.case.F)
    return {name: replace(run, F_ref=smallest_F[name]) for name, run in out.items()}


def all_chain_runs(runs: list[Run]) -> dict[str, Run]:
    """Every sampled packing by name: the loaded cases and their shared baselines."""
    return {**{r.name: r for r in runs}, **baselines(runs)}


# --- figure groups ---------------------------------------------------------------------
def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, abs(a), abs(b))


def figure_groups(runs: list[Run], figures: dict) -> dict[str, list[str]]:
    """Which cases each group of figures needs, by name; ConfigError if the config lacks them.
    fig3: the p2 = 0 cases of Fig 3 and the collapse; fig4a and fig4b: the pressure cases;
    fig6: both right walls; fig8: the P(f) cases, one per p1/p2. All at P = 2N + 1, without
    friction. fig9 (where configured): the friction cases, one per mu and regime."""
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
            "fig9": _fig9_group(friction_runs, figures["fig9"]) if "fig9" in figures else []}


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


def _fig9_group(runs: list[Run], f9: dict) -> list[str]:
    """Fig 9: at one N (P = 2N + 1, rigid wall), one case per mu in each regime: p2 = 0 with
    (p1, F) and its own mu list if it has one, and pressure p1 = p2 = p with F/p."""
    N, p = f9["N"], f9["pressure"]["p"]
    regimes = [(f9["p2_zero"]["p1"], 0.0, f9["p2_zero"]["F"], f9["p2_zero"].get("mu", f9["mu"])),
               (p, p, p * f9["pressure"]["F_over_p"], f9["mu"])]
    names, missing = [], []
    for p1, p2, F, mus in regimes:
        for mu in mus:
            match = _case_named(runs, N, p1, p2, F, mu=mu)
            if match:
                names.append(match)
            else:
                missing.append(f"{{N: {N}, p1: {p1:g}, p2: {p2:g}, F: {F:g}, mu: {mu:g}}}")
    if missing:
        raise ConfigError("figure fig9 compares friction coefficients; the config lacks the case(s) "
                          + ", ".join(missing))
    return names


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
