# integer fields take integer literals
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
integrator:
  max_steps: 2.0e5
