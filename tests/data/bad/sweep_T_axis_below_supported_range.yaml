# A sweep T axis with a value below the supported range [1e-6, 1e6]
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
sweep:
  runs_per_cell: 10
  grid:
    T: [1, 1.0e-100]
