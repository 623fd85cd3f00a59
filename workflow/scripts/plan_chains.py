"""Plan the chain length of one packing from its pilots (thin: the library does the work)."""
from hexresponse.pipeline import log_to, plan_job

with log_to(snakemake.log[0]):
    plan_job(snakemake.params.run, list(snakemake.input.pilots), snakemake.output[0])
