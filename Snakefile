# hexresponse: config grid -> chains -> response datasets -> scaling collapse -> every figure.
# `snakemake -j2` (profiles/default) regenerates everything from config/config.yaml.
from snakemake.utils import min_version

min_version("8.0")


configfile: "config/config.yaml"


include: "workflow/rules/common.smk"
include: "workflow/rules/sample.smk"
include: "workflow/rules/merge.smk"
include: "workflow/rules/analysis.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/report.smk"


rule all:
    default_target: True
    input:
        figure_files(),
        rules.collapse.output,
        rules.findings.output,
        rules.convergence_table.output,
        # every chain is a target too, so a deleted chain is resampled (and only it)
        [f for packing in CHAIN_RUNS for f in chain_files(packing)],
        lambda w: [f for packing in CHAIN_RUNS for f in extension_files(packing)],
