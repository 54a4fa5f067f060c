# Reproduces: Polyakov & Krstic, Numerical Example, delay-free case, Fig. "Stabilization at the
# prescribed-time T = 1 for x0 = (0.2 0)^T" (fig:nominal_02).
# The harmonic oscillator x' = A x + B u under the robust prescribed-time feedback u_ct
# (eq. PT_hom_control_robust) with the paper's gains (given, not computed):
#   K0 = (1 0), G_d = diag(2, 1), X = [[1, -2], [-2, 5.5]], K = (-5.5 -3), T = 1.
# Paper's claim: the state reaches zero (to machine precision, ~1e-16) at t = 1 (1.01 with the
# paper's sampled implementation, h = 0.01), whatever the initial state (tested up to ||x0|| = 1e5).
# Here (continuous time, no sampling) the expected settling time is T = 1 up to the reported bound.
name: oscillator_nominal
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
initial_states:
  - [0.2, 0]
horizon: 2.0
output:
  sample_period: 0.001
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
seed: 1
