# distributions are uniform or gaussian
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
noise:
  kind: random
  amplitude: 0.01
  distribution: normal
