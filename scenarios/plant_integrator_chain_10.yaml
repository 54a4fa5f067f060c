# Plant library: the integrator chain of length n = 10 (x_i' = x_(i+1), x_10' = u), the hardest
# chain of the library: the dilation's generator G_d = diag(10, ..., 1) spreads the components'
# rates over ten powers of T - t, and the design's P_T is graded accordingly.
# Shows the engine at the edge of double precision: cond P_T is 1.2e8 in the simulator's
# coordinates (1.4e18 in x), and P_T rounded to nearest would miss the settling-rate tolerance
# (3.1e-9); rounded for the settling rate (engine/design/lyapunov_rounding.hpp) the design is
# certified (2.9e-11) and the run settles at T (measured t_s - T = -6.3e-12); its loop turns at
# 340 rad per T and the input peaks at ~3e12 from x0 = e_1 (ten powers of 1/T).
# ptsim run: one run from x0 = e_1; ptsim sweep: 2 prescribed times x 4 random x0.
name: plant_integrator_chain_10
plant:
  A: [[0, 1, 0, 0, 0, 0, 0, 0, 0, 0],
     [0, 0, 1, 0, 0, 0, 0, 0, 0, 0],
     [0, 0, 0, 1, 0, 0, 0, 0, 0, 0],
     [0, 0, 0, 0, 1, 0, 0, 0, 0, 0],
     [0, 0, 0, 0, 0, 1, 0, 0, 0, 0],
     [0, 0, 0, 0, 0, 0, 1, 0, 0, 0],
     [0, 0, 0, 0, 0, 0, 0, 1, 0, 0],
     [0, 0, 0, 0, 0, 0, 0, 0, 1, 0],
     [0, 0, 0, 0, 0, 0, 0, 0, 0, 1],
     [0, 0, 0, 0, 0, 0, 0, 0, 0, 0]]
  B: [[0], [0], [0], [0], [0], [0], [0], [0], [0], [1]]
T: 1.0
controller:
  kind: ct
initial_states:
  - [1, 0, 0, 0, 0, 0, 0, 0, 0, 0]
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
