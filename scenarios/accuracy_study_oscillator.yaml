# Settling-time accuracy study (the paper's oscillator, n = 2, m = 1, T = 1, the paper's gains): |t_s - T|/T and the per-run error estimate
# (settling_time_error_estimate, README "Accuracy of the settling time") against the integrator's
# rtol in the continuous cells and against the sampling period h in the sampled cells (explicit
# hold: the ε = 1e-3 settling time, since the held u_ct never reaches the origin; consistent:
# t_s itself). One of three such files (accuracy_study_*.yaml): bash tools/make_results runs them
# (ptsim sweep) and tools/accuracy_study.py draws results/figures/accuracy_study.png and the table
# of results/README.md, "Settling-time accuracy". The tolerances are the scenario's own (atol
# stays at integrator.atol's default 1e-13 in every cell), so the numbers are those of a user's
# `ptsim run` at that rtol.
# The grid is a full product: a continuous cell ignores h and a sampled cell advances the plant
# exactly between instants (zero-order hold: rtol does not act), so the three h cells of one rtol
# (continuous) and the eight rtol cells of one h (sampled) are further samples of one setting
# (other x0): tools/accuracy_study.py pools them (18 and 48 runs). Cost (measured,
# `ptsim sweep -j2`, 432 runs, CPU time): 0.8 s.
name: accuracy_study_oscillator
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0
design:
  K0: [[1, 0]]
  Gd: [[2, 0], [0, 1]]
  X: [[1, -2], [-2, 5.5]]
  K: [[-5.5, -3]]
initial_states:
  - [0.2, 0]
controller:
  kind: ct
horizon: 2.0
output:
  epsilons: [1.0e-3]
integrator:
  error_estimate: true
seed: 13
sweep:
  runs_per_cell: 6
  initial_state:
    magnitude: {kind: log_uniform, min: 1.0e-3, max: 1.0e3}
  grid:
    sampling_scheme: [continuous, explicit, consistent]
    sampling_period: [0.1, 0.01, 0.001]
    rtol: [1.0e-6, 1.0e-7, 1.0e-8, 1.0e-9, 1.0e-10, 1.0e-11, 1.0e-12, 1.0e-13]
