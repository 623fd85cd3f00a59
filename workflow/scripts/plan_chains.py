"""Plan the chain length of one packing from its pilots."""
from hexresponse.grid import Run
from hexresponse.jobs import log_to, plan_job

with log_to(snakemake.log[0]):
    plan_job(Run.from_params(snakemake.params.run), list(snakemake.input.pilots), snakemake.output[0])
