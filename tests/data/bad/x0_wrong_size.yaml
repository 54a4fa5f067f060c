# x0 must have n = 2 entries
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0, 1]
