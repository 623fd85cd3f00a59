"""LP and direction set of one packing (thin: the library does the work)."""
from hexresponse.pipeline import log_to, prepare_job

with log_to(snakemake.log[0]):
    prepare_job(snakemake.params.run, snakemake.output[0])
