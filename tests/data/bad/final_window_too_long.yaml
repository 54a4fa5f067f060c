# the final window must fit in the horizon
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
horizon: 2.0
output:
  final_window: 3.0
