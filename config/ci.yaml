# Reduced grid for CI: every rule and figure, small N, short chains. Numbers from it
# are not physics: the figures are checked for existence and form only.
results_dir: results/ci

sampling:
  sampler: auto
  chains: 2
  sweeps: 640
  burn_in: 256
  batches: 32
  seed: 7
  target_abs_err: null
  max_sweeps: 1280

# the error-targeted path, with a loose target and a low cap so CI stays short
presets:
  ci: {target_abs_err: 0.05}
preset: ci

cases:
  - {N: 8, p1: 2, p2: 0, F: 1}
  - {N: 16, p1: 2, p2: 0, F: 1}
  - {N: 6, p1: 1, p2: 1, F: 5}
  - {N: 6, p1: 1, p2: 1, F: 10}
  - {N: 8, p1: 1, p2: 1, F: 10}
  # Fig 6 at N = 8 (its rigid F/p1 = 0.5 and F/p = 10 cases are above), and the width check
  - {N: 8, p1: 2, p2: 0, F: 1, right_wall: piston}
  - {N: 8, p1: 2, p2: 0, F: 6}
  - {N: 8, p1: 2, p2: 0, F: 6, right_wall: piston}
  - {N: 8, p1: 1, p2: 1, F: 10, right_wall: piston}
  - {N: 6, P: 25, p1: 1, p2: 1, F: 10}
  # Fig 9 at N = 4: friction (p1 = 3, so that the frictionless case stays out of Fig 3)
  - {N: 4, p1: 3, p2: 0, F: 1}
  - {N: 4, p1: 3, p2: 0, F: 1, mu: 1}
  - {N: 4, p1: 1, p2: 1, F: 3}
  - {N: 4, p1: 1, p2: 1, F: 3, mu: 1}
  # Fig 10's limit mu -> 0+ against mu = 0
  - {N: 4, p1: 3, p2: 0, F: 1, mu: 0.001}
  - {N: 4, p1: 1, p2: 1, F: 3, mu: 0.001}

analysis:
  interior_depths: [0.5]
  edge_depths: [0.25, 0.5, 0.75]
  width_check: {N: 6, P: 25, p: 1, F_over_p: 10}

figures:
  fig1: {N: 4, P: 9, p1: 1, p2: 1, F: 3, right_wall: rigid, sampler: hitandrun, sweeps: 64, burn_in: 64, seed: 1}
  fig3: {p1: 2, F: 1, right_wall: rigid}
  fig4: {p: 1, F_over_p: [5, 10], profile_F_over_p: 10, layers: [1, 2, 4, 5]}
  fig6: {N: 8, p1: 2, F_over_p1: [0.5, 3], pressure: {p: 1, F_over_p: 10}}
  fig8: {N: 6, p2: 1, F_over_p2: 10, p1_over_p2: [1]}
  fig9: {N: 4, mu: [0, 1], p2_zero: {p1: 3, F: 1}, pressure: {p: 1, F_over_p: 3}}
  fig10: {N: [4], mu: [0, 1], limit: {N: 4, mu: 0.001}, p2_zero: {p1: 3, F: 1}, pressure: {p: 1, F_over_p: 3}}
