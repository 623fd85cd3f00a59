"""Edge, contrast and peak width at z = 1/2 of the friction cases, against mu -> friction.json and .csv."""
from hexresponse.jobs import friction_job, log_to

with log_to(snakemake.log[0]):
    friction_job(list(snakemake.input), snakemake.output.json, snakemake.output.csv)
