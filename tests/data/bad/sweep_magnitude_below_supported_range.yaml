# A sweep whose ||x0|| magnitude bound lies below the supported range [1e-150, 1e150]
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
sweep:
  runs_per_cell: 10
  initial_state:
    magnitude:
      kind: log_uniform
      min: 1.0e-170
      max: 1
