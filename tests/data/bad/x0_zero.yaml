# x0 = 0 is rejected (the zero solution is trivial)
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
  - [0, 0]
