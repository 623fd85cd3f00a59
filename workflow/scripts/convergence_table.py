"""One row per case: converged or not, R-hat, ESS, CPU time."""
from hexresponse.jobs import convergence_job, log_to

with log_to(snakemake.log[0]):
    convergence_job(list(snakemake.input), snakemake.output[0])
