# The grid, the result layout and the helpers every rule file uses.
# A bad config stops here, before any job, with one message naming the case.
import json
import re
import sys
from pathlib import Path

from hexresponse.case import one_line_warnings
from hexresponse.cost import hours_text, pilots_apart, setup_job_seconds
from hexresponse.figure_registry import FORMATS, figure_groups, wanted, width_check_cases
from hexresponse.grid import ConfigError, all_chain_runs, pilots_apart_seconds, runs_from_config
from hexresponse.layout import Layout
from hexresponse.planning import ExtensionPlan
from hexresponse.samplers import shares_directions

one_line_warnings()
try:
    RUNS = {r.name: r for r in runs_from_config(config)}
    CHAIN_RUNS = all_chain_runs(list(RUNS.values()))
    GROUPS = figure_groups(list(RUNS.values()), config["figures"])
    GROUPS["width"] = width_check_cases(list(RUNS.values()), config["analysis"].get("width_check"))
except ConfigError as err:
    sys.exit(f"config error: {err}")

LAYOUT = Layout(config.get("results_dir", "results"))


wildcard_constraints:
    case="[A-Za-z0-9_.-]+",
    packing="[A-Za-z0-9_.-]+",
    chain=r"\d+",


def chain_files(packing):
    return expand(rules.sample_chain.output[0], packing=packing, chain=range(CHAIN_RUNS[packing].chains))


def extension_plan(packing):
    return checkpoints.plan_extension.get(packing=packing).output.plan


def production_summary(packing):
    return expand(rules.plan_extension.output.summary, packing=packing)[0]


def extension_files(packing):
    """The extension chains of a packing: none unless its second planning round (a checkpoint,
    so this is known only once the production chains are done) planned extra sweeps."""
    if not ExtensionPlan.read(extension_plan(packing)).sweeps:
        return []
    return expand(rules.extend_chain.output[0], packing=packing, chain=range(CHAIN_RUNS[packing].chains))


def shared_setup(packing):
    """The setup whose direction set a packing reuses: its baseline's, for a loaded packing
    whose sampler shares it (`samplers.shares_directions`); none otherwise."""
    case = CHAIN_RUNS[packing].case
    base = case.unloaded().name
    if case.F == 0 or base not in CHAIN_RUNS or not shares_directions(case, CHAIN_RUNS[packing].sampler):
        return []
    return [LAYOUT.setup(base)]


def baseline(case):
    """The packing of the unloaded chains a case's G subtracts (None where p2 = 0: W0 is exactly 0)."""
    run = RUNS[case]
    return run.case.unloaded().name if run.case.p2 > 0 else None


def code_of(*modules):
    """A digest of hexresponse modules' source: a param of the cheap analysis and figure rules,
    so that changing the code that draws or fits reruns them (sampling rules do not take it)."""
    import hashlib
    import importlib

    digest = hashlib.sha256()
    for name in modules:
        digest.update(Path(importlib.import_module(f"hexresponse.{name}").__file__).read_bytes())
    return digest.hexdigest()[:16]


def group_responses(group):
    return expand(rules.merge_response.output[0], case=GROUPS[group])


def figure_files():
    return [LAYOUT.figure(entry.name, ext) for entry in wanted(config) for ext in FORMATS]


# Resources from each packing's cost estimate (hexresponse.cost), so that a SLURM job asks
# for what it needs: memory in MB, runtime in minutes (twice the estimate, at least 10).
COSTS = {name: run.cost() for name, run in CHAIN_RUNS.items()}
# the grid's budget, before anything runs: every packing's setup and chains at their caps
print(f"grid: {len(CHAIN_RUNS)} packings, {sum(r.chains for r in CHAIN_RUNS.values())} chains; budget at most "
      f"{hours_text(sum(c.cpu_hours for c in COSTS.values()))} CPU-hours, largest job "
      f"{max(c.peak_mb for c in COSTS.values()):,.0f} MB (hexresponse.cost)", file=sys.stderr)


# Packings whose pilots are jobs of their own (`cost.pilots_apart`); the others run theirs in the
# setup's job. Each rule takes its packings by a wildcard constraint, so one rule makes a setup.
PILOTS_APART_LIMIT = pilots_apart_seconds(config)
PILOTS_APART = {name for name, run in CHAIN_RUNS.items()
                if pilots_apart(COSTS[name], run.burn_in, PILOTS_APART_LIMIT)}


def packings_matching(apart):
    """A wildcard constraint: the packings whose pilots are (apart=True) or are not jobs of their own."""
    names = [re.escape(name) for name in CHAIN_RUNS if (name in PILOTS_APART) == apart]
    return "|".join(names) if names else "(?!)"


def pilot_inputs(packing):
    """A production chain's pilot inputs: the setup job's folder, or every chain's own pilot file."""
    if packing not in PILOTS_APART:
        return [LAYOUT.pilots(packing)]
    return [LAYOUT.pilot(packing, chain) for chain in range(CHAIN_RUNS[packing].chains)]


def _minutes(seconds):
    return max(10, int(2 * seconds / 60) + 1)


def _setup_job_seconds(packing):
    return setup_job_seconds(COSTS[packing], CHAIN_RUNS[packing].burn_in, PILOTS_APART_LIMIT)


def _chain_seconds(packing, sweeps):
    return sweeps * COSTS[packing].sweep_seconds


def prepare_resources():
    """The setup, and every chain's pilot in the same process unless they are jobs of their own."""
    return dict(mem_mb=lambda w: int(max(COSTS[w.packing].setup_mb, COSTS[w.packing].chain_mb)) + 1,
                runtime=lambda w: _minutes(_setup_job_seconds(w.packing)))


def chain_resources(seconds):
    """A chain of `seconds(packing)` CPU seconds (its setup is loaded, not rebuilt)."""
    return dict(mem_mb=lambda w: int(COSTS[w.packing].chain_mb) + 1,
                runtime=lambda w: _minutes(seconds(w.packing)))


def longest_chain_seconds(packing):
    """A production chain and its extension at the longest their caps allow (max_sweeps and max_work)."""
    return COSTS[packing].chain_seconds


# Longest first: on a few cores the grid ends when its largest packing does, and that packing's
# setup, pilots and chains follow one another; so each job's priority is the estimated seconds
# from its start to the end of its packing's first round (its own, then the pilot's and the
# chain's that wait for it), and the scheduler starts the largest packings' jobs before the
# small ones fill the cores.
def pilot_seconds(packing):
    return _chain_seconds(packing, CHAIN_RUNS[packing].burn_in) if packing in PILOTS_APART else 0.0


def setup_priority():
    return lambda w: (_setup_job_seconds(w.packing) + pilot_seconds(w.packing)
                      + _chain_seconds(w.packing, CHAIN_RUNS[w.packing].sweeps))


def pilot_priority():
    return lambda w: pilot_seconds(w.packing) + _chain_seconds(w.packing, CHAIN_RUNS[w.packing].sweeps)


def chain_priority():
    return lambda w: _chain_seconds(w.packing, CHAIN_RUNS[w.packing].sweeps)


def merge_resources():
    return dict(mem_mb=lambda w: int(COSTS[w.case].merge_mb) + 1)

