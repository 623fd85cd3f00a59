# SLURM cluster: `snakemake --profile profiles/slurm` (needs snakemake-executor-plugin-slurm,
# which environment-lock.txt installs). Set your account and partition below.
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
