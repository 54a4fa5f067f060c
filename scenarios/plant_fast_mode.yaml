# Plant library: a plant with a fast unstable mode, A = [[7000, 1], [-1, 6]], B = [[0], [1]]
# (n = 2, m = 1; open-loop eigenvalues about 7000 and 6: the input acts on the fast mode only
# through the weak coupling A[0][1] = 1).
# Shows what the engine does with a plant it cannot yet simulate: the design is certified
# (settling-rate error 2.6e-12, cond P_T 1.2e9), but the run stops at the step cap at t ~ 0.3 T
# (max|u| ~ 1e6), so `ptsim run` exits 1 with the run file and the run's message "max_steps (...)
# reached" (scenarios/README.md, plant library). The CTest entry expects that failure: it flips
# to a settling check once the simulator handles this plant.
# ptsim run: one run; ptsim sweep: 2 prescribed times x 4 random x0 (the sweep block).
name: plant_fast_mode
plant:
  A: [[7000, 1], [-1, 6]]
  B: [[0], [1]]
T: 1.0
controller:
  kind: ct
initial_states:
  - [1.0e-3, 1]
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
