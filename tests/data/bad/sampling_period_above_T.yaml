# a sampling period longer than T cannot realise the prescribed time
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1
initial_states:
  - [0.2, 0]
sampling:
  scheme: explicit
  period: 1.5
