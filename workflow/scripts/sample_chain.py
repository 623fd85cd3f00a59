"""Plan and run one production chain of one packing from its pilots."""
from hexresponse.grid import Run
from hexresponse.jobs import log_to, sample_job

with log_to(snakemake.log[0]):
    sample_job(Run.from_params(snakemake.params.run), int(snakemake.wildcards.chain), snakemake.input.setup,
               snakemake.input.pilots, snakemake.output[0])
