"""Render the registered figure the rule is named after (one library function per figure)."""
from pathlib import Path

from hexresponse.jobs import figure_job, log_to

with log_to(snakemake.log[0]):
    figure_job(snakemake.params.name, snakemake.params.settings, Path(snakemake.output.pdf).with_suffix(""),
               responses=list(snakemake.input.get("responses", [])), state=snakemake.input.get("state"),
               analyses={name: snakemake.input[name] for name in snakemake.params.analyses})
