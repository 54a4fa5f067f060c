# A misspelt key of the sweep block.
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
sweep:
  run_per_cell: 10
