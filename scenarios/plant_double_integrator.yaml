# Plant library: the double integrator q'' = u (n = 2, m = 1), the simplest plant that is not the
# paper's oscillator: A is nilpotent, so every motion is the feedback's. Shows the engine's own
# design (no design: block; Theorem 1, parts 1-2) keeping the prescribed time T = 1 from
# x0 = (1, 0), and the state's components vanishing at the powers of G_d's eigenvalues near T
# (output.sampling log_to_T: samples dense in T - t; `ptsim plot` draws them against T - t).
# No names are given: figures label the state x_1, x_2 and the input u_1.
# ptsim run: one run; ptsim sweep: 2 prescribed times x 4 random x0 (the sweep block).
name: plant_double_integrator
plant:
  A: [[0, 1], [0, 0]]
  B: [[0], [1]]
T: 1.0
controller:
  kind: ct
initial_states:
  - [1, 0]
horizon: 2.0
output:
  sample_period: 0.001
  sampling: log_to_T
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
seed: 1
sweep:
  runs_per_cell: 4
  initial_state:
    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0e2}
  grid:
    T: [0.5, 1.0]
