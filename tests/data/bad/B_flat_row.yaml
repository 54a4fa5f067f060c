# [0, 1] is a 1x2 row; B for m = 1 is the column [[0], [1]]
plant:
  A: [[0, 1], [-1, 0]]
  B: [0, 1]
initial_states:
  - [0.2, 0]
