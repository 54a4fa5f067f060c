# one control value per sample time
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1
initial_states:
  - [0.2, 0]
delay:
  tau: 0.5
  initial_control:
    kind: samples
    times: [-0.5, -0.25]
    values: [[1]]
