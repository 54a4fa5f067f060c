# an initial control without a delay
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1
initial_states:
  - [0.2, 0]
delay:
  tau: 0
  initial_control:
    kind: constant
    value: [1]
