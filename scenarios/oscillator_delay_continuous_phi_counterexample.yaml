# Reproduces: Polyakov & Krstic, the remark after Theorem thm:PT_predictor: with a non-zero
# initial control phi no feedback gives one settling time for every x0 != 0. Here phi = 0.5 on
# [-tau, 0), tau = 0.5, the oscillator and the paper's gains as in oscillator_nominal.yaml, and the
# paper's two initial states:
#   x0* = -e^{-A tau} int_{-tau}^0 e^{-A theta} B phi dtheta = (0.0612087..., -0.2397127...)
#       (for the oscillator int_{-tau}^0 e^{-A theta} B dtheta = (1 - cos tau, sin tau)^T), which
#       gives y0 = 0, hence x(tau) = 0 and x = 0 from then on: settling time tau = 0.5;
#   2 x0*, which gives y0 = e^{A tau} x0* != 0, x(tau) = y0 != 0: settling time T + tau = 1.5.
# Two non-zero initial states, two settling times (0.5 and 1.5).
name: oscillator_delay_continuous_phi_counterexample
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0
design:
  K0: [[1, 0]]
  Gd: [[2, 0], [0, 1]]
  X: [[1, -2], [-2, 5.5]]
  K: [[-5.5, -3]]
controller:
  kind: ct
delay:
  tau: 0.5
  initial_control:
    kind: constant
    value: [0.5]
initial_states:
  - [0.06120871905481366, -0.2397127693021015]
  - [0.12241743810962732, -0.479425538604203]
horizon: 2.5
output:
  sample_period: 0.001
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
seed: 1
