# two states, one name: one name per component of x
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
  state_names: [position]
initial_states:
  - [0.2, 0]
