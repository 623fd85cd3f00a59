"""Extend one production chain by the sweeps its packing's second round planned."""
from hexresponse.grid import ChainSpec
from hexresponse.jobs import extension_job, log_to

with log_to(snakemake.log[0]):
    extension_job(ChainSpec.from_params(snakemake.params.run), int(snakemake.wildcards.chain), snakemake.input.setup,
                  snakemake.input.chain, snakemake.input.plan, snakemake.output[0])
