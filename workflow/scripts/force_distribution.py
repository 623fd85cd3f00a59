"""Tail fits of the contact-force distribution -> force_distribution.json and .csv."""
from hexresponse.jobs import force_distribution_job, log_to

with log_to(snakemake.log[0]):
    force_distribution_job(list(snakemake.input), snakemake.output.json, snakemake.output.csv)
