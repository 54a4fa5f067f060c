# at least one initial state
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states: []
