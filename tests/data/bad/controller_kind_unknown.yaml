# no such feedback
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
controller:
  kind: sliding
initial_states:
  - [0.2, 0]
