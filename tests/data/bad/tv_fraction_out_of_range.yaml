# tv_freeze_fraction must be in (0, 1)
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
controller:
  kind: tv
  tv_freeze_fraction: 1.5
initial_states:
  - [0.2, 0]
