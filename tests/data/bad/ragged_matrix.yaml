# the rows of A have different lengths
plant:
  A: [[0, 1], [-1, 0, 2]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
