# 'horizn' is a misspelling of 'horizon'
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
horizn: 2.0
