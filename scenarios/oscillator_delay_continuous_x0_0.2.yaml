# Reproduces: Polyakov & Krstic, Section "Predictor-based stabilization of input delay LTI plant",
# Theorem thm:PT_predictor, in continuous time: the harmonic oscillator with an input delay,
#   x' = A x + B u(t - tau),  tau = 0.5,  u = 0 on [-tau, 0) (phi = 0, eq. initial_condition),
# under the predictor feedback u(t) in u_ct(y(t), y0) (eqs. predictor, PT_hom_control_y) with the
# paper's gains, as in oscillator_nominal.yaml:
#   K0 = (1 0), G_d = diag(2, 1), X = [[1, -2], [-2, 5.5]], K = (-5.5 -3), T = 1.
# Paper's claim: x(t) = 0 for all t >= T + tau = 1.5 and x(t) != 0 before, whatever x0 != 0; the
# predictor is the future state, y(t) = x(t + tau) (the file's runs/0/y beside runs/0/x).
# The paper's figures (fig:delay_*) use the sampled predictor, h = 0.01 (scheme consistent); this
# is the continuous-time counterpart, expected settling time T + tau = 1.5 up to the reported bound.
name: oscillator_delay_continuous_x0_0.2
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
initial_states:
  - [0.2, 0]
horizon: 2.5
output:
  sample_period: 0.001
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
seed: 1
