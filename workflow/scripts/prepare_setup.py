"""LP and direction set of one packing whose pilots are jobs of their own (the direction set
from its baseline's, where shared)."""
from hexresponse.grid import ChainSpec
from hexresponse.jobs import log_to, prepare_job

with log_to(snakemake.log[0]):
    prepare_job(ChainSpec.from_params(snakemake.params.run), snakemake.output.setup,
                snakemake.input.baseline[0] if snakemake.input.baseline else None)
