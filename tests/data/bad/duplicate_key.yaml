# T given twice
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0
initial_states:
  - [0.2, 0]
T: 2.0
