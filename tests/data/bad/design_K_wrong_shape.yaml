# K must be m x n = 1x2
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
design:
  K0: [[1, 0]]
  Gd: [[2, 0], [0, 1]]
  X: [[1, -2], [-2, 5.5]]
  K: [[-5.5, -3, 0]]
initial_states:
  - [0.2, 0]
