# Settling-time accuracy study (attitude: three double integrators, A = [[0, I], [0, 0]], B = [[0], [I]], n = 6, m = 3, T = 10, the engine's design): |t_s - T|/T and the per-run error estimate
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
# `ptsim sweep -j2`, 432 runs, CPU time): 7.7 s.
name: accuracy_study_attitude
plant:
  A: [[0, 0, 0, 1, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, 0, 1],
      [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]]
  B: [[0, 0, 0], [0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]
  state_names: [angle 1, angle 2, angle 3, rate 1, rate 2, rate 3]
  input_names: [torque 1, torque 2, torque 3]
T: 10.0
initial_states:
  - [0.1, -0.05, 0.2, 0, 0.01, 0.02]
controller:
  kind: ct
horizon: 20.0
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
