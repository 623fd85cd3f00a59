"""One chain's pilot, for a packing whose pilots are jobs of their own."""
from hexresponse.grid import ChainSpec
from hexresponse.jobs import log_to, pilot_job

with log_to(snakemake.log[0]):
    pilot_job(ChainSpec.from_params(snakemake.params.run), int(snakemake.wildcards.chain), snakemake.input.setup,
              snakemake.output[0])
