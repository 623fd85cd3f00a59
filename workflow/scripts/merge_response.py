"""Merge the chains of one case (and its baseline) into the response dataset."""
from hexresponse.grid import Run
from hexresponse.jobs import log_to, merge_job

with log_to(snakemake.log[0]):
    merge_job(Run.from_params(snakemake.params.run), list(snakemake.input.loaded), list(snakemake.input.unloaded),
              snakemake.output[0])
