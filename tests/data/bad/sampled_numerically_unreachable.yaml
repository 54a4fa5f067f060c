# Four integrators sampled at h = 1e-4: reachable in exact arithmetic for every h, but the 4-step
# reachability matrix is conditioned ~1e-12, below the consistent scheme's rank test (1e-10).
plant:
  A: [[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]]
  B: [[0], [0], [0], [1]]
initial_states:
  - [1, 0, 0, 0]
sampling:
  scheme: consistent
  period: 1.0e-4
