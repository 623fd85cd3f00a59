"""Run the pilot of one chain (thin: the library does the work)."""
from hexresponse.pipeline import log_to, pilot_job

with log_to(snakemake.log[0]):
    pilot_job(snakemake.params.run, int(snakemake.wildcards.chain), snakemake.input.setup, snakemake.output[0])
