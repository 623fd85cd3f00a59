"""Run one production chain of one packing from its pilot."""
from hexresponse.grid import ChainSpec
from hexresponse.jobs import log_to, sample_job
from hexresponse.layout import Layout

with log_to(snakemake.log[0]):
    chain = int(snakemake.wildcards.chain)
    sample_job(ChainSpec.from_params(snakemake.params.run), chain, snakemake.input.setup,
               Layout.pilot_in(snakemake.input.pilots, chain), snakemake.input.plan, snakemake.output[0])
