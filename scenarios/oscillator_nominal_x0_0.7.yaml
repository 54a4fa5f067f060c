# Reproduces: Polyakov & Krstic, Numerical Example, delay-free case, Fig. "Stabilization at the
# prescribed-time T = 1 for x0 = (0.7 0)^T" (fig:nominal_07).
# The harmonic oscillator under u_ct (eq. PT_hom_control_robust), with the paper's gains
# (oscillator_design_computed.yaml uses the gains ptsim computes by Theorem 1 instead).
# Paper's claim: the settling time is T = 1 independently of the initial state.
name: oscillator_nominal_x0_0.7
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
horizon: 2.0
output:
  # dense toward T (geometric in T - t down to 1e-12 T, plus the arrival instant), so that the
  # plot's near-T panels show the approach, the rates and the rotation of u
  sampling: log_to_T
seed: 1
