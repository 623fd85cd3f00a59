"""Decay length and width of the lattice-direction peaks under pressure -> penetration.json and .csv."""
from hexresponse.jobs import log_to, penetration_job

with log_to(snakemake.log[0]):
    penetration_job(list(snakemake.input), snakemake.output.json, snakemake.output.csv)
