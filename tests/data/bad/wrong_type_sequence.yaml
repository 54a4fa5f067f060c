# T must be a number, not a list
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: [1.0]
initial_states:
  - [0.2, 0]
