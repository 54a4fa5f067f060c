# Reproduces: Polyakov & Krstic, Numerical Example (delay-free case), the matched additive
# disturbance B sin(5t) for x0 = (0.7 0)^T (as fig:pert_matched_07) under the fixed-time
# feedback u_fxt (eq. FxT_hom_control), the paper's gains.
# Paper's claim: "The fixed-time stabilizer rejects the considered matched perturbation for all
# initial conditions": the state is expected to reach zero in finite time (Theorem
# thm:FxT_hom_control: settling by rho T / (rho - 1) when ||B gamma|| <= max{1, ||x0||} *
# lambda_min(...) / (2 rho T); unperturbed, the settling time would be T ||x0||_d for ||x0|| <= 1).
name: oscillator_matched_fxt_x0_0.7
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
  kind: fxt
initial_states:
  - [0.7, 0]
disturbance:
  kind: sinusoid
  matched: true        # q2 = B gamma(t), gamma(t) = 1.0 sin(5 t + 0)
  amplitude: 1.0
  frequency: 5.0       # rad per time unit
  phase: 0.0
horizon: 2.0
output:
  # dense toward T (geometric in T - t down to 1e-12 T, plus the arrival instant), so that the
  # plot's near-T panels show the approach, the rates and the rotation of u
  sampling: log_to_T
seed: 1
