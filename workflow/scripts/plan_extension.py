"""Second planning round of one packing, from its production chains."""
from hexresponse.grid import Run
from hexresponse.jobs import extension_plan_job, log_to

with log_to(snakemake.log[0]):
    extension_plan_job(Run.from_params(snakemake.params.run), list(snakemake.input.chains), snakemake.output.plan,
                       snakemake.output.summary)
