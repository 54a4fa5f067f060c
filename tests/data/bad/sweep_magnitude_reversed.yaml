# A sweep whose log-uniform magnitude bounds are reversed (min > max).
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
      min: 100
      max: 0.01
