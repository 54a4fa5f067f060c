# Reproduces: Polyakov & Krstic, Numerical Example, Fig. "The case of matched additive
# disturbance B sin(5t) for x0 = (0.2 0)^T and the input delay tau = 0.5"
# (fig:delay_pert_matched_02): the sampled predictor feedback as in
# oscillator_delay_nominal_x0_0.2.yaml under q2 = B sin(5 t).
# Paper's claim: the matched perturbation becomes the unmatched e^{A tau} B sin(5t) for the
# predictor (eq. system_y_pert), so it cannot be rejected: no settling, only ISS (a bounded residual).
name: oscillator_delay_matched_x0_0.2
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
disturbance:
  kind: sinusoid
  matched: true        # q2 = B sin(5 t)
  amplitude: 1.0
  frequency: 5.0
delay:
  tau: 0.5
sampling:
  scheme: consistent
  period: 0.01
horizon: 2.5
seed: 1
