# Reproduces: Polyakov & Krstic, Numerical Example: the delay-free experiment of oscillator_noise_x0_0.2.yaml with sampled-data control: zero-order
# hold at h = 0.01 and the consistent discretization (the paper's numerical setting).
name: oscillator_sampled_noise_x0_0.2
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
noise:
  kind: random
  amplitude: 0.01      # eta_i uniform in [-0.01, 0.01], per component
  period: 0.01         # a new value every 0.01 time units (the paper's sampling period h)
  distribution: uniform
horizon: 2.0
seed: 1
sampling:
  scheme: consistent
  period: 0.01
