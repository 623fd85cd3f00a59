# The extended grid: the paper grid plus N = 60 and 80, at p2 = 0 (p1 = 2, F = 1, the Fig 3
# family) and under pressure (p1 = p2 = 1, F/p = 10). Run it with
#   snakemake -j2 --configfile config/extended.yaml
# (cases is a list, so this file repeats the paper grid; everything else is as in config.yaml).
# Its results go to results/extended, apart from the paper grid's; `make findings-extended` copies
# its findings page to docs/findings-extended.md. Wall time and cost: docs/performance.md.
# The paper grid. Add a case by adding a line under `cases`; any sampling setting
# may be overridden per case. Errors and targets: docs/statistics.md.
#
# Chain lengths come from targets: each chain first runs a pilot of burn_in sweeps from a
# dispersed start, the pilots plan the sweeps that meet the error target and the ESS target
# on every grain (at least `sweeps`, at most `max_sweeps`), every chain continues for that
# long, and a second round extends the chains of a packing that still misses a target.
# The preset picks the targets:
#   snakemake -j2                          quick: error <= 0.01 on every G, bulk ESS >= 400, capped at 9.6e9 updates per chain
#   snakemake -j2 --config preset=paper    paper: error <= 0.005 on every G, <= 3% on the collapse values
results_dir: results/extended
preset: quick

sampling:             # over the defaults (config/README.md)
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
  # Beyond the paper: the thermodynamic limit (N = 60 and 80), with pilots twice the default,
  # as in the runs that measured them: at p2 = 0 the worst grain's tau is ~150 sweeps at N = 80
  # (record scaling), and under pressure the plan reads twice the data (the paper cases take
  # config.yaml's 512)
  - {N: 60, p1: 2, p2: 0, F: 1, burn_in: 1024}
  - {N: 80, p1: 2, p2: 0, F: 1, burn_in: 1024}
  # under pressure the quick preset's max_work caps a chain at N = 60 and 80 far below the
  # sweeps their plans ask (at N = 80 about 1000 sweeps of ~9.3e6 updates, against ~6000
  # planned), so these two may run longer
  - {N: 60, p1: 1, p2: 1, F: 10, burn_in: 1024, max_work: 2.4e+11}
  - {N: 80, p1: 1, p2: 1, F: 10, burn_in: 1024, max_work: 2.4e+11}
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
