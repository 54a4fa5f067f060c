# A controller axis with an unknown controller.
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
sweep:
  runs_per_cell: 10
  grid:
    controller: [ct, sliding]
