# hexresponse: config grid -> chains -> response datasets -> scaling collapse -> every paper figure.
# `snakemake -j2` (profiles/default) regenerates everything from config/config.yaml.
import sys

from snakemake.utils import min_version, validate

from hexresponse.pipeline import ConfigError, all_chain_runs, baselines, figure_groups, runs_from_config

min_version("8.0")


configfile: "config/config.yaml"


validate(config, "config/schema.yaml")

try:
    RUNS = {r.name: r for r in runs_from_config(config)}
    CHAIN_RUNS = all_chain_runs(list(RUNS.values()))
    GROUPS = figure_groups(list(RUNS.values()), config["figures"])
except ConfigError as err:
    sys.exit(f"config error: {err}")

RESULTS = config.get("results_dir", "results")


def out(path):
    """A path under the results directory (config key results_dir; CI uses its own)."""
    return f"{RESULTS}/{path}"


FIGURES = ["fig1_model", "fig2_grain_forces", "fig3a_interior_scaling", "fig3b_edge_collapse",
           "fig4a_profiles", "fig4b_lattice_direction"]


wildcard_constraints:
    case="[A-Za-z0-9_.-]+",
    packing="[A-Za-z0-9_.-]+",
    chain=r"\d+",
    ext="pdf|png",


include: "workflow/rules/sample.smk"
include: "workflow/rules/merge.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        expand(out("figures/{fig}.{ext}"), fig=FIGURES, ext=["pdf", "png"]),
        out("analysis/collapse.json"),
        out("analysis/collapse.csv"),
        out("convergence.csv"),
        # every chain is a target too, so a deleted chain is resampled (and only it)
        [f for packing in CHAIN_RUNS for f in chain_files(packing)],
