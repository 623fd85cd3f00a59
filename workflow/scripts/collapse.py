"""Scaling-collapse fits of the p2 = 0 cases -> collapse.json and collapse.csv."""
from hexresponse.jobs import collapse_job, log_to

with log_to(snakemake.log[0]):
    collapse_job(list(snakemake.input), snakemake.params.interior_depths, snakemake.params.edge_depths,
                 snakemake.output.json, snakemake.output.csv)
