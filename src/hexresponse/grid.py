"""The config grid: cases with their sampling settings and the shared baselines, checked
before any job runs (which cases each figure needs: `figure_registry.figure_groups`).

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
from .cost import (
    PILOTS_APART_SECONDS,
    SIDEWAYS_FLOW_LAYERS,
    CostEstimate,
    TooLargeCase,
    check_budget,
    estimate,
    layer_setting,
)
from .feasibility import InfeasibleCase, check_feasible
from .layout import FORMAT_VERSION, Layout
from .planning import PrecisionTarget, Targets
from .samplers import SamplerError, check_sampler, default_sampler, sampling_problems

SCHEMA = Path(__file__).with_name("config.schema.yaml")
CASE_KEYS = ("N", "P", "p1", "p2", "F", "right_wall", "mu")
CASE_LISTS = ("cases", "extra_cases", "cluster_cases")  # the grid, in this order (`all_cases`)
TARGET_KEYS = ("target_abs_err", "target_rel_err", "target_ess")  # any of them makes chain lengths planned
# The pilots' batch means: 16, so that the plan's half (8 per chain) are batches of 32 sweeps
# at the default burn_in of 512, as long as a few autocorrelation times of the slowest grains.
PILOT_BATCHES = 16


class ConfigError(ValueError):
    """A bad config entry; the message names the case and the problem."""


@lru_cache(maxsize=1)
def _schema() -> dict:
    import yaml
    return yaml.safe_load(SCHEMA.read_text())


@lru_cache(maxsize=1)
def _validator():
    import jsonschema
    return jsonschema.Draft202012Validator(_schema())


def sampling_defaults() -> dict:
    """Every sampling setting's default, from the schema: what a config's `sampling` block and
    the command line start from.

    Returns
    -------
    dict
        Setting name -> default value (None where the setting is off by default).
    """
    return {key: node["default"] for key, node in _schema()["$defs"]["settings"]["properties"].items()}


def validate_config(config: dict) -> None:
    """Check the config against the schema (config.schema.yaml).

    Parameters
    ----------
    config : dict

    Raises
    ------
    ConfigError
        Naming the first bad entry: its case number and key, or the config key.
    """
    errors = sorted(_validator().iter_errors(config), key=lambda e: [str(p) for p in e.absolute_path])
    if not errors:
        return
    error = errors[0]
    path = list(error.absolute_path)
    if len(path) >= 2 and path[0] in CASE_LISTS:
        earlier = CASE_LISTS[:CASE_LISTS.index(path[0])]
        number = path[1] + 1 + sum(len(config.get(key) or []) for key in earlier)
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
    sideways_flow_layers: int = SIDEWAYS_FLOW_LAYERS   # the flow's layer limit (`cost.frictional_flows`)

    def params(self) -> dict:
        """The chain's settings as a plain dict (snakemake reruns a rule whose params change): the
        file format's version is one, so a new version resamples. The flow's layer limit is one
        only where it decides whether the chains flow (`cost.layer_setting`), so that changing it
        reruns those cases alone."""
        return {**self.case.as_dict(), "sampler": self.sampler, "burn_in": self.burn_in, "batches": self.batches,
                "seed": self.seed, "format_version": FORMAT_VERSION, **self.prepare_options()}

    def prepare_options(self) -> dict:
        """What `samplers.prepare` takes from the settings: the flow's layer limit, where it decides."""
        return layer_setting(self.case, self.sideways_flow_layers)

    @classmethod
    def from_params(cls, p: dict) -> ChainSpec:
        # Fig 1's state settings name no batches (its chain keeps only its last state)
        return cls(Case.from_attrs(p), str(p["sampler"]), int(p["burn_in"]), int(p.get("batches", PILOT_BATCHES)),
                   int(p["seed"]), int(p.get("sideways_flow_layers", SIDEWAYS_FLOW_LAYERS)))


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
    sideways_flow_layers: int = SIDEWAYS_FLOW_LAYERS   # the flow's layer limit (`cost.frictional_flows`)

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
        return estimate(self.case, self.sampler, self.chains, self.batches, self.longest_chain,
                        self.max_work if self.targeted else None, self.burn_in + self.sweeps,
                        self.sideways_flow_layers)

    def chain_spec(self) -> ChainSpec:
        return ChainSpec(self.case, self.sampler, self.burn_in, self.batches, self.seed, self.sideways_flow_layers)

    def targets(self) -> Targets:
        """What the run's plans depend on (`planning.Targets`); the relative error target
        applies to the grains the collapse uses."""
        relative = None
        if self.target_rel_err is not None:
            from .analysis import collapse_grains  # with scipy: only where a relative target needs it
            interior, edge = self.collapse_depths
            relative = collapse_grains(self.case.packing, interior, edge)
        # without a target every target field is None, so the plans are fixed-length (`Targets.active`)
        precision = PrecisionTarget(self.target_abs_err, self.target_rel_err, relative)
        return Targets(precision=precision, ess=self.target_ess,
                       F_ref=float(self.F_ref if self.F_ref is not None else self.case.F), shares=self.shares,
                       sweeps=self.sweeps, batches=self.batches,
                       max_sweeps=int(self.max_sweeps if self.max_sweeps is not None else self.sweeps),
                       max_work=self.max_work)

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
                   target_ess=p.get("target_ess"), max_work=p.get("max_work"),
                   sideways_flow_layers=spec.sideways_flow_layers)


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
    """The grid: `cases`, then `extra_cases` and `cluster_cases` (which a second and a third
    config file can add, e.g. `--configfile config/friction.yaml config/friction-cluster.yaml`,
    since snakemake replaces lists when it merges configs). A `cluster_cases` entry for a case of
    the earlier lists replaces that entry's settings (`runs_from_config`)."""
    return [entry for key in CASE_LISTS for entry in (config.get(key) or [])]


def check_run_budget(run: Run, config: dict, label: str) -> CostEstimate:
    """The run's cost estimate; ConfigError naming the case, the estimate and the limit if it
    exceeds limits.memory_mb (default 90% of this machine's memory) or limits.cpu_hours."""
    limits = config.get("limits") or {}
    try:
        return check_budget(run.cost(), limits.get("memory_mb"), limits.get("cpu_hours"), label,
                            "limits.memory_mb", "limits.cpu_hours")
    except TooLargeCase as err:
        raise ConfigError(str(err)) from None


def pilots_apart_seconds(config: dict) -> float:
    """The config's scheduling.pilots_apart_seconds (`cost.pilots_apart`), or its default."""
    return float((config.get("scheduling") or {}).get("pilots_apart_seconds", PILOTS_APART_SECONDS))


def runs_from_config(config: dict, feasibility: bool = True) -> list[Run]:
    """Every case of the config with its settings.

    Each case is first costed (a closed form: an oversized case is refused before anything is
    built), then checked for feasibility (milliseconds, or one cached LP).

    Parameters
    ----------
    config : dict
        The config, as snakemake or `yaml.safe_load` gives it.
    feasibility : bool
        Whether to check that every case's loads can be balanced.

    Returns
    -------
    list of Run
        In the config's order: `cases`, then `extra_cases` and `cluster_cases`; a
        `cluster_cases` entry for a case listed before takes that case's place and settings
        (a cluster's longer caps, or the flow's layer limit).

    Raises
    ------
    ConfigError
        Naming the first bad case (or key) and what is wrong with it.
    """
    validate_config(config)
    cache = Path(Layout(config.get("results_dir", "results")).feasibility_cache())
    defaults = {**sampling_defaults(), **(config.get("sampling") or {})}
    preset = config.get("preset")
    if preset is not None:
        presets = config.get("presets") or {}
        if preset not in presets:
            raise ConfigError(f"preset {preset!r} is not defined; the config defines {', '.join(presets) or 'none'}")
        defaults.update(presets[preset])
    analysis = config["analysis"]
    depths = (tuple(analysis["interior_depths"]), tuple(analysis["edge_depths"]))
    runs, seen = [], {}   # case name -> (its index in runs, whether a cluster_cases entry)
    first_cluster = sum(len(config.get(key) or []) for key in CASE_LISTS[:-1])
    for n, entry in enumerate(all_cases(config)):
        try:
            case = Case.build(entry["N"], entry["p1"], entry["p2"], entry["F"], P=entry.get("P"),
                              right_wall=entry.get("right_wall", "rigid"), mu=entry.get("mu", 0.0))
        except CaseError as err:
            raise ConfigError(f"config case #{n + 1}: {err}") from None
        label = f"config case #{n + 1} ({case.describe()})"
        s = _settings(entry, defaults, label)
        sampler = default_sampler(case) if s["sampler"] == "auto" else s["sampler"]  # the schema's enum
        clustered = n >= first_cluster
        earlier = seen.get(case.name)
        if earlier is not None and (earlier[1] or not clustered):
            raise ConfigError(f"{label} is listed twice")
        try:
            check_sampler(case, sampler, label, s["sideways_flow_layers"])
        except SamplerError as err:
            raise ConfigError(str(err)) from None
        run = Run(case=case, sampler=sampler, chains=s["chains"], sweeps=s["sweeps"], burn_in=s["burn_in"],
                  batches=s["batches"], seed=s["seed"], target_abs_err=s.get("target_abs_err"),
                  target_rel_err=s.get("target_rel_err"), max_sweeps=s.get("max_sweeps"), collapse_depths=depths,
                  target_ess=s.get("target_ess"), max_work=s.get("max_work"),
                  sideways_flow_layers=s["sideways_flow_layers"])
        check_run_budget(run, config, label)
        if feasibility:
            for target in (case, case.unloaded()) if case.p2 > 0 else (case,):
                try:
                    check_feasible(target.system, cache)
                except InfeasibleCase as err:
                    raise ConfigError(f"config case #{n + 1}: {err}") from None
        if earlier is not None:   # a cluster_cases entry replaces an earlier list's settings for its case
            runs[earlier[0]] = run
            seen[case.name] = (earlier[0], True)
        else:
            seen[case.name] = (len(runs), clustered)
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
