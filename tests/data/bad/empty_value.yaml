# T given without a value
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T:
initial_states:
  - [0.2, 0]
