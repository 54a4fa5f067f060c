# Plant library: a plant with a fast unstable mode, A = [[7000, 1], [-1, 6]], B = [[0], [1]]
# (n = 2, m = 1; open-loop eigenvalues about 7000 and 6: the input acts on the fast mode only
# through the weak coupling A[0][1] = 1).
# Shows a plant whose prescribed-time loop must cancel a fast mode, on a time scale (1/7000) far
# from T: at the SDP time scale c = T the closed loop turned at 3.4e4 rad per T and the run stopped
# at the step cap; the engine's design solves the SDP near the plant's own time scale, at one
# where the loop turns slowly enough to be integrated (engine/design/prescribed_time_design.hpp),
# and the run settles at T (scenarios/README.md, plant library).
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
