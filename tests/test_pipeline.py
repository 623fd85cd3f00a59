"""Config validation and the grid's structure; a bad config stops snakemake with one message."""
import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from hexresponse.case import MixingCaution
from hexresponse.figure_registry import figure_groups, width_check_cases
from hexresponse.grid import ChainSpec, ConfigError, Run, baselines, runs_from_config

ROOT = Path(__file__).resolve().parents[1]
CI = yaml.safe_load((ROOT / "config" / "ci.yaml").read_text())
PAPER = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def with_case(case: dict, config=CI) -> dict:
    c = copy.deepcopy(config)
    c["cases"].append(case)
    return c


@pytest.mark.parametrize("case,problem", [
    ({"N": 6, "p1": 1, "p2": 0}, "'F' is a required property"),
    ({"N": 6.5, "p1": 1, "p2": 0, "F": 1}, "key N: 6.5 is not of type 'integer'"),
    ({"N": 6, "p1": "one", "p2": 0, "F": 1}, "key p1: 'one' is not of type 'number'"),
    ({"N": 6, "P": 12, "p1": 1, "p2": 0, "F": 1}, "P must be odd"),
    ({"N": 6, "p1": -1, "p2": 0, "F": 1}, "key p1: -1 is less than the minimum of 0"),
    ({"N": 6, "p1": float("nan"), "p2": 0, "F": 1}, "p1 must be finite"),
    ({"N": 2, "P": 3, "p1": 0.1, "p2": 0, "F": 10}, "infeasible"),
    ({"N": 6, "p1": 0, "p2": 1, "F": 1}, "infeasible"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "right_wall": "piston", "sampler": "metropolis"}, "rigid wall only"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "colour": "red"}, "('colour' was unexpected)"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "mu": -0.3}, "key mu: -0.3 is less than the minimum of 0"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "mu": "rough"}, "key mu: 'rough' is not of type 'number'"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "mu": float("nan")}, "mu must be finite"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "mu": 0.3, "sampler": "metropolis"}, "cannot sample friction"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "target_abs_err": -0.1}, "key target_abs_err: -0.1 is less than or equal"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "target_rel_err": "3%"}, "key target_rel_err: '3%' is not of type"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "max_sweeps": 100}, "needs max_sweeps"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "burn_in": 8}, "key burn_in: 8 is less than the minimum of 32"),
    ({"N": 6, "p1": 1, "p2": 0, "F": 1, "sweeps": 40, "batches": 64}, "sweeps (40) must be at least batches (64)"),
])
def test_bad_case_is_named_with_its_problem(case, problem):
    with pytest.raises(ConfigError) as err:
        runs_from_config(with_case(case))
    assert problem in str(err.value)
    assert f"#{len(CI['cases']) + 1}" in str(err.value)


def test_a_bad_top_level_key_is_named():
    c = copy.deepcopy(CI)
    c["sampling"]["chains"] = 1
    with pytest.raises(ConfigError, match="config key sampling.chains: 1 is less than the minimum of 2"):
        runs_from_config(c)
    c = copy.deepcopy(CI)
    del c["analysis"]
    with pytest.raises(ConfigError, match="'analysis' is a required property"):
        runs_from_config(c)


@pytest.mark.parametrize("config", [CI, PAPER])
def test_job_parameters_round_trip_through_plain_dicts(config):
    """Jobs get typed objects back from the plain dicts snakemake hashes for reruns."""
    for preset in (None, *config.get("presets", {})):
        c = {**copy.deepcopy(config), "preset": preset}
        runs = runs_from_config(c, feasibility=False)
        for run in list(runs) + list(baselines(runs).values()):
            assert Run.from_params(run.params()).params() == run.params()
            spec = run.chain_spec()
            assert ChainSpec.from_params(spec.params()) == spec


def test_paper_grid_and_shared_baselines():
    runs = runs_from_config(PAPER, feasibility=False)
    paper = [r for r in runs if r.case.right_wall == "rigid" and r.case.P == 2 * r.case.N + 1]
    assert {(r.case.N, r.case.F) for r in paper if r.case.p2 == 0} == {(N, 1.0) for N in (10, 20, 30, 40)} | {(20, 6.0)}
    pressure = {(r.case.N, r.case.F) for r in paper if r.case.p2 > 0}
    assert pressure == {(N, F) for N in (20, 30, 40) for F in (5.0, 10.0, 15.0)}
    base = baselines(runs)
    # one baseline per packing, shared by F: the paper's three, the piston's and the wide one
    assert sorted(b.case.name for b in base.values()) == [
        "N20_P41_p1-1_p2-1_F0_piston", "N20_P41_p1-1_p2-1_F0_rigid", "N20_P81_p1-1_p2-1_F0_rigid",
        "N30_P61_p1-1_p2-1_F0_rigid", "N40_P81_p1-1_p2-1_F0_rigid"]
    assert all(b.case.F == 0 for b in base.values())
    groups = figure_groups(runs, PAPER["figures"])
    assert len(groups["fig3"]) == 4 and len(groups["fig4a"]) == 3 and len(groups["fig4b"]) == 9
    assert len(groups["fig6"]) == 6 and len(set(groups["fig6"])) == 6
    assert width_check_cases(runs, PAPER["analysis"]["width_check"]) == ["N20_P81_p1-1_p2-1_F10_rigid",
                                                                         "N20_P41_p1-1_p2-1_F10_rigid"]
    assert {r.sampler for r in paper if r.case.p2 == 0 and r.case.F / r.case.p1 <= 0.5} == {"metropolis"}


def test_fig6_and_the_width_check_name_a_missing_case():
    c = copy.deepcopy(PAPER)
    c["cases"] = [x for x in c["cases"] if not (x.get("right_wall") == "piston" and x["p2"] > 0)]
    with pytest.raises(ConfigError, match="fig6 compares both right walls.*F: 10, right_wall: piston"):
        figure_groups(runs_from_config(c, feasibility=False), c["figures"])
    c = copy.deepcopy(PAPER)
    c["cases"] = [x for x in c["cases"] if x.get("P") != 81]
    with pytest.raises(ConfigError, match="width_check needs the case {N: 20, P: 81"):
        width_check_cases(runs_from_config(c, feasibility=False), c["analysis"]["width_check"])


def merged(base: dict, extra: dict) -> dict:
    """`extra` over `base`, as snakemake merges a further --configfile: dicts key by key, lists replaced."""
    out = copy.deepcopy(base)
    for key, value in extra.items():
        out[key] = merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


@pytest.mark.filterwarnings("ignore::hexresponse.case.MixingCaution")
def test_friction_cases_are_fig9s_alone_and_fig9_is_drawn_only_where_configured():
    from hexresponse.figure_registry import wanted

    friction = yaml.safe_load((ROOT / "config" / "friction.yaml").read_text())
    extended = merged(yaml.safe_load((ROOT / "config" / "extended.yaml").read_text()), friction)
    assert {"fig9", "fig10"} <= set(merged(PAPER, friction)["figures"]) and len(merged(PAPER, friction)["figures"]) == 7
    runs = runs_from_config(extended, feasibility=False)
    groups = figure_groups(runs, extended["figures"])
    by_name = {r.name: r for r in runs}
    mus = [0, 0.1, 0.3, 0.5, 1, 1000]
    assert len(groups["fig9"]) == 12  # every mu in both regimes, at N = 20
    assert sorted(by_name[n].case.mu for n in groups["fig9"]) == sorted(2 * mus)
    assert all(not by_name[n].case.mu for g in ("fig3", "fig4a", "fig4b", "fig6", "fig8") for n in groups[g])
    assert all(by_name[n].sampler == "hitandrun" for n in groups["fig9"] if by_name[n].case.mu)
    # Fig 10: fig9's cases, the same at N = 10, and the limit mu = 0.001 at N = 10, once each
    assert set(groups["fig9"]) < set(groups["fig10"]) and len(set(groups["fig10"])) == len(groups["fig10"]) == 26
    assert sorted((by_name[n].case.N, by_name[n].case.mu) for n in groups["fig10"] if by_name[n].case.N == 10) \
        == sorted(2 * [(10, mu) for mu in [0.001, *mus]])
    assert {"fig9_friction", "fig10_friction_width"} <= {e.name for e in wanted(extended)}
    assert "fig9_friction" not in [e.name for e in wanted(PAPER)] and "fig9" not in PAPER["figures"]
    c = copy.deepcopy(extended)
    c["extra_cases"] = [x for x in c["extra_cases"] if x.get("mu") != 0.5 or x["p2"] == 0]
    with pytest.raises(ConfigError, match=r"fig9 compares friction.*{N: 20, p1: 1, p2: 1, F: 10, mu: 0.5}"):
        figure_groups(runs_from_config(c, feasibility=False), c["figures"])


def test_the_friction_cluster_config_adds_n40_to_the_friction_grid_and_to_fig10():
    friction = merged(PAPER, yaml.safe_load((ROOT / "config" / "friction.yaml").read_text()))
    config = merged(friction, yaml.safe_load((ROOT / "config" / "friction-cluster.yaml").read_text()))
    with pytest.warns(MixingCaution, match="costs no more than at N = 12, mu = 1"):
        runs = runs_from_config(config)
        order = [r.name for r in runs_from_config(friction, feasibility=False)]
        before = set(order)
    added = [r for r in runs if r.name not in before]
    assert {(r.case.N, r.case.p2, r.case.mu) for r in added} == {(40, p2, mu) for p2 in (0.0, 1.0)
                                                                  for mu in (0.1, 0.3, 0.5, 1, 1000)}
    by_name = {r.name: r for r in runs}
    # N = 20, mu = 1 at p2 = 0 keeps its place in the grid, with the flow and a cluster's cap
    from hexresponse.cost import flows
    sliding = [r for r in runs if (r.case.N, r.case.p2, r.case.mu) == (20, 0.0, 1.0)]
    assert len(sliding) == 1 and sliding[0].sideways_flow_layers == 20 and sliding[0].max_work == 5.0e12
    assert sliding[0].chains == 8
    assert flows(sliding[0].case, sliding[0].sampler, sliding[0].sideways_flow_layers)
    assert [r.name for r in runs][:len(before)] == order
    fig10 = figure_groups(runs, config["figures"])["fig10"]
    at_40 = sorted((by_name[n].case.p2, by_name[n].case.mu) for n in fig10 if by_name[n].case.N == 40)
    assert at_40 == sorted((p2, mu) for p2 in (0.0, 1.0) for mu in (0, 0.1, 0.3, 0.5, 1, 1000))
    # a bad entry there is named by its place in the whole grid
    config["cluster_cases"][0] = {**config["cluster_cases"][0], "mu": -1}
    with pytest.raises(ConfigError, match=rf"config case #{len(runs) - len(added) + 1} .*key mu"):
        runs_from_config(config, feasibility=False)


def test_a_cluster_entry_replaces_an_earlier_entrys_settings_for_its_case():
    from hexresponse.cost import SIDEWAYS_FLOW_LAYERS
    from hexresponse.grid import sampling_defaults

    assert sampling_defaults()["sideways_flow_layers"] == SIDEWAYS_FLOW_LAYERS
    c = copy.deepcopy(CI)
    case = {"N": 4, "p1": 2, "p2": 0, "F": 1, "mu": 1}
    c["extra_cases"] = [{**case, "max_work": 1e8}, {"N": 3, "p1": 2, "p2": 0, "F": 1, "mu": 0.3}]
    c["cluster_cases"] = [{**case, "sideways_flow_layers": 3, "max_work": 1e9}]
    with pytest.warns(MixingCaution, match="no more than at N = 3, mu = 1"):
        runs = runs_from_config(c, feasibility=False)
    names = [r.name for r in runs]
    replaced = runs[len(CI["cases"])]
    assert len(names) == len(set(names)) == len(CI["cases"]) + 2   # in the earlier entry's place
    assert (replaced.case.N, replaced.max_work, replaced.sideways_flow_layers) == (4, 1e9, 3)
    # twice within a list, or twice in cluster_cases, is still a mistake
    for lists in ({"extra_cases": [case, case]}, {"cluster_cases": [case, case]}):
        with pytest.raises(ConfigError, match="is listed twice"):
            runs_from_config({**copy.deepcopy(CI), **lists}, feasibility=False)
    with pytest.raises(ConfigError, match="sideways_flow_layers: 0 is less than the minimum of 1"):
        runs_from_config(with_case({**case, "sideways_flow_layers": 0}), feasibility=False)


def test_the_config_warns_where_no_move_mixes_a_frictional_case():
    c = copy.deepcopy(PAPER)
    c["extra_cases"] = yaml.safe_load((ROOT / "config" / "friction.yaml").read_text())["extra_cases"]
    with pytest.warns(MixingCaution, match="costs no more than at N = 12, mu = 1") as caught:
        runs_from_config(c, feasibility=False)
    flagged = [str(w.message) for w in caught if "billiard flow runs only" in str(w.message)]
    # N = 20, mu = 1 at p2 = 0 alone: mu = 1 flows at N = 10, mu = 1000 slides nowhere, mu < tan 30 has no tail
    assert len(flagged) == 1 and "N=20" in flagged[0] and "p2=0" in flagged[0] and "mu=1)" in flagged[0]


def test_missing_figure_cases_give_a_clear_message():
    c = copy.deepcopy(CI)
    c["cases"] = [x for x in c["cases"] if x["p2"] == 0]
    runs = runs_from_config(c)
    with pytest.raises(ConfigError, match="fig4a needs cases with p1 = p2 = 1"):
        figure_groups(runs, c["figures"])


def snakemake_dry_run(config: dict, tmp_path):
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(config))
    return subprocess.run([sys.executable, "-m", "snakemake", "-n", "--configfile", str(path), "--cores", "1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_snakemake_stops_on_an_infeasible_case_with_one_message(tmp_path):
    out = snakemake_dry_run(with_case({"N": 2, "P": 3, "p1": 0.1, "p2": 0, "F": 10}), tmp_path)
    assert out.returncode != 0
    text = out.stdout + out.stderr
    last = len(CI["cases"]) + 1   # the appended case, counted from 1
    case = "case N=2, P=3, p1=0.1, p2=0, F=10, right_wall=rigid"
    assert f"config error: config case #{last}: {case} is infeasible" in text
    assert "Traceback" not in text


def test_snakemake_prints_a_config_caution_on_one_line_naming_the_case(tmp_path):
    out = snakemake_dry_run(with_case({"N": 4, "p1": 1, "p2": 1, "F": 1, "sampler": "metropolis"}), tmp_path)
    assert out.returncode == 0, out.stderr
    last = len(CI["cases"]) + 1
    lines = [line for line in out.stderr.splitlines() if "MixingCaution" in line]
    assert len(lines) == 1
    assert lines[0].startswith(f"MixingCaution: config case #{last} (case N=4, P=9, p1=1, p2=1, F=1")
    assert "does not mix under top pressure" in lines[0]
    # without the package's source line that Python echoes under a warning by default
    assert "warnings.warn" not in out.stderr and "Traceback" not in out.stderr


def test_snakemake_schema_rejects_a_wrong_type(tmp_path):
    out = snakemake_dry_run(with_case({"N": 6, "p1": 1, "p2": 0, "F": "heavy"}), tmp_path)
    assert out.returncode != 0
    assert "heavy" in out.stdout + out.stderr and "Traceback" not in out.stdout + out.stderr


def test_unknown_preset_is_named():
    c = copy.deepcopy(CI)
    c["preset"] = "fast"
    with pytest.raises(ConfigError, match="preset 'fast' is not defined; the config defines ci"):
        runs_from_config(c)


def test_presets_set_the_targets_and_baselines_budget_for_the_smallest_F():
    c = copy.deepcopy(PAPER)
    c["preset"] = "paper"
    runs = runs_from_config(c, feasibility=False)
    assert {r.target_abs_err for r in runs} == {0.005} and {r.max_sweeps for r in runs} == {400000}
    assert {r.target_ess for r in runs} == {400}
    p2_zero = [r for r in runs if r.case.p2 == 0][0].params()
    assert p2_zero["target_rel_err"] == 0.03 and p2_zero["shares"] == 1
    pressure = [r for r in runs if r.case.p2 > 0][0].params()
    assert pressure["target_rel_err"] is None and pressure["shares"] == 2
    F_ref = {b.case.name: b.F_ref for b in baselines(runs).values()}
    assert F_ref["N20_P41_p1-1_p2-1_F0_rigid"] == 5.0 and F_ref["N20_P41_p1-1_p2-1_F0_piston"] == 10.0


def test_the_schema_names_exactly_the_samplers_that_exist():
    """The Python check of sampler names is gone: the schema's enum must stay the engine registry."""
    from hexresponse.grid import SCHEMA
    from hexresponse.samplers import SAMPLERS
    schema = yaml.safe_load(SCHEMA.read_text())
    assert set(schema["$defs"]["sampler"]["enum"]) == {"auto", *SAMPLERS}


def test_the_schema_bounds_the_friction_limit_as_the_analysis_does():
    """figures.fig10.limit.mu's maximum is `analysis.LIMIT_MU`: a larger one would pass the
    schema and then find no limit case in the analysis."""
    from hexresponse.analysis import LIMIT_MU
    from hexresponse.grid import SCHEMA
    fig10 = yaml.safe_load(SCHEMA.read_text())["properties"]["figures"]["properties"]["fig10"]
    assert fig10["properties"]["limit"]["properties"]["mu"]["maximum"] == LIMIT_MU


# --- cost estimates ----------------------------------------------------------------------
def _config_with(case: dict, **extra) -> dict:
    import yaml
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    config["cases"].append(case)
    config.update(extra)
    return config


def test_an_oversized_case_is_refused_by_name_before_anything_is_built():
    from hexresponse.grid import ConfigError, runs_from_config
    with pytest.raises(ConfigError) as err:
        runs_from_config(_config_with({"N": 2000, "p1": 1, "p2": 1, "F": 10}))
    message = str(err.value)
    last = len(PAPER["cases"]) + 1
    for token in (f"config case #{last}", "N=2000", "too large", "estimated peak memory", "limit", "MB"):
        assert token in message


def test_a_configured_limit_refuses_a_case_that_fits_the_machine():
    from hexresponse.grid import ConfigError, runs_from_config
    config = _config_with({"N": 80, "p1": 1, "p2": 1, "F": 10}, limits={"memory_mb": 1500, "cpu_hours": None})
    last = len(PAPER["cases"]) + 1
    with pytest.raises(ConfigError, match=rf"case #{last} .*N=80.*above the limit of 1,500 MB \(limits.memory_mb\)"):
        runs_from_config(config, feasibility=False)
    config["limits"] = {}
    hours = [run.cost().cpu_hours for run in runs_from_config(config, feasibility=False)]
    limit = round((max(hours[:-1]) + hours[-1]) / 2, 2)      # above every paper case, below N = 80's
    assert max(hours[:-1]) < limit < hours[-1]
    config["limits"] = {"cpu_hours": limit}
    with pytest.raises(ConfigError, match=rf"case #{last} .*N=80.*CPU hours, above limits.cpu_hours = {limit:g}"):
        runs_from_config(config, feasibility=False)


def test_cost_estimates_grow_with_the_packing_and_build_nothing():
    from hexresponse.case import Case
    from hexresponse.cost import estimate, n_grains
    for N in (1, 3, 10):
        assert n_grains(N, 2 * N + 1) == Case.build(N, 1, 1, 1).packing.n_grains
    costs = [estimate(Case.build(N, 1.0, 1.0, 10.0), "hitandrun", 4, 1024, 10000) for N in (20, 40, 80)]
    for a, b in zip(costs, costs[1:]):
        assert b.peak_mb > a.peak_mb and b.sweep_seconds > a.sweep_seconds and b.setup_seconds > a.setup_seconds
    huge = Case.build(2000, 1.0, 1.0, 10.0)
    estimate(huge, "hitandrun", 4, 1024, 10000)
    assert "packing" not in huge.__dict__ and "system" not in huge.__dict__


def test_a_chains_budget_stops_at_its_work_cap_and_bounds_what_chains_took():
    """A chain's CPU budget (its SLURM runtime, the grid's budget line) is the lesser of its
    longest chain in sweeps and its pilot and floor plus max_work at WORK_SECONDS a unit; that
    figure bounds what the chains of a whole grid took per unit (record work_seconds)."""
    import dataclasses
    import json

    from hexresponse.cost import WORK_SECONDS
    config = copy.deepcopy(PAPER)
    config["cases"] = [{"N": 40, "p1": 1, "p2": 1, "F": 10}]
    run = runs_from_config(config, feasibility=False)[0]
    cost = run.cost()
    capped = cost.sweep_seconds * (run.burn_in + run.sweeps) + run.max_work * WORK_SECONDS[run.sampler]
    assert run.max_work and cost.chain_seconds == pytest.approx(capped)
    assert capped < cost.sweep_seconds * run.longest_chain / 5       # max_sweeps alone: 200 000 sweeps
    untargeted = dataclasses.replace(run, target_abs_err=None, target_ess=None)
    assert untargeted.cost().chain_seconds == pytest.approx(cost.sweep_seconds * (run.burn_in + run.sweeps))
    record = json.loads((ROOT / "benchmarks" / "records" / "work_seconds.json").read_text())
    column = record["columns"].index("ns per unit of work")
    assert {row[1] for row in record["rows"]} == set(WORK_SECONDS)
    for row in record["rows"]:
        assert row[column] <= 1e9 * WORK_SECONDS[row[1]], row


def test_the_frictional_setup_budget_covers_every_recorded_setup():
    """Each setup of record friction_setup within its estimate, the LP hulls above tan 30 degrees
    at p2 = 0 included, and those stopped at the record's limit estimated past that limit."""
    import json

    from hexresponse.case import Case
    from hexresponse.cost import estimate
    record = json.loads((ROOT / "benchmarks" / "records" / "friction_setup.json").read_text())
    col = {name: k for k, name in enumerate(record["columns"])}
    loads = {"p2 = 0": (2.0, 0.0, 1.0), "pressure": (1.0, 1.0, 10.0)}
    stopped = 0
    for row in record["rows"]:
        case = Case.build(row[col["N"]], *loads[row[col["regime"]]], mu=row[col["mu"]])
        budget = estimate(case, "hitandrun", 4, 1, 1).setup_seconds
        measured = row[col["setup CPU s"]]
        if isinstance(measured, str):   # "over <limit>"
            stopped += 1
            measured = float(measured.split()[1])
        assert measured <= budget, row
    assert stopped >= 1


def test_the_extended_grid_is_valid_and_adds_n60_and_n80():
    config = yaml.safe_load((ROOT / "config" / "extended.yaml").read_text())
    runs = runs_from_config(config)
    added = {(r.case.N, r.case.p2) for r in runs if r.case.N > 40}
    assert added == {(60, 0.0), (80, 0.0), (60, 1.0), (80, 1.0)}
    assert config["results_dir"] != yaml.safe_load((ROOT / "config" / "config.yaml").read_text())["results_dir"]


def test_the_cluster_grid_plans_n160_with_resources_and_a_budget_before_anything_runs():
    """`snakemake -n --profile profiles/slurm` on config/cluster.yaml: N = 120 and 160 in both
    regimes, every setup and chain job with mem_mb and runtime from the cost model, and the
    grid's CPU-hour budget printed first."""
    import re
    config = yaml.safe_load((ROOT / "config" / "cluster.yaml").read_text())
    added = {(r.case.N, r.case.p2) for r in runs_from_config(config, feasibility=False) if r.case.N > 80}
    assert added == {(120, 0.0), (160, 0.0), (120, 1.0), (160, 1.0)}
    out = subprocess.run([sys.executable, "-m", "snakemake", "-n", "--profile", "profiles/slurm", "--configfile",
                          "config/cluster.yaml"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True, timeout=300)
    text = out.stdout
    assert out.returncode == 0, text[-2000:]
    budget = re.search(r"grid: (\d+) packings, (\d+) chains; budget at most ([\d,.]+) CPU-hours", text)
    assert budget and text.index(budget.group(0)) < text.index("rule prepare_")
    # within one job's block: a chain or pilot job's wildcards also name its chain
    jobs = re.findall(r"rule (prepare_packing|prepare_setup|pilot_chain|sample_chain):\n(?:(?!rule ).*\n)*?"
                      r"\s+wildcards: packing=([^,\s]+)(?:, chain=\d+)?\n\s+priority: (\S+)\n"
                      r"\s+resources: .*mem_mb=(\d+).*runtime=(\d+)", text)
    n160 = [j for j in jobs if j[1].startswith("N160_")]
    # the pilots of N = 160 are jobs of their own, each with its resources
    assert {j[0] for j in n160} == {"prepare_setup", "pilot_chain", "sample_chain"}
    assert all(int(mem) > 1000 and int(minutes) >= 10 for _, _, _, mem, minutes in n160)
    # longest first: the largest packing's setup has the highest priority of every setup
    setups = {packing: float(priority) for rule, packing, priority, _, _ in jobs if rule.startswith("prepare_")}
    assert max(setups, key=setups.get).startswith("N160_P321_p1-1_p2-1")
    # a second round's plan runs as soon as its packing's chains end: it takes their priority
    chains = {packing: float(priority) for rule, packing, priority, _, _ in jobs if rule == "sample_chain"}
    plans = dict(re.findall(r"checkpoint plan_extension:\n(?:(?!rule |checkpoint ).*\n)*?"
                            r"\s+wildcards: packing=(\S+)\n\s+priority: (\S+)\n", text))
    assert plans.keys() == chains.keys() and all(float(plans[k]) == chains[k] > 0 for k in chains)


@pytest.mark.parametrize("config", [CI, PAPER], ids=["ci", "paper"])
def test_the_fig1_state_settings_make_a_chain_spec_and_the_ci_state_samples(tmp_path, config):
    import xarray as xr

    from hexresponse.jobs import state_job
    params = config["figures"]["fig1"]
    spec = ChainSpec.from_params(params)  # the rule's params name no batches
    assert (spec.case.N, spec.burn_in) == (params["N"], params["burn_in"])
    if config is CI:
        state_job(spec, int(params["sweeps"]), tmp_path / "state.nc")
        state = xr.load_dataset(tmp_path / "state.nc")["f"].values
        assert np.abs(spec.case.system.A @ state - spec.case.system.b).max() < 1e-9


def test_the_pilots_of_a_packing_come_out_in_one_folder_or_not_at_all(tmp_path, monkeypatch):
    """The setup's job runs every chain's pilot into one folder. A chain's pilot depends on its
    own index only (its seed stream and dispersed start), so chain 1 gives the same bits among
    three pilots as among two; a pilot that fails leaves no folder and keeps the old one."""
    import xarray as xr

    from hexresponse import jobs
    from hexresponse.case import Case
    from hexresponse.layout import Layout

    spec = ChainSpec(Case.build(3, 1.0, 1.0, 2.0, P=5), "hitandrun", 64, 16, 1)
    jobs.prepare_job(spec, tmp_path / "setup.npz")
    jobs.pilots_job(spec, 3, tmp_path / "setup.npz", tmp_path / "three")
    jobs.pilots_job(spec, 2, tmp_path / "setup.npz", tmp_path / "two")
    assert sorted(p.name for p in (tmp_path / "three").iterdir()) == ["pilot0.nc", "pilot1.nc", "pilot2.nc"]
    one_of_three = xr.load_dataset(Layout.pilot_in(str(tmp_path / "three"), 1))
    one_of_two = xr.load_dataset(Layout.pilot_in(str(tmp_path / "two"), 1))
    assert np.array_equal(one_of_three["W_batch"].values, one_of_two["W_batch"].values, equal_nan=True)
    assert np.array_equal(one_of_three["state"].values, one_of_two["state"].values)
    assert not np.array_equal(one_of_three["state"].values,
                              xr.load_dataset(Layout.pilot_in(str(tmp_path / "three"), 0))["state"].values)

    real = jobs.sample_chain

    def fails_on_chain_2(*args, **kwargs):
        if args[6] == 2:
            raise RuntimeError("killed")
        return real(*args, **kwargs)

    monkeypatch.setattr(jobs, "sample_chain", fails_on_chain_2)
    with pytest.raises(RuntimeError, match="killed"):
        jobs.pilots_job(spec, 3, tmp_path / "setup.npz", tmp_path / "two")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["setup.npz", "three", "two"]
    assert sorted(p.name for p in (tmp_path / "two").iterdir()) == ["pilot0.nc", "pilot1.nc"]


def test_each_chain_job_plans_its_packings_first_round_from_all_the_pilots(tmp_path):
    """The chain's job plans the packing's length itself: every chain runs the sweeps that
    plan_first_round gives for all the pilots (not its own alone), and continues its own pilot."""
    import xarray as xr

    from hexresponse import jobs
    from hexresponse.case import Case
    from hexresponse.layout import Layout
    from hexresponse.planning import plan_first_round

    case = Case.build(3, 1.0, 1.0, 2.0, P=5)
    run = Run(case=case, sampler="hitandrun", chains=2, sweeps=64, burn_in=64, batches=32, seed=1,
              target_abs_err=0.02, max_sweeps=4096, F_ref=2.0)
    spec = run.chain_spec()
    jobs.prepare_job(spec, tmp_path / "setup.npz")
    jobs.pilots_job(spec, 2, tmp_path / "setup.npz", tmp_path / "pilots")
    pilots = [xr.load_dataset(Layout.pilot_in(str(tmp_path / "pilots"), c)) for c in range(2)]
    plan = plan_first_round(case, pilots, run.targets())
    assert run.sweeps < plan.sweeps < 0.6 * 4096  # the target binds, not the floor or a cap
    own = plan_first_round(case, pilots[1:], run.targets())
    assert own.sweeps != plan.sweeps  # so a chain that planned alone would show
    for chain in range(2):
        jobs.sample_job(run, chain, tmp_path / "setup.npz", str(tmp_path / "pilots"), tmp_path / f"chain{chain}.nc")
        ds = xr.load_dataset(tmp_path / f"chain{chain}.nc")
        assert ds.attrs["sweeps"] == plan.sweeps and ds.sizes["batch"] == plan.batches
        assert ds.attrs["required_sweeps"] == plan.required_sweeps


def test_a_pilot_in_a_job_of_its_own_is_the_one_of_the_setups_folder_and_plans_the_same_chain(tmp_path):
    """Where the pilots are jobs of their own (`cost.pilots_apart`), each chain's pilot file holds
    the same bits as that chain's pilot in the setup job's folder, and the chain job that reads
    the files writes the same chain as the one that reads the folder."""
    import xarray as xr

    from hexresponse import jobs
    from hexresponse.case import Case
    from hexresponse.layout import Layout

    run = Run(case=Case.build(3, 1.0, 1.0, 2.0, P=5), sampler="hitandrun", chains=2, sweeps=64, burn_in=64,
              batches=32, seed=1, target_abs_err=0.02, max_sweeps=4096, F_ref=2.0)
    spec = run.chain_spec()
    setup = tmp_path / "setup.npz"
    jobs.prepare_job(spec, setup)
    jobs.pilots_job(spec, 2, setup, tmp_path / "pilots")
    files = [str(tmp_path / f"pilot{c}.nc") for c in (0, 1)]
    for chain in (1, 0):  # the order the jobs end in does not matter
        jobs.pilot_job(spec, chain, setup, files[chain])
    for chain in (0, 1):
        apart, together = (xr.load_dataset(p) for p in (files[chain], Layout.pilot_in(str(tmp_path / "pilots"), chain)))
        assert np.array_equal(apart["state"].values, together["state"].values)
        assert np.array_equal(apart["W_batch"].values, together["W_batch"].values, equal_nan=True)
    jobs.sample_job(run, 1, setup, files, tmp_path / "from_files.nc")
    jobs.sample_job(run, 1, setup, [str(tmp_path / "pilots")], tmp_path / "from_folder.nc")
    from_files, from_folder = (xr.load_dataset(tmp_path / n) for n in ("from_files.nc", "from_folder.nc"))
    assert np.array_equal(from_files["W_batch"].values, from_folder["W_batch"].values, equal_nan=True)
    with pytest.raises(ValueError, match="1 pilot files for 2 chains"):
        Layout.pilot_files(files[:1], 2)


def test_long_pilots_are_jobs_of_their_own_and_short_ones_share_the_setups_job():
    from hexresponse.case import Case
    from hexresponse.cost import estimate, pilots_apart

    def apart(N, p2, sampler):
        return pilots_apart(estimate(Case.build(N, 2.0 - p2, p2, 1.0), sampler, 4, 1024, 1024), 1024)

    assert not apart(10, 1.0, "hitandrun") and not apart(80, 0.0, "metropolis")
    assert apart(80, 1.0, "hitandrun") and apart(160, 0.0, "metropolis")
