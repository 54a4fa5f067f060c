# Reproduces: Polyakov & Krstic, Numerical Example (input delay), text after fig:delay_pert_matched_07:
# the experiment of oscillator_delay_nominal_x0_0.7.yaml under measurement noise on the
# predictor (q1 in eq. closedloop_delay_q), uniform in [-0.01, 0.01] held over 0.01 as in the
# delay-free noise experiment. Paper's claim: "The conclusions about sensitivity with respect to
# measurement noises are the same as in the delay free case": the residual grows with ||x0||.
name: oscillator_delay_noise_x0_0.7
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
  - [0.7, 0]
noise:
  kind: random
  amplitude: 0.01
  period: 0.01
  distribution: uniform
delay:
  tau: 0.5
sampling:
  scheme: consistent
  period: 0.01
horizon: 2.5
seed: 1
