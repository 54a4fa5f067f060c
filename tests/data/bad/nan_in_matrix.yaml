# a NaN entry in A
plant:
  A: [[0, .nan], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
