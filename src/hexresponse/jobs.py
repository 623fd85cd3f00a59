"""The bodies of the workflow's jobs; each script under workflow/scripts calls one of them.

Stages, per packing: `prepare_job` (the hull and the direction set, once) -> `pilots_job`
(burn_in sweeps from a dispersed start, per chain; in the same job as the setup, since a
job's start-up is most of a short pilot's time), or `pilot_job` per chain where the pilots
are long (`cost.pilots_apart`) -> `sample_job` (the production chain: its
length from the error and ESS targets, `planning.plan_first_round`, then its pilot continued) ->
`extension_plan_job` (the second planning round, and the production chains' summary) ->
`extension_job` (per chain, where that round planned extra sweeps). Then, per case, `merge_job`
(the response dataset, and the only place a case's convergence is judged and warned about),
and over the grid `collapse_job`, `penetration_job`, `force_distribution_job`, `friction_job`,
`friction_width_job`, `findings_job`, `convergence_job` and `figure_job`. Every output is written atomically.
"""
from __future__ import annotations

import json
import logging
import sys
from contextlib import contextmanager
from pathlib import Path

import pandas as pd
import xarray as xr

from .case import Case, SeedStage, one_line_warnings
from .chain_files import chain_summary, join_extension, sample_chain, summary_dataset
from .figure_registry import FIGURES
from .grid import PILOT_BATCHES, ChainSpec, Run
from .io import (
    DamagedFile,
    atomic_directory,
    git_commit,
    provenance,
    read_dataset,
    read_json,
    write_atomic,
    write_text_atomic,
)
from .layout import Layout
from .merge import merge_chains
from .planning import ExtensionPlan, plan_extension, plan_first_round
from .samplers import dispersed_start, load_setup, prepare, run_chain, save_setup

# The grid's jobs import `analysis`, `claims` and `figures` where they run: every chain job loads
# this module, and those (with scipy.optimize and matplotlib) would add seconds to each of them.

log = logging.getLogger(__name__)


@contextmanager
def log_to(path):
    """Send a job's logging, warnings and stderr to its log file. A damaged input ends the job
    with one line, in the log and on stderr, naming the file and what to do."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as stream:
        handler = logging.StreamHandler(stream)
        handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
        root = logging.getLogger()
        level, saved = root.level, sys.stderr
        root.addHandler(handler)
        root.setLevel(logging.INFO)
        one_line_warnings()
        logging.captureWarnings(True)
        sys.stderr = stream
        damaged = None
        try:
            yield
        except DamagedFile as err:
            stream.write(f"error: {err}\n")
            damaged = err
        finally:
            sys.stderr = saved
            logging.captureWarnings(False)
            root.removeHandler(handler)
            root.setLevel(level)
    if damaged is not None:
        raise SystemExit(f"error: {damaged}")


def _history(job: str) -> str:
    return f"snakemake job {job} (hexresponse.jobs.{job})"


def prepare_job(spec: ChainSpec, out: str, baseline_setup: str | None = None) -> None:
    """The hull and direction set of one packing, shared by all its pilot and production chains;
    the direction set comes from its baseline's setup where that has the same one."""
    shared = load_setup(spec.case.unloaded(), baseline_setup) if baseline_setup else None
    setup = prepare(spec.case, spec.sampler, spec.prepare_options(), shared=shared)
    if shared is not None:
        log.info("%s: direction set %s", spec.case.describe(),
                 "taken from the baseline's setup" if setup.directions is shared.directions
                 else "built (the baseline's does not fit: other forces can be positive)")
    save_setup(setup, out)


def _pilot(spec: ChainSpec, chain: int, stored) -> xr.Dataset:
    """Chain `chain`'s pilot: burn_in sweeps from its dispersed start (`samplers.dispersed_start`);
    it burns the chain in and, with the other pilots, plans its length. It depends on its own
    index only, so it is the same whichever job runs it."""
    return sample_chain(spec.case, spec.sampler, spec.burn_in, 0, PILOT_BATCHES, spec.seed, chain, quiet=False,
                        setup=stored, start=dispersed_start(spec.case, stored.hull, spec.seed, chain))


def pilots_job(spec: ChainSpec, chains: int, setup: str, out: str) -> None:
    """The pilots of every chain (`_pilot`), into the folder `out`."""
    stored = load_setup(spec.case, setup)
    with atomic_directory(out) as folder:
        for chain in range(chains):
            write_atomic(_pilot(spec, chain, stored), Layout.pilot_in(str(folder), chain))


def pilot_job(spec: ChainSpec, chain: int, setup: str, out: str) -> None:
    """One chain's pilot (`_pilot`), into the file `out`: a job of its own for a packing whose
    pilots are long, so that they run side by side (on a cluster, as separate jobs)."""
    write_atomic(_pilot(spec, chain, load_setup(spec.case, setup)), out)


def sample_job(run: Run, chain: int, setup: str, pilots: list[str], out: str) -> None:
    """The production chain: plans its packing's first round from the pilots (`pilots`: the
    folder of `pilots_job`, or every chain's file of `pilot_job`, `Layout.pilot_files`), then
    continues its own pilot's last state for the planned sweeps."""
    pilot_sets = [read_dataset(path) for path in Layout.pilot_files(pilots, run.chains)]
    plan = plan_first_round(run.case, pilot_sets, run.targets())
    log.info("%s: %s", run.case.describe(), plan.describe())
    spec = run.chain_spec()
    ds = sample_chain(spec.case, spec.sampler, plan.sweeps, 0, plan.batches,
                      spec.seed, chain, quiet=False, start=pilot_sets[chain]["state"].values,
                      stage=SeedStage.CONTINUATION,
                      setup=load_setup(spec.case, setup),
                      attrs={"pilot_sweeps": spec.burn_in, "cap_hit": int(plan.cap_hit),
                             "required_sweeps": float(plan.required_sweeps or 0.0)})
    ds.attrs["burn_in"] = spec.burn_in  # the pilot burned this chain in
    write_atomic(ds, out)


def extension_plan_job(run: Run, chains: list[str], out: str, summary_out: str) -> None:
    """Second planning round: extra sweeps per chain where the production chains missed the
    error target, R-hat or ESS (0 where they met them, or without a target). Also writes the
    production chains' summary, which the merges of the packing's cases reuse."""
    production = [read_dataset(p) for p in chains]
    summary = chain_summary(production, run.case)
    write_atomic(summary_dataset(summary, production, _history("extension_plan_job")), summary_out)
    plan = plan_extension(run.case, production, run.targets(), summary=summary)
    log.info("%s: %s", run.case.describe(), plan.describe())
    plan.write(out)


def extension_job(spec: ChainSpec, chain: int, setup: str, production: str, plan: str, out: str) -> None:
    """The extension of one production chain: continues its last state with the same batch
    size for the planned extra sweeps (an empty chain file when none are planned)."""
    planned = ExtensionPlan.read(plan)
    extra = planned.sweeps
    done = read_dataset(production)
    # the second round's estimate of the sweeps per chain the targets need, reported at the merge
    required = float(planned.required_sweeps if planned.required_sweeps is not None
                     else done.attrs["required_sweeps"])
    if extra == 0:  # netCDF cannot store a dimension of length 0: an empty extension has no batches at all
        empty = xr.Dataset({"state": done["state"]},
                           attrs={**done.attrs, "sweeps": 0, "cpu_seconds": 0.0, "stage": int(SeedStage.EXTENSION),
                                  "required_sweeps": required})
        write_atomic(empty, out)
        return
    batch_size = int(done.attrs["batch_size"])
    ds = sample_chain(spec.case, spec.sampler, extra, 0, extra // batch_size, spec.seed, chain, quiet=False,
                      start=done["state"].values, stage=SeedStage.EXTENSION, setup=load_setup(spec.case, setup),
                      attrs={"cap_hit": int(planned.cap_hit), "required_sweeps": required})
    write_atomic(ds, out)


def _chains(production: list[str], extensions: list[str], extension_plan: str | None = None) -> list[xr.Dataset]:
    """Each production chain joined with its extension and its packing's second planning round."""
    extensions = list(extensions) or [None] * len(production)
    second = ExtensionPlan.read(extension_plan) if extension_plan else None
    required, cap_hit = (second.required_sweeps, second.cap_hit) if second else (None, False)
    return [join_extension(read_dataset(p), read_dataset(e) if e else None, required, cap_hit)
            for p, e in zip(production, extensions)]


def merge_job(run: Run, loaded: list[str], unloaded: list[str], out: str, loaded_extensions=(),
              unloaded_extensions=(), loaded_plan: str | None = None, unloaded_plan: str | None = None,
              loaded_summary: str | None = None, unloaded_summary: str | None = None) -> None:
    """The response dataset of one case from its chains (and its baseline's), each joined
    with its extension; the plans are the packings' second planning rounds, the summaries
    their production chains' (reused where no extension ran)."""
    summaries = tuple(read_dataset(p) if p else None for p in (loaded_summary, unloaded_summary))
    ds = merge_chains(run.case, _chains(loaded, loaded_extensions, loaded_plan),
                      _chains(unloaded, unloaded_extensions, unloaded_plan) or None,
                      config=run.params(), target=run.targets().precision, history=_history("merge_job"),
                      summaries=summaries)
    write_atomic(ds, out)


def state_job(spec: ChainSpec, sweeps: int, out: str) -> None:
    """One sampled state for Fig. 1 (a short chain; its last state)."""
    result = run_chain(spec.case, spec.sampler, sweeps, spec.burn_in, PILOT_BATCHES, spec.seed, 0)
    ds = xr.Dataset({"f": ("variable", result.state)},
                    attrs={**spec.case.as_dict(), **provenance(_history("state_job"), sampler=spec.sampler)})
    write_atomic(ds, out)


def collapse_job(responses: list[str], interior_depths, edge_depths, out_json: str, out_csv: str) -> None:
    """The scaling-collapse fits of the p2 = 0 cases."""
    from .analysis import collapse, collapse_table
    datasets = [read_dataset(p) for p in responses]
    result = collapse(datasets, interior_depths, edge_depths)
    result["cases"] = [{"N": int(d.attrs["N"]), "converged": int(d.attrs["converged"]),
                        "rhat_max": float(d.attrs["rhat_max"]), "ess_bulk_min": float(d.attrs["ess_bulk_min"])}
                       for d in datasets]
    _write_analysis(result, collapse_table(result), out_json, out_csv)


def _write_analysis(result: dict, rows: list[dict], out_json: str, out_csv: str) -> None:
    """An analysis result as JSON and its flat rows as the CSV twin, both atomically."""
    write_text_atomic(out_json, json.dumps(result, indent=2, sort_keys=True))
    write_text_atomic(out_csv, pd.DataFrame(rows).to_csv(index=False))


def penetration_job(responses: list[str], out_json: str, out_csv: str) -> None:
    """Decay fits and widths of the lattice-direction peaks of the pressure cases."""
    from .analysis import penetration, penetration_table
    result = penetration([read_dataset(p) for p in responses])
    _write_analysis(result, penetration_table(result), out_json, out_csv)


def friction_job(responses: list[str], out_json: str, out_csv: str) -> None:
    """Edge, contrast and peak width at z = 1/2 of the friction cases, against mu."""
    from .analysis import friction, friction_table
    result = friction([read_dataset(p) for p in responses])
    _write_analysis(result, friction_table(result), out_json, out_csv)


def friction_width_job(responses: list[str], out_json: str, out_csv: str) -> None:
    """Each friction case's width against depth, its exponent and the collapse with N."""
    from .analysis import friction_width, friction_width_table
    result = friction_width([read_dataset(p) for p in responses])
    _write_analysis(result, friction_width_table(result), out_json, out_csv)


def force_distribution_job(responses: list[str], out_json: str, out_csv: str) -> None:
    """Tail fits of the contact-force distribution P(f) per case and contact class."""
    from .analysis import force_distribution, force_distribution_table
    result = force_distribution([read_dataset(p) for p in responses])
    _write_analysis(result, force_distribution_table(result), out_json, out_csv)


def findings_job(fig3: list[str], fig4: list[str], fig6: list[str], width: list[str], collapse: str,
                 penetration_json: str, force_json: str, profile_F_over_p: float, results_dir: str, out_md: str,
                 out_json: str, friction_width_json: str | None = None) -> None:
    """The findings page: every claim of the paper with its number and verdict."""
    from .claims import __doc__ as CLAIMS_DOC
    from .claims import findings, findings_markdown

    def load(paths):
        return [read_dataset(p) for p in paths]

    rows = findings(load(fig3), load(fig4), load(fig6), read_json(collapse), profile_F_over_p,
                    tuple(load(width)) if width else None, read_json(penetration_json),
                    read_json(force_json), read_json(friction_width_json) if friction_width_json else None)
    header = ("# Findings: the paper's claims, measured\n\n"
              f"Generated by the pipeline (rule `findings`, `hexresponse.claims`) from {results_dir}/ "
              f"at git {git_commit()}; do not edit by hand.\n\n" + CLAIMS_DOC)
    write_text_atomic(out_md, findings_markdown(rows, header))
    write_text_atomic(out_json, json.dumps(rows, indent=2))


def figure_job(name: str, params: dict, stem, responses: list[str] = (), state: str | None = None,
               analyses: dict[str, str] | None = None) -> None:
    """Draw the registered figure `name` from the inputs its registry entry names."""
    from . import figures
    entry = FIGURES[name]
    inputs = dict(params)
    if entry.responses:
        inputs["responses"] = [read_dataset(p) for p in responses]
    if entry.state:
        inputs["state"] = read_dataset(state)
    for analysis in entry.analyses:
        inputs[analysis] = read_json(analyses[analysis])
    getattr(figures, name)(stem=stem, **inputs)


def convergence_job(responses: list[str], out_csv: str) -> None:
    """One row per case: converged or not, R-hat, ESS, CPU time, error target met or not."""
    rows = []
    for path in responses:
        d = read_dataset(path)
        a = d.attrs
        rows.append({"case": Case.from_attrs(a).name,
                     "converged": bool(int(a["converged"])), "rhat_max": float(a["rhat_max"]),
                     "rhat_worst_ij": f"({int(a['rhat_worst_i'])}, {int(a['rhat_worst_j'])})",
                     "rhat_worst_chains": a["rhat_worst_chains"],
                     "ess_bulk_min": float(a["ess_bulk_min"]),
                     "ess_tail_min": float(a["ess_tail_min"]),
                     "ess_worst_ij": f"({int(a['ess_worst_i'])}, {int(a['ess_worst_j'])})",
                     "ess_worst_chains": a["ess_worst_chains"],
                     "sampler": a["sampler"], "chains": int(a["chains"]),
                     "sweeps_per_chain": int(a["sweeps"]), "cpu_seconds": float(a["cpu_seconds"]),
                     "max_G_err": float(d.G_err.max()),
                     "target_abs_err": float(a["target_abs_err"]),
                     "target_rel_err": float(a["target_rel_err"]),
                     "target_met": int(a["target_met"]),
                     "target_worst_ratio": float(a["target_worst_ratio"]),
                     "cap_hit": bool(int(a["cap_hit"])),
                     "sweeps_needed": int(a["sweeps_needed"])})
    table = pd.DataFrame(rows)
    unconverged = int((~table.converged).sum())
    if unconverged:  # each case was warned about at its merge; the summary says how many
        log.info("%d of %d cases have NOT converged (see the converged column)", unconverged, len(table))
    write_text_atomic(out_csv, table.to_csv(index=False))

