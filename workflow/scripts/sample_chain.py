"""Run one production chain of one packing from its pilot."""
from hexresponse.grid import ChainSpec
from hexresponse.jobs import log_to, sample_job

with log_to(snakemake.log[0]):
    sample_job(ChainSpec.from_params(snakemake.params.run), int(snakemake.wildcards.chain), snakemake.input.setup,
               snakemake.input.pilot, snakemake.input.plan, snakemake.output[0])
