# an entry of A beyond the sanity bound 1e150
plant:
  A: [[0, 1.0e200], [-1, 0]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
