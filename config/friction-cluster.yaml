# Friction at N = 40, on top of config/friction.yaml (N = 10 and 20), and N = 20, mu = 1 at p2 = 0
# with the billiard flow, for a SLURM cluster. Plan
# it, then run it (set your account and partition in profiles/slurm first):
#   snakemake -n --profile profiles/slurm --configfile config/friction.yaml config/friction-cluster.yaml
#   snakemake --profile profiles/slurm --configfile config/friction.yaml config/friction-cluster.yaml
# The workflow prints the grid's CPU-hour budget first; every chain is a job. Snakemake replaces
# lists when it merges config files, so these cases have a list of their own, `cluster_cases`,
# and `figures.fig10.N` gains 40 (the frictionless N = 40 cases are the paper grid's). Results go
# to results/, beside the friction grid's, whose finished cases do not run again.
# The caps (max_work, grain or contact updates per chain) come from the work of one sweep at
# N = 40: 3.5e6 under pressure and 6.0e5 at p2 = 0, mu = 0.5 (record friction_setup,
# docs/performance.md). Above tan 30 degrees at p2 = 0 the hull needs linear programs, which ran
# past 20 minutes at N = 40 (budgeted 2500 s; a cluster job gets twice its budget).
# - Under pressure the chains flow as at N = 20, where friction took 5 760-18 432 sweeps a chain
#   against 3 648 without; 40 000 sweeps of about 40 ms cover twice that.
# - At p2 = 0 below tan 30 degrees the reaction exchanges mix, at N = 20 in 30 000-86 000 sweeps
#   a chain; 350 000 of about 3.4 ms allow four times that.
# - At p2 = 0, mu = 1 only the billiard flow mixes the load the top row carries sideways, and its
#   reflections off the sliding contacts grow faster than e^(N/2) (docs/statistics.md). At N = 40 nothing
#   mixes it (the config warns): it runs at the quick cap and is marked NOT CONVERGED. Its hull's
#   smallest interior force falls about 0.4 a layer (1e-8 of the loads at N = 20).
# - N = 20, mu = 1 at p2 = 0 is listed again: this entry replaces friction.yaml's, whose chords stop
#   NOT CONVERGED, and runs the flow (sideways_flow_layers: 20). A flowing sweep took 36 s there
#   (budgeted at 51 s), 3.3e9 of the engine's work (record sideways_reflections). In sweeps the
#   flow mixes about as fast from N = 10 to 16: four chains of 1024 give a bulk ESS of 278, 254,
#   201 and 211 on every grain (records flow_frame_N*_mu1). So eight chains (chains are jobs) of
#   about 1000 sweeps should give 400: a 128-sweep pilot, a 256-sweep floor, and up to 1536
#   sweeps a chain (max_work: the engine's work of that many). By the budget that is up to 24 CPU
#   hours a chain and 190 for the case, by the measured sweep 16 and 135; about 90 if the chains
#   stop near 1000. Each chain is one job that asks for twice its budget, some 48 hours: on a
#   partition with a shorter limit, lower max_sweeps (the case may then miss, and says so).
# - At p2 = 0, mu = 1000, if G spreads twice as wide as at N = 20 (it did from N = 10 to 20), 0.01
#   needs some 400 000 sweeps a chain. The flow over the patches does about 4.5 times the work
#   of N = 20 a sweep (it did 4.5 times N = 10's at N = 20), 1.8e6 updates, some 15 ms: the cap
#   allows about 450 000 (some 2 CPU hours each), an extrapolation, so the case may miss its
#   error target, which its dataset and the findings say.
cluster_cases:
  - {N: 20, p1: 2, p2: 0, F: 1, mu: 1, sideways_flow_layers: 20, chains: 8, burn_in: 128, sweeps: 256,
     batches: 256, max_sweeps: 1536, max_work: 5.0e+12}
  - {N: 40, p1: 2, p2: 0, F: 1, mu: 0.1, max_work: 2.1e+11}
  - {N: 40, p1: 2, p2: 0, F: 1, mu: 0.3, max_work: 2.1e+11}
  - {N: 40, p1: 2, p2: 0, F: 1, mu: 0.5, max_work: 2.1e+11}
  - {N: 40, p1: 2, p2: 0, F: 1, mu: 1}
  - {N: 40, p1: 2, p2: 0, F: 1, mu: 1000, max_work: 8.0e+11}
  - {N: 40, p1: 1, p2: 1, F: 10, mu: 0.1, max_work: 1.4e+11}
  - {N: 40, p1: 1, p2: 1, F: 10, mu: 0.3, max_work: 1.4e+11}
  - {N: 40, p1: 1, p2: 1, F: 10, mu: 0.5, max_work: 1.4e+11}
  - {N: 40, p1: 1, p2: 1, F: 10, mu: 1, max_work: 1.4e+11}
  - {N: 40, p1: 1, p2: 1, F: 10, mu: 1000, max_work: 1.4e+11}

figures:
  fig10: {N: [10, 20, 40]}
