# a design block needs all four gains (X is missing)
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
design:
  K0: [[1, 0]]
  Gd: [[2, 0], [0, 1]]
  K: [[-5.5, -3]]
initial_states:
  - [0.2, 0]
