# a boolean is true or false, not a string
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
output:
  keep_samples: "yes"
