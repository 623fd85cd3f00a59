"""Merge the chains of one case (and its baseline), each joined with its extension, into the response dataset."""
from hexresponse.grid import Run
from hexresponse.jobs import log_to, merge_job

with log_to(snakemake.log[0]):
    merge_job(Run.from_params(snakemake.params.run), list(snakemake.input.loaded), list(snakemake.input.unloaded),
              snakemake.output[0], loaded_extensions=list(snakemake.input.loaded_extensions),
              unloaded_extensions=list(snakemake.input.unloaded_extensions), loaded_plan=snakemake.input.loaded_plan,
              unloaded_plan=snakemake.input.unloaded_plan or None, loaded_summary=snakemake.input.loaded_summary,
              unloaded_summary=snakemake.input.unloaded_summary or None)
