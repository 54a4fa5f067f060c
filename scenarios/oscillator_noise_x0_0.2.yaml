# Reproduces: Polyakov & Krstic, Numerical Example (delay-free case), Fig. "The case of noised
# measurements for x0 = (0.2 0)^T" (fig:noise_02): u_ct (eq. PT_hom_control_robust) fed with
# x_hat = x + eta, eta uniformly distributed in [-0.01, 0.01], with the paper's gains.
# Paper's claim: exact convergence is lost (ISS-like estimate eq. ISS_like_estimate) and "the
# smaller initial state x0, the less sensitive closed-loop system with respect to measurement
# noises": the residual here is expected to be smaller than in oscillator_noise_x0_0.7.
name: oscillator_noise_x0_0.2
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
