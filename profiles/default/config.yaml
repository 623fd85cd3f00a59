# Local runs: `snakemake -j2` picks this up through the root config below or with
# `--workflow-profile profiles/default` (the default location snakemake looks in).
cores: 2
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
default-resources:
  mem_mb: 1000
