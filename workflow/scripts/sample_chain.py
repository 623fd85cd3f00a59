"""Run one production chain of one packing from its pilot (thin: the library does the work)."""
from hexresponse.pipeline import log_to, sample_job

with log_to(snakemake.log[0]):
    sample_job(snakemake.params.run, int(snakemake.wildcards.chain), snakemake.input.setup, snakemake.input.pilot,
               snakemake.input.plan, snakemake.output[0])
