# 2 / 1e-9 = 2e9 samples
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
horizon: 2.0
output:
  sample_period: 1.0e-9
