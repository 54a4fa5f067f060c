# landing_samples is an option of the consistent scheme only
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1
initial_states:
  - [0.2, 0]
sampling:
  scheme: explicit
  period: 0.01
  landing_samples: 4
