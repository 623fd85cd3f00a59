"""Sample one force state for Fig. 1."""
from hexresponse.grid import ChainSpec
from hexresponse.jobs import log_to, state_job

with log_to(snakemake.log[0]):
    state_job(ChainSpec.from_params(snakemake.params.run), int(snakemake.params.run["sweeps"]), snakemake.output[0])
