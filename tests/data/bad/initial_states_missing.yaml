# initial_states is required
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0
