# the continuous scheme has no period
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1
initial_states:
  - [0.2, 0]
sampling:
  scheme: continuous
  period: 0.01
