"""Plan the chain length of one packing from its pilots."""
from hexresponse.grid import Run
from hexresponse.jobs import log_to, plan_job
from hexresponse.layout import Layout

with log_to(snakemake.log[0]):
    run = Run.from_params(snakemake.params.run)
    plan_job(run, [Layout.pilot_in(snakemake.input.pilots, c) for c in range(run.chains)], snakemake.output[0])
