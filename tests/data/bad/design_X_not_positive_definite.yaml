# X must be symmetric positive definite
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
design:
  K0: [[1, 0]]
  Gd: [[2, 0], [0, 1]]
  X: [[1, 2], [2, 1]]
  K: [[-5.5, -3]]
initial_states:
  - [0.2, 0]
