"""Sample one force state for Fig. 1."""
from hexresponse.pipeline import log_to, state_job

with log_to(snakemake.log[0]):
    state_job(snakemake.params.run, snakemake.output[0])
