# the initial control must cover [-tau, 0)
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
    times: [-0.4, -0.2]
    values: [[1], [2]]
