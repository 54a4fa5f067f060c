# the hold period of a random signal must be > 0
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
noise:
  kind: random
  amplitude: 0.01
  period: 0.0
