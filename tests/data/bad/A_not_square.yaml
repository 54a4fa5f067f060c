# A must be n x n
plant:
  A: [[0, 1, 0], [-1, 0, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
