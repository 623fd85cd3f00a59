# Local runs: `snakemake -j2` picks this up through the root config below or with
# `--workflow-profile profiles/default` (the default location snakemake looks in).
cores: 2
# the greedy scheduler: the default ILP solves a linear program each time a core frees up;
# greedy ran the CI grid in 241 s of wall (461 s CPU) against 285 s (550 s) with ILP, one run after the other
scheduler: greedy
# Each scheduler pass arms a timer of one timespan, and snakemake exits only when the last has
# fired: a long timespan holds the exit, a short one wakes the scheduler often (CPU the jobs
# could use). 1000/10s: at most ~10 s at the end, and rate-limited in name only.
max-jobs-per-timespan: "1000/10s"
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
default-resources:
  mem_mb: 1000
