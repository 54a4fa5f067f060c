# Reproduces: Polyakov & Krstic, Numerical Example: the delay-free nominal experiment (fig:nominal_02/07) with sampled-data control, as the paper
# produced its figures: zero-order hold at h = 0.01 and the consistent discretization
# (README: "Sampled-data control"). Claim: the state lands on the origin to machine precision at
# the first sampling instant >= T (here exactly T = 1), for every x0 (norms 1e-2 to 1e5).
name: oscillator_sampled_consistent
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
  scheme: consistent
  period: 0.01
horizon: 1.5
seed: 1
