# The paper grid. Add a case by adding a line under `cases`; any sampling setting
# may be overridden per case. Errors: see docs/statistics.md.
results_dir: results

sampling:
  sampler: auto        # metropolis for p2 = 0 (rigid wall), hitandrun otherwise
  chains: 4
  sweeps: 20000
  burn_in: 2000
  batches: 128
  seed: 2026

cases:
  # Fig 3: p2 = 0, p1 >= 2F/sqrt3 (unconstrained), several N
  - {N: 10, p1: 2, p2: 0, F: 1}
  - {N: 20, p1: 2, p2: 0, F: 1}
  - {N: 30, p1: 2, p2: 0, F: 1}
  - {N: 40, p1: 2, p2: 0, F: 1}
  # Fig 4: p1 = p2 = 1, F/p = 5, 10, 15
  - {N: 20, p1: 1, p2: 1, F: 5, sweeps: 40000, burn_in: 10000}
  - {N: 20, p1: 1, p2: 1, F: 10, sweeps: 40000, burn_in: 10000}
  - {N: 20, p1: 1, p2: 1, F: 15, sweeps: 40000, burn_in: 10000}
  - {N: 30, p1: 1, p2: 1, F: 5, sweeps: 40000, burn_in: 10000}
  - {N: 30, p1: 1, p2: 1, F: 10, sweeps: 40000, burn_in: 10000}
  - {N: 30, p1: 1, p2: 1, F: 15, sweeps: 40000, burn_in: 10000}
  - {N: 40, p1: 1, p2: 1, F: 5, sweeps: 40000, burn_in: 10000}
  - {N: 40, p1: 1, p2: 1, F: 10, sweeps: 40000, burn_in: 10000}
  - {N: 40, p1: 1, p2: 1, F: 15, sweeps: 40000, burn_in: 10000}

analysis:
  interior_depths: [0.5, 0.8]         # layers of every N in the grid
  edge_depths: [0.25, 0.5, 0.75]      # h(z) reported here

figures:
  fig1: {N: 10, P: 21, p1: 1, p2: 1, F: 10, right_wall: rigid, sampler: hitandrun, sweeps: 2000, burn_in: 2000, seed: 1}
  fig3: {p1: 2, F: 1, right_wall: rigid}
  fig4: {p: 1, F_over_p: [5, 10, 15], profile_F_over_p: 10, layers: [2, 5, 10, 15], right_wall: rigid}
