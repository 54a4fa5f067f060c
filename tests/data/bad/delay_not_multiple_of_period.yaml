# the sampled predictor needs tau = N h
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1
initial_states:
  - [0.2, 0]
delay:
  tau: 0.505
sampling:
  scheme: consistent
  period: 0.01
