# A noise-amplitude axis without a noise block to scale.
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
sweep:
  runs_per_cell: 10
  grid:
    noise_amplitude: [0, 1.0e-3]
