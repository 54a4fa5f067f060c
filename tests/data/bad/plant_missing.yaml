# the plant is required
T: 1.0
initial_states:
  - [0.2, 0]
