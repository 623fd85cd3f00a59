# The cluster grid: the extended grid (the paper grid plus N = 60 and 80) and N = 120 and 160
# in both regimes, at p2 = 0 (p1 = 2, F = 1) and under pressure (p1 = p2 = 1, F/p = 10). Plan it,
# then run it, on a SLURM cluster (set your account and partition in profiles/slurm first):
#   snakemake -n --profile profiles/slurm --configfile config/cluster.yaml   every job, its mem_mb and runtime
#   snakemake --profile profiles/slurm --configfile config/cluster.yaml
# Every chain is a one-CPU job; each job's mem_mb and runtime come from `hexresponse.cost`, and
# the workflow prints the grid's CPU-hour budget before anything runs. Results go to
# results/cluster. Cost per case: docs/performance.md.
results_dir: results/cluster
preset: quick

sampling:             # over the defaults (config/README.md)
  burn_in: 1024        # the pilot: half burn-in, half the data the plan reads; N = 80 needs the longer one
  seed: 2026

presets:
  quick: {target_abs_err: 0.01, target_ess: 400, max_work: 9.6e+9}
  paper: {target_abs_err: 0.005, target_rel_err: 0.03, target_ess: 400, max_sweeps: 400000}

cases:
  # Fig 3: p2 = 0, p1 >= 2F/sqrt3 (unconstrained), several N
  - {N: 10, p1: 2, p2: 0, F: 1}
  - {N: 20, p1: 2, p2: 0, F: 1}
  - {N: 30, p1: 2, p2: 0, F: 1}
  - {N: 40, p1: 2, p2: 0, F: 1}
  # Fig 4: p1 = p2 = 1, F/p = 5, 10, 15
  - {N: 20, p1: 1, p2: 1, F: 5}
  - {N: 20, p1: 1, p2: 1, F: 10}
  - {N: 20, p1: 1, p2: 1, F: 15}
  - {N: 30, p1: 1, p2: 1, F: 5}
  - {N: 30, p1: 1, p2: 1, F: 10}
  - {N: 30, p1: 1, p2: 1, F: 15}
  - {N: 40, p1: 1, p2: 1, F: 5}
  - {N: 40, p1: 1, p2: 1, F: 10}
  - {N: 40, p1: 1, p2: 1, F: 15}
  # Fig 6: the other right wall (rigid cases above) at N = 20, p2 = 0 with F/p1 = 0.5 and 3, and F/p = 10
  - {N: 20, p1: 2, p2: 0, F: 1, right_wall: piston}
  - {N: 20, p1: 2, p2: 0, F: 6}
  - {N: 20, p1: 2, p2: 0, F: 6, right_wall: piston}
  - {N: 20, p1: 1, p2: 1, F: 10, right_wall: piston}
  # the width check: P = 4N + 1 against the Fig 4 case at P = 2N + 1
  - {N: 20, P: 81, p1: 1, p2: 1, F: 10}
  # Beyond the paper: the thermodynamic limit (N = 60 and 80)
  - {N: 60, p1: 2, p2: 0, F: 1}
  - {N: 80, p1: 2, p2: 0, F: 1}
  # under pressure the quick preset's max_work caps a chain at N = 60 and 80 far below the
  # sweeps their plans ask (up to 18600 per chain at N = 80 in the second round, ~9.3e6 updates
  # each), so these two may run longer
  - {N: 60, p1: 1, p2: 1, F: 10, max_work: 2.4e+11}
  - {N: 80, p1: 1, p2: 1, F: 10, max_work: 2.4e+11}
  # Beyond one machine: N = 120 and 160 in both regimes, 8 chains each: every chain is a job,
  # so more chains share the effective samples a case needs and each job runs about half as long.
  # Their work caps allow ~10^4 sweeps per chain (the updates per sweep grow as ~N^3 at p2 = 0
  # and ~N^4 under pressure, where the Gram matrix would not fit a chain's memory limit).
  # Hit-and-run's worst tau under pressure is ~18 sweeps in chains of ~10^3 sweeps up to N = 80
  # (~100-160 at N = 80 over the extended grid's longer chains), so a pilot of 512 sweeps (half
  # burn-in) sees its fast modes; at N = 160 one is ~1 h.
  - {N: 120, p1: 2, p2: 0, F: 1, chains: 8, max_work: 1.0e+11}
  - {N: 160, p1: 2, p2: 0, F: 1, chains: 8, max_work: 1.0e+11}
  - {N: 120, p1: 1, p2: 1, F: 10, chains: 8, burn_in: 512, max_work: 1.2e+12}
  - {N: 160, p1: 1, p2: 1, F: 10, chains: 8, burn_in: 512, max_work: 4.0e+12}
  # Beyond the paper: P(f) against the stress anisotropy, p1/p2 = 0.75 and 2 (and 1 above)
  - {N: 20, p1: 0.75, p2: 1, F: 10}
  - {N: 20, p1: 2, p2: 1, F: 10}

analysis:
  interior_depths: [0.5, 0.8]         # layers of every N in the grid
  edge_depths: [0.25, 0.5, 0.75]      # h(z) reported here
  width_check: {N: 20, P: 81, p: 1, F_over_p: 10}

figures:
  fig1: {N: 10, P: 21, p1: 1, p2: 1, F: 10, right_wall: rigid, sampler: hitandrun, sweeps: 2000, burn_in: 2000, seed: 1}
  fig3: {p1: 2, F: 1, right_wall: rigid}
  fig4: {p: 1, F_over_p: [5, 10, 15], profile_F_over_p: 10, layers: [2, 5, 10, 15], right_wall: rigid}
  fig6: {N: 20, p1: 2, F_over_p1: [0.5, 3], pressure: {p: 1, F_over_p: 10}}
  fig8: {N: 20, p2: 1, F_over_p2: 10, p1_over_p2: [0.75, 1, 2]}
