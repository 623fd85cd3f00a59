"""LP and direction set of one packing (the direction set from its baseline's, where shared),
then the pilots of its chains, where they are in this job (`cost.pilots_apart`)."""
from hexresponse.grid import ChainSpec
from hexresponse.jobs import log_to, pilots_job, prepare_job

with log_to(snakemake.log[0]):
    spec = ChainSpec.from_params(snakemake.params.run)
    prepare_job(spec, snakemake.output.setup, snakemake.input.baseline[0] if snakemake.input.baseline else None)
    if hasattr(snakemake.output, "pilots"):
        pilots_job(spec, int(snakemake.params.chains), snakemake.output.setup, snakemake.output.pilots)
