# Reproduces: Polyakov & Krstic, Numerical Example, "Prescribed-time stabilization of the input
# delay system", Fig. "Stabilization at the prescribed-time T = 1.5 for x0 = (0.2 0)^T and the
# input delay tau = 0.5" (fig:delay_nominal_02): the predictor feedback (eqs. predictor,
# PT_hom_control_y) implemented, as in the paper, with the consistent discretization at
# h = 0.01 and the exact sampled predictor sum (N = tau/h = 50 held samples), phi = 0.
# Paper's claim (Theorem thm:PT_predictor): x reaches 0 at exactly T + tau = 1.5.
name: oscillator_delay_nominal_x0_0.2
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
delay:
  tau: 0.5
sampling:
  scheme: consistent
  period: 0.01
horizon: 2.5
seed: 1
