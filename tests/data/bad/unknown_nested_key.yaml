# 'rtoll' is a misspelling of 'rtol'
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
integrator:
  method: bdf
  rtoll: 1.0e-10
