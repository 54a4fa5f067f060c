# a gain is only allowed with kind linear
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
controller:
  kind: ct
  gain: [[-1, -2]]
initial_states:
  - [0.2, 0]
