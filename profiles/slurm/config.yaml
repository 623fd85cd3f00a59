# SLURM cluster: `snakemake --profile profiles/slurm` (needs snakemake-executor-plugin-slurm,
# which environment-lock.txt installs). Set your account and partition below.
#
# The paper preset (error <= 0.005 on every G, <= 3% on the collapse values) is the one to run
# here:  snakemake --profile profiles/slurm --config preset=paper
# Every chain is its own job (pilot, then production), so the grid spreads over up to
# 4 chains x 16 packings at once; the wall time is then about that of the longest chain
# (docs/performance.md, "The paper grid"). Each job asks for 1 CPU; setup, chain and merge jobs
# take mem_mb and runtime from their packing's cost estimate (the defaults below serve the rest).
executor: slurm
jobs: 200
rerun-incomplete: true
retries: 1
latency-wait: 60
printshellcmds: true
default-resources:
  slurm_account: "your_account"
  slurm_partition: "your_partition"
  mem_mb: 1000
  runtime: 60
  cpus_per_task: 1
