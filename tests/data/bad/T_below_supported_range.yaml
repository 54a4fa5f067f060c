# T far below the supported range [1e-6, 1e6]: the design would produce NaN gains
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0e-77
initial_states:
  - [0.2, 0]
