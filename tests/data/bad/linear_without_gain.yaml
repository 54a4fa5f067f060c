# kind linear needs controller.gain
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
controller:
  kind: linear
initial_states:
  - [0.2, 0]
