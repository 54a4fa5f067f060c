# a sinusoid needs an amplitude
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
disturbance:
  kind: sinusoid
  frequency: 5.0
