# an input delay must be >= 0
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1
initial_states:
  - [0.2, 0]
delay:
  tau: -0.5
