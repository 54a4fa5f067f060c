# ||x0|| above the supported range [1e-150, 1e150]: each entry is allowed, the norm is not
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [1.0e150, 1.0e150]
