"""Render the figure named by the rule (one library function per figure)."""
from pathlib import Path

from hexresponse.pipeline import figure_job, log_to

with log_to(snakemake.log[0]):
    figure_job(snakemake.rule, snakemake.input, dict(snakemake.params), Path(snakemake.output.pdf).with_suffix(""))
