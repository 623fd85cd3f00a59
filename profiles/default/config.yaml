# Local runs: `snakemake -j2` picks this up through the root config below or with
# `--workflow-profile profiles/default` (the default location snakemake looks in).
cores: 2
# the greedy scheduler: the default ILP solves a linear program each time a core frees up;
# greedy ran the CI grid in 241 s of wall (461 s CPU) against 285 s (550 s) with ILP, one run after the other
scheduler: greedy
# snakemake's rate limit (default 100/1s) makes every pass of its scheduler arm a timer that
# wakes it again after the timespan, and every job that ends starts one more such chain. By the
# middle of the quick grid the main process spent 23-30% of a core, most of it starting those
# timers' threads (py-spy), and 300 CPU s over a 29-minute run. The timers are not daemons, so
# snakemake exits only when the last one fires: 10000/100s held the quick grid 101 s after its
# last job. The same rate over 10 s wakes it 10x less often than the default and waits <= 10 s.
# Local runs now drop the limit when they start (`onstart` in workflow/rules/common.smk), which
# saved the 11 s wait after the last job; this value holds where hooks are off (--no-hooks).
max-jobs-per-timespan: "1000/10s"
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
default-resources:
  mem_mb: 1000
