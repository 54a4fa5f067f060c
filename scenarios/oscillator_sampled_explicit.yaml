# Reproduces: Polyakov & Krstic, Numerical Example (delay-free, nominal): the sampled experiment of oscillator_sampled_consistent.yaml with the explicit
# discretization (hold u_ct(x_k)): the contrast the consistent scheme is for. Claim: the explicit
# scheme stalls in an O(h ||x0||) neighbourhood of the origin (chattering), it never settles.
name: oscillator_sampled_explicit
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0
design:               # the paper's gains (Numerical Example), as in its figures
  K0: [[1, 0]]
  Gd: [[2, 0], [0, 1]]
  X: [[1, -2], [-2, 5.5]]
  K: [[-5.5, -3]]
controller:
  kind: ct
initial_states:
  - [0.2, 0]
  - [0.7, 0]
  - [-3.0, 4.0]
  - [1.0e5, 0]
sampling:
  scheme: explicit
  period: 0.01
horizon: 1.5
seed: 1
