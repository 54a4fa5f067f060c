# a quoted "1.0" is a string, not a number
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: "1.0"
initial_states:
  - [0.2, 0]
