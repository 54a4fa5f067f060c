# T above the supported range [1e-6, 1e6] (5e8 was reported not_settled with exit 0)
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 5.0e8
horizon: 1.0e9
initial_states:
  - [0.2, 0]
