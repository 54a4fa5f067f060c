# ||x0|| below the supported range [1e-150, 1e150] (1e-162 was reported settled at 0.928)
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
  - [1.0e-162, 0]
