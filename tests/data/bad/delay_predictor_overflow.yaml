# The fast-mode plant (open-loop eigenvalue 7000) with an input delay tau = 0.25: the predictor's
# e^{A tau} grows by e^{1750}, beyond double precision (tau must be below 0.1014).
plant:
  A: [[7000, 1], [-1, 6]]
  B: [[0], [1]]
initial_states:
  - [1.0e-3, 1]
delay:
  tau: 0.25
horizon: 2.5
