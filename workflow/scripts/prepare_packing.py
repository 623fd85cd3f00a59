"""LP and direction set of one packing."""
from hexresponse.grid import ChainSpec
from hexresponse.jobs import log_to, prepare_job

with log_to(snakemake.log[0]):
    prepare_job(ChainSpec.from_params(snakemake.params.run), snakemake.output[0])
