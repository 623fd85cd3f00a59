# Friction (Figs 9 and 10), added on top of a grid that has the frictionless cases of Fig 3
# (p2 = 0 with p1 = 2, F = 1, at N = 10 and 20) and the N = 20 case of Fig 4 (p1 = p2 = 1, F = 10):
#   .venv/bin/snakemake -j2 --configfile config/friction.yaml                      (the paper grid)
#   .venv/bin/snakemake -j2 --configfile config/extended.yaml config/friction.yaml
# Snakemake merges this file into the grid's config: `figures` gains fig9 and fig10, and
# `extra_cases` (appended to `cases`) holds the frictional cases, which always use hit-and-run,
# and the frictionless pressure case at N = 10 that Fig 10 compares them with.
# mu = 1000 stands for no sliding (G tends to that limit as 1/mu, docs/model.md); mu = 0.001 at
# N = 10 for the limit mu -> 0+, against mu = 0.
# At p2 = 0 the reaction exchanges make mu <= 0.5 cheap to mix (docs/performance.md, friction):
# at N = 20 four times the quick preset's work cap lets them converge (about 2 CPU minutes a
# chain). Above tan 30 degrees (mu = 1 and 1000) the top row carries load sideways, and the
# billiard flow over the patches mixes it (docs/statistics.md). At mu = 1 its contacts slide,
# and the flow runs up to N = 12: at N = 10 it forgets a dispersed start within tens of sweeps, so
# a 128-sweep pilot does. Four chains of 1568 sweeps gave the worst grain an ESS of 1366 and a G
# error of 0.0008 (record grid_friction), so it runs the 1024-sweep floor, and may plan up to 4096
# (within the quick cap: 7 400 sweeps of 1.3e6 updates); at N = 20 the flow is past this machine
# (sideways_flow_layers, 12 by default), the chords do not mix it, and it stops at the cap, marked
# NOT CONVERGED; config/friction-cluster.yaml runs the flow there.
# At mu = 1000 nothing slides, and the flow is cheap at every N; at N = 10 the worst G error took
# 106 800 sweeps a chain of 0.7 ms in the grid (0.0094, at the quick cap of 107 000 sweeps of
# 9.0e4 updates; record grid_friction), so that case gets a cap of 167 000.
# At N = 20 the quick cap (about 24 000 sweeps a chain) leaves a worst G error near 0.02 (G
# spreads about twice as wide as at N = 10): 0.01 took 190 000 sweeps a chain of about 3.5 ms
# (record grid_friction), some 40 CPU minutes for four, which its max_work allows (200 000
# sweeps of 4.0e5 updates).
# Under pressure the chains flow as without friction; at N = 20 a chain's first round plans
# about 12 000 sweeps, and the quick cap allows 14 500, so those cases get twice the cap.
extra_cases:
  - {N: 10, p1: 2, p2: 0, F: 1, mu: 0.001}
  - {N: 10, p1: 2, p2: 0, F: 1, mu: 0.1}
  - {N: 10, p1: 2, p2: 0, F: 1, mu: 0.3}
  - {N: 10, p1: 2, p2: 0, F: 1, mu: 0.5}
  - {N: 10, p1: 2, p2: 0, F: 1, mu: 1, burn_in: 128, sweeps: 1024, max_sweeps: 4096}
  - {N: 10, p1: 2, p2: 0, F: 1, mu: 1000, max_work: 1.5e+10}
  - {N: 20, p1: 2, p2: 0, F: 1, mu: 0.1, max_work: 1.6e+10}
  - {N: 20, p1: 2, p2: 0, F: 1, mu: 0.3, max_work: 1.6e+10}
  - {N: 20, p1: 2, p2: 0, F: 1, mu: 0.5, max_work: 1.6e+10}
  - {N: 20, p1: 2, p2: 0, F: 1, mu: 1}
  - {N: 20, p1: 2, p2: 0, F: 1, mu: 1000, max_work: 8.0e+10}
  - {N: 10, p1: 1, p2: 1, F: 10}
  - {N: 10, p1: 1, p2: 1, F: 10, mu: 0.001}
  - {N: 10, p1: 1, p2: 1, F: 10, mu: 0.1}
  - {N: 10, p1: 1, p2: 1, F: 10, mu: 0.3}
  - {N: 10, p1: 1, p2: 1, F: 10, mu: 0.5}
  - {N: 10, p1: 1, p2: 1, F: 10, mu: 1}
  - {N: 10, p1: 1, p2: 1, F: 10, mu: 1000}
  - {N: 20, p1: 1, p2: 1, F: 10, mu: 0.1, max_work: 1.9e+10}
  - {N: 20, p1: 1, p2: 1, F: 10, mu: 0.3, max_work: 1.9e+10}
  - {N: 20, p1: 1, p2: 1, F: 10, mu: 0.5, max_work: 1.9e+10}
  - {N: 20, p1: 1, p2: 1, F: 10, mu: 1, max_work: 1.9e+10}
  - {N: 20, p1: 1, p2: 1, F: 10, mu: 1000, max_work: 1.9e+10}

figures:
  fig9: {N: 20, mu: [0, 0.1, 0.3, 0.5, 1, 1000], p2_zero: {p1: 2, F: 1}, pressure: {p: 1, F_over_p: 10}}
  # the width against depth (Fig 10 and its findings rows) at every N listed, which tests the
  # collapse; and the limit mu -> 0+ against mu = 0
  fig10: {N: [10, 20], mu: [0, 0.1, 0.3, 0.5, 1, 1000], limit: {N: 10, mu: 0.001},
          p2_zero: {p1: 2, F: 1}, pressure: {p: 1, F_over_p: 10}}
