# a matched disturbance has m = 1 component
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
disturbance:
  kind: sinusoid
  matched: true
  amplitude: [1.0, 2.0]
  frequency: 5.0
