# Reproduces: Polyakov & Krstic, Numerical Example, delay-free case, the remark "The simulations
# have been done for various initial conditions up to ||x0|| = 10^5. The settling time remains
# equal to 1": u_ct (eq. PT_hom_control_robust) with the paper's printed gains, from initial states
# in eight directions and magnitudes from 1e-3 to 1e5.
# Paper's claim: the settling time is T = 1 for every initial state.
name: oscillator_nominal_many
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
  - [0.7, 0]
  - [0, 1]
  - [-1, 0]
  - [0, -1]
  - [0.7071067811865476, 0.7071067811865476]
  - [-0.7071067811865476, 0.7071067811865476]
  - [1.0e-3, 0]
  - [0, 1.0e-2]
  - [10, -10]
  - [1.0e3, 0]
  - [0, 1.0e4]
  - [1.0e5, 0]
  - [-7.0e4, 7.0e4]
horizon: 2.0
output:
  keep_samples: false   # statistics only
seed: 1
