# Reproduces: Polyakov & Krstic, Numerical Example (delay-free case), Fig. "The case of matched
# additive disturbance B sin(5t) for x0 = (0.2 0)^T" (fig:pert_matched_02): the robust
# prescribed-time feedback u_ct (eq. PT_hom_control_robust), with the paper's gains
# K0 = (1 0), G_d = diag(2, 1), X = [[1, -2], [-2, 5.5]], K = (-5.5 -3).
# Paper's claim: "such a perturbation cannot be rejected by the prescribed-time controller if the
# initial state is too small": for x0 = 0.2 the state is not expected to reach zero (u_ct rejects
# matched perturbations only up to a magnitude proportional to ||x0||, eq. pt_gamma).
name: oscillator_matched_ct_x0_0.2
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
