# the relative tolerance must be in (0, 1)
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
integrator:
  rtol: 0
