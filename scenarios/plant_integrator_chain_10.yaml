# Plant library: the integrator chain of length n = 10 (x_i' = x_(i+1), x_10' = u), the hardest
# chain of the library: the dilation's generator G_d = diag(10, ..., 1) spreads the components'
# rates over ten powers of T - t, and the design's P_T is graded accordingly.
# Shows what the engine does with a plant its design cannot yet certify: today the computed gains
# fail their certificate (lambda_min_X slightly below 0; cond(P_T^-1) about 7e21, far beyond what
# double precision resolves), so `ptsim run` exits 1 with the message
#   "the design failed its certificate: ... achieved settling-rate error ... conditioning ..."
# and writes no file (scenarios/README.md, plant library). The CTest entry expects that failure:
# it flips to a settling check once the design certifies this chain.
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
