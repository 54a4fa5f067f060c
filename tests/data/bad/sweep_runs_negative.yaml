# A sweep with a negative number of runs per cell.
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
sweep:
  runs_per_cell: -5
