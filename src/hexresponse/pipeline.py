"""The config grid: cases, their chains and shared baselines, checked before any job runs."""
from __future__ import annotations

import sys
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .case import Case, CaseError
from .feasibility import InfeasibleCase, check_feasible
from .samplers import SAMPLERS, default_sampler, sampling_problems

SAMPLING_KEYS = ("sampler", "chains", "sweeps", "burn_in", "batches", "seed")
TARGET_KEYS = ("target_abs_err", "target_rel_err", "max_sweeps")  # optional: error-targeted chain lengths
PILOT_BATCHES = 32


class ConfigError(ValueError):
    """A bad config entry; the message names the case and the problem."""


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

    @property
    def name(self) -> str:
        return self.case.name

    def chain_params(self) -> dict:
        """What a pilot or production chain depends on (its length comes from the plan file),
        so a new target replans and resamples but keeps the pilots."""
        return {**self.case.as_dict(), "sampler": self.sampler, "burn_in": self.burn_in, "batches": self.batches,
                "seed": self.seed}

    def params(self) -> dict:
        p = {**self.chain_params(), "chains": self.chains, "sweeps": self.sweeps}
        if self.target_abs_err is not None or self.target_rel_err is not None:
            relative = self.target_rel_err is not None and self.case.p2 == 0
            p.update(target_abs_err=self.target_abs_err, target_rel_err=self.target_rel_err if relative else None,
                     max_sweeps=self.max_sweeps, F_ref=self.F_ref if self.F_ref is not None else self.case.F,
                     shares=2 if self.case.p2 > 0 else 1,
                     collapse_depths=[list(d) for d in self.collapse_depths] if relative else None)
        return p


def _settings(entry: dict, defaults: dict, label: str) -> dict:
    merged = {**defaults, **{k: entry[k] for k in SAMPLING_KEYS + TARGET_KEYS if k in entry}}
    for key in ("chains", "sweeps", "burn_in", "batches", "seed"):
        value = merged.get(key)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{label}: sampling setting {key} must be an integer, got {value!r}")
    problems = sampling_problems(merged["sweeps"], merged["batches"], merged["burn_in"], merged["chains"], min_chains=2)
    if merged["burn_in"] < PILOT_BATCHES:
        problems.append(f"burn_in must be >= {PILOT_BATCHES} (it is the pilot run that plans the chains), got {merged['burn_in']}")
    for key in ("target_abs_err", "target_rel_err"):
        value = merged.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0):
            problems.append(f"{key} must be a positive number or null, got {value!r}")
    if merged.get("target_abs_err") is not None or merged.get("target_rel_err") is not None:
        cap = merged.get("max_sweeps")
        if isinstance(cap, bool) or not isinstance(cap, int) or cap < merged["sweeps"]:
            problems.append(f"an error target needs max_sweeps, an integer >= sweeps ({merged['sweeps']}), got {cap!r}")
    if problems:
        raise ConfigError(f"{label}: " + "; ".join(problems))
    return merged


def runs_from_config(config: dict, feasibility: bool = True) -> list[Run]:
    """Every case of the config with its settings; raises ConfigError naming the first bad one."""
    defaults = dict(config.get("sampling", {}))
    missing = [k for k in SAMPLING_KEYS if k not in defaults]
    if missing:
        raise ConfigError(f"config 'sampling' lacks {', '.join(missing)}")
    preset = config.get("preset")
    if preset is not None:
        presets = config.get("presets") or {}
        if preset not in presets:
            raise ConfigError(f"preset {preset!r} is not defined; the config defines {', '.join(presets) or 'none'}")
        defaults.update(presets[preset])
    analysis = config.get("analysis") or {}
    depths = (tuple(analysis.get("interior_depths", ())), tuple(analysis.get("edge_depths", ())))
    runs, seen = [], set()
    for n, entry in enumerate(config.get("cases") or []):
        label = f"config case #{n + 1} {entry!r}"
        if not isinstance(entry, dict):
            raise ConfigError(f"{label}: a case must be a mapping with N, p1, p2, F")
        absent = [k for k in ("N", "p1", "p2", "F") if k not in entry]
        if absent:
            raise ConfigError(f"{label}: missing key(s) {', '.join(absent)}")
        unknown = set(entry) - {"N", "P", "p1", "p2", "F", "right_wall", *SAMPLING_KEYS, *TARGET_KEYS}
        if unknown:
            raise ConfigError(f"{label}: unknown key(s) {', '.join(sorted(unknown))}")
        try:
            case = Case.build(entry["N"], entry["p1"], entry["p2"], entry["F"], P=entry.get("P"),
                              right_wall=entry.get("right_wall", "rigid"))
        except CaseError as err:
            raise ConfigError(f"config case #{n + 1}: {err}") from None
        s = _settings(entry, defaults, f"config case #{n + 1} ({case.describe()})")
        sampler = default_sampler(case) if s["sampler"] == "auto" else s["sampler"]
        if sampler not in SAMPLERS:
            raise ConfigError(f"config case #{n + 1} ({case.describe()}): unknown sampler {sampler!r}")
        if sampler == "metropolis" and case.right_wall != "rigid":
            raise ConfigError(f"config case #{n + 1} ({case.describe()}): metropolis samples the rigid wall only; use hitandrun")
        if feasibility:
            for target in (case, case.unloaded()) if case.p2 > 0 else (case,):
                try:
                    check_feasible(target.system)
                except InfeasibleCase as err:
                    raise ConfigError(f"config case #{n + 1}: {err}") from None
        if case.name in seen:
            raise ConfigError(f"config case #{n + 1} ({case.describe()}) is listed twice")
        seen.add(case.name)
        runs.append(Run(case, sampler, s["chains"], s["sweeps"], s["burn_in"], s["batches"], s["seed"],
                        s.get("target_abs_err"), s.get("target_rel_err"), s.get("max_sweeps"), None, depths))
    if not runs:
        raise ConfigError("config lists no cases")
    return runs


def baselines(runs: list[Run]) -> dict[str, Run]:
    """The unloaded (F = 0) baseline of every p2 > 0 case, sampled once per packing and
    shared by every F; it takes the longest settings among the cases that share it."""
    out: dict[str, Run] = {}
    for run in runs:
        if run.case.p2 == 0:
            continue
        base = run.case.unloaded()
        candidate = Run(base, run.sampler, run.chains, run.sweeps, run.burn_in, run.batches, run.seed,
                        run.target_abs_err, None, run.max_sweeps, run.case.F)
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
    """Which cases each figure needs, by name; ConfigError if the config lacks them."""
    f3, f4 = figures["fig3"], figures["fig4"]
    fig3 = [r.name for r in runs if r.case.p2 == 0 and _close(r.case.p1, f3["p1"]) and _close(r.case.F, f3["F"])
            and r.case.right_wall == f3.get("right_wall", "rigid")]
    if len({r.case.N for r in runs if r.name in fig3}) < 2:
        raise ConfigError(f"figure fig3 and the collapse need p2 = 0 cases with p1 = {f3['p1']}, F = {f3['F']} "
                          f"for at least two N; the config has {len(fig3)} such case(s)")
    pressure = [r for r in runs if r.case.p2 > 0 and _close(r.case.p1, f4["p"]) and _close(r.case.p2, f4["p"])
                and r.case.right_wall == f4.get("right_wall", "rigid")]
    fig4b = [r.name for r in pressure if any(_close(r.case.F / f4["p"], k) for k in f4["F_over_p"])]
    fig4a = [r.name for r in pressure if _close(r.case.F / f4["p"], f4["profile_F_over_p"])]
    if not fig4a:
        raise ConfigError(f"figure fig4a needs cases with p1 = p2 = {f4['p']} and F/p = {f4['profile_F_over_p']}; "
                          "the config has none")
    if not fig4b:
        raise ConfigError(f"figure fig4b needs cases with p1 = p2 = {f4['p']} and F/p in {f4['F_over_p']}; the config has none")
    return {"fig3": fig3, "fig4a": fig4a, "fig4b": fig4b}


# --- job bodies called by workflow/scripts ---------------------------------------------
class log_to:
    """Send stderr (warnings, progress) of a job to its log file."""

    def __init__(self, path):
        self.path = path

    def __enter__(self):
        Path(self.path).parent.mkdir(parents=True, exist_ok=True)
        self.stream = open(self.path, "w")
        self.saved = sys.stderr
        sys.stderr = self.stream
        return self

    def __exit__(self, *exc):
        sys.stderr = self.saved
        self.stream.close()
        return False


def _case_from_params(p: dict) -> Case:
    return Case(int(p["N"]), int(p["P"]), float(p["p1"]), float(p["p2"]), float(p["F"]), p["right_wall"])


def target_of(params: dict, case: Case):
    """The precision target a job's params describe (inactive without one)."""
    from .analysis import collapse_grains
    from .response import PrecisionTarget
    if params.get("target_abs_err") is None and params.get("target_rel_err") is None:
        return PrecisionTarget()
    relative = None
    if params.get("target_rel_err") is not None:
        interior, edge = params["collapse_depths"]
        relative = collapse_grains(case.packing, interior, edge)
    return PrecisionTarget(params.get("target_abs_err"), params.get("target_rel_err"), relative)


def prepare_job(params: dict, out: str) -> None:
    """The LP and direction set of one packing, shared by all its pilot and production chains."""
    from .samplers.chains import prepare, save_setup
    save_setup(prepare(_case_from_params(params), params["sampler"]), out)


def pilot_job(params: dict, chain: int, setup: str, out: str) -> None:
    """The pilot: burn_in sweeps from the LP centre; it burns the chain in and plans its length."""
    from .io import write_atomic
    from .response import sample_chain
    from .samplers.chains import load_setup
    case = _case_from_params(params)
    ds = sample_chain(case, params["sampler"], int(params["burn_in"]), 0, PILOT_BATCHES, int(params["seed"]),
                      chain, quiet=False, setup=load_setup(case, setup))
    write_atomic(ds, out)


def plan_job(params: dict, pilots: list[str], out: str) -> None:
    """Chain length for every chain of a packing: fixed `sweeps`, or from the error target."""
    import json
    import xarray as xr
    from .io import write_text_atomic
    from .response import plan_sweeps
    case = _case_from_params(params)
    target = target_of(params, case)
    if target.active:
        plan = plan_sweeps(case, [xr.load_dataset(p) for p in pilots], target, float(params["F_ref"]),
                           int(params["shares"]), int(params["sweeps"]), int(params["max_sweeps"]), int(params["batches"]))
        print(f"{case.describe()}: error target {params['target_abs_err']} (relative {params['target_rel_err']}) "
              f"needs {plan['required_sweeps']:.0f} sweeps per chain; running {plan['sweeps']}"
              + (" (CAPPED by max_sweeps)" if plan["cap_hit"] else ""), file=sys.stderr)
    else:
        plan = {"sweeps": int(params["sweeps"]), "required_sweeps": None, "cap_hit": False}
    write_text_atomic(out, json.dumps(plan, indent=2, sort_keys=True))


def sample_job(params: dict, chain: int, setup: str, pilot: str, plan: str, out: str) -> None:
    """The production chain: continues the pilot's last state for the planned sweeps."""
    import json
    import xarray as xr
    from .io import write_atomic
    from .response import sample_chain
    from .samplers.chains import load_setup
    with open(plan) as fh:
        planned = json.load(fh)
    case = _case_from_params(params)
    start = xr.load_dataset(pilot)["state"].values
    ds = sample_chain(case, params["sampler"], int(planned["sweeps"]), 0, int(params["batches"]),
                      int(params["seed"]), chain, quiet=False, start=start, stage=1, setup=load_setup(case, setup),
                      attrs={"pilot_sweeps": int(params["burn_in"]), "cap_hit": int(planned["cap_hit"]),
                             "required_sweeps": float(planned["required_sweeps"] or 0.0)})
    ds.attrs["burn_in"] = int(params["burn_in"])  # the pilot burned this chain in
    write_atomic(ds, out)


def merge_job(params: dict, loaded: list[str], unloaded: list[str], out: str) -> None:
    import xarray as xr
    from .io import write_atomic
    from .response import merge_chains
    case = _case_from_params(params)
    open_all = lambda paths: [xr.load_dataset(p) for p in paths]  # noqa: E731
    ds = merge_chains(case, open_all(loaded), open_all(unloaded) or None, config=params, target=target_of(params, case))
    write_atomic(ds, out)


def state_job(params: dict, out: str) -> None:
    """One sampled state for Fig. 1 (a short chain; its last state)."""
    import xarray as xr
    from .io import provenance, write_atomic
    from .samplers import run_chain
    case = _case_from_params(params)
    result = run_chain(case, params["sampler"], int(params["sweeps"]), int(params["burn_in"]), 32, int(params["seed"]), 0)
    ds = xr.Dataset({"f": ("variable", result.state)}, attrs={**case.as_dict(), **provenance(sampler=params["sampler"])})
    write_atomic(ds, out)


def collapse_job(responses: list[str], interior_depths, edge_depths, out_json: str, out_csv: str) -> None:
    import json
    import pandas as pd
    import xarray as xr
    from .analysis import collapse, collapse_table
    from .io import write_text_atomic
    datasets = [xr.load_dataset(p) for p in responses]
    result = collapse(datasets, interior_depths, edge_depths)
    result["cases"] = [{"N": int(d.attrs["N"]), "converged": int(d.attrs["converged"]),
                        "rhat_max": float(d.attrs["rhat_max"]), "ess_min": float(d.attrs["ess_min"])} for d in datasets]
    write_text_atomic(out_json, json.dumps(result, indent=2, sort_keys=True))
    write_text_atomic(out_csv, pd.DataFrame(collapse_table(result)).to_csv(index=False))


def figure_job(rule: str, inputs, params: dict, stem) -> None:
    import json
    import xarray as xr
    from . import figures
    load = lambda paths: [xr.load_dataset(p) for p in paths]  # noqa: E731
    if rule == "fig1_model":
        figures.fig1_model(xr.load_dataset(inputs[0]), stem)
    elif rule == "fig2_grain_forces":
        figures.fig2_grain_forces(stem)
    elif rule == "fig3a_interior_scaling":
        figures.fig3a_interior_scaling(load(inputs), params["depths"], stem)
    elif rule == "fig3b_edge_collapse":
        with open(inputs.collapse) as fh:
            figures.fig3b_edge_collapse(load(inputs.responses), json.load(fh), stem)
    elif rule == "fig4a_profiles":
        figures.fig4a_profiles(load(inputs), params["layers"], stem)
    elif rule == "fig4b_lattice_direction":
        figures.fig4b_lattice_direction(load(inputs), stem)
    else:
        raise ValueError(f"no figure function for rule {rule!r}")


def convergence_job(responses: list[str], out_csv: str) -> None:
    import pandas as pd
    import xarray as xr
    from .io import write_text_atomic
    rows = []
    for path in responses:
        with xr.open_dataset(path) as d:
            a = d.attrs
            rows.append({"case": _case_from_params({k: a[k] for k in ("N", "P", "p1", "p2", "F", "right_wall")}).name,
                         "converged": bool(int(a["converged"])), "rhat_max": float(a["rhat_max"]),
                         "ess_min": float(a["ess_min"]), "sampler": a["sampler"], "chains": int(a["chains"]),
                         "sweeps": int(a["sweeps"]), "cpu_seconds": float(a["cpu_seconds"]),
                         "max_G_err": float(d.G_err.max()),
                         "target_abs_err": float(a.get("target_abs_err", float("nan"))),
                         "target_rel_err": float(a.get("target_rel_err", float("nan"))),
                         "target_met": int(a.get("target_met", -1)),
                         "target_worst_ratio": float(a.get("target_worst_ratio", float("nan"))),
                         "cap_hit": bool(int(a.get("cap_hit", 0)))})
    table = pd.DataFrame(rows)
    bad = table[~table.converged]
    for _, row in bad.iterrows():
        print(f"WARNING: {row.case} has NOT converged (rhat_max={row.rhat_max:.4f}, ess_min={row.ess_min:.0f})",
              file=sys.stderr)
    for _, row in table[table.target_met == 0].iterrows():
        print(f"WARNING: {row.case} MISSED its error target (worst error {row.target_worst_ratio:.2f} x target"
              + (", sweep cap hit)" if row.cap_hit else ")"), file=sys.stderr)
    write_text_atomic(out_csv, table.to_csv(index=False))


FIGURE_NAMES = ("fig1_model", "fig2_grain_forces", "fig3a_interior_scaling", "fig3b_edge_collapse",
                "fig4a_profiles", "fig4b_lattice_direction")
RESPONSE_VARIABLES = ("G", "G_err", "W", "W_err", "W0", "W0_err", "X", "x", "z")
RESPONSE_ATTRS = ("N", "P", "p1", "p2", "F", "right_wall", "sampler", "sweeps", "chains", "seed",
                  "rhat_max", "ess_min", "hexresponse_version", "git_commit", "package_versions", "config", "seeds")


def check_outputs(config: dict) -> list[str]:
    """Problems with a finished run's outputs (empty list: every output exists and is well-formed)."""
    import json
    import numpy as np
    import pandas as pd
    import xarray as xr
    root = Path(config.get("results_dir", "results"))
    runs = runs_from_config(config, feasibility=False)
    problems = []
    for name in FIGURE_NAMES:
        for ext, magic in (("pdf", b"%PDF"), ("png", b"\x89PNG")):
            path = root / "figures" / f"{name}.{ext}"
            if not path.exists() or path.stat().st_size < 1000 or path.read_bytes()[:4] != magic:
                problems.append(f"{path}: missing, tiny or not a {ext.upper()}")
    for run in runs:
        path = root / "response" / f"{run.name}.nc"
        if not path.exists():
            problems.append(f"{path}: missing")
            continue
        with xr.open_dataset(path) as ds:
            problems += [f"{path}: no variable {v}" for v in RESPONSE_VARIABLES if v not in ds.variables]
            problems += [f"{path}: no attribute {a}" for a in RESPONSE_ATTRS if a not in ds.attrs]
            if ds.G.dims != ("i", "j") or ds.sizes["i"] != run.case.N + 1 or ds.sizes["j"] != run.case.P:
                problems.append(f"{path}: G has the wrong shape")
            rows = np.nansum(ds.G.values, axis=1)
            if not np.allclose(rows, 1.0, atol=1e-8):
                problems.append(f"{path}: sum rule broken, row sums {rows}")
            if not np.all(np.nan_to_num(ds.G_err.values) >= 0):
                problems.append(f"{path}: negative error bars")
    collapse_path = root / "analysis" / "collapse.json"
    try:
        result = json.loads(collapse_path.read_text())
        for key in ("a", "a_err", "chi2_dof"):
            if not np.isfinite(result["interior"][key]):
                problems.append(f"{collapse_path}: interior {key} is not finite")
        if not np.isfinite(result["edge"]["power_law"]["b"]):
            problems.append(f"{collapse_path}: edge b is not finite")
        pd.read_csv(root / "analysis" / "collapse.csv")
    except (OSError, KeyError, ValueError) as err:
        problems.append(f"{collapse_path}: {err}")
    table_path = root / "convergence.csv"
    if not table_path.exists() or len(pd.read_csv(table_path)) != len(runs):
        problems.append(f"{table_path}: missing or not one row per case")
    return problems
