# Plant library: the triple integrator q''' = u (n = 3, m = 1; controllability index 3). Shows the
# engine's own design (no design: block) keeping T = 1 from x0 = (1, -0.5, 0.3) with three
# distinct rates near T: the components vanish like (T - t)^3, (T - t)^2 and (T - t) (the
# eigenvalues 3, 2, 1 of G_d; output.sampling log_to_T puts 20 samples per decade of T - t).
# No names are given: figures label the state x_1..x_3.
# ptsim run: one run; ptsim sweep: 2 prescribed times x 4 random x0 (the sweep block).
name: plant_triple_integrator
plant:
  A: [[0, 1, 0], [0, 0, 1], [0, 0, 0]]
  B: [[0], [0], [1]]
T: 1.0
controller:
  kind: ct
initial_states:
  - [1, -0.5, 0.3]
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
