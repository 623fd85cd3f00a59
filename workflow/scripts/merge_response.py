"""Merge the chains of one case (and its baseline) into the response dataset."""
from hexresponse.pipeline import log_to, merge_job

with log_to(snakemake.log[0]):
    merge_job(snakemake.params.run, list(snakemake.input.loaded), list(snakemake.input.unloaded), snakemake.output[0])
