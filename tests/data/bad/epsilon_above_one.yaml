# epsilons must be in (0, 1]
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
output:
  epsilons: [1.0e-3, 2.0]
