# A one-node SLURM cluster on this machine (profiles/slurm-local/run.sh starts it): the real
# executor plugin, sbatch and squeue, with no account and no accounting database. Everything
# else is as in profiles/slurm.
executor: slurm
jobs: 8
rerun-incomplete: true
retries: 1
latency-wait: 10
printshellcmds: true
slurm-no-account: true
slurm-status-command: squeue
default-resources:
  slurm_partition: "local"
  mem_mb: 1000
  runtime: 60
  cpus_per_task: 1
