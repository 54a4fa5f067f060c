# Reproduces: Polyakov & Krstic, Numerical Example (delay-free case), its qualitative robustness
# claims as Monte Carlo statistics (`ptsim sweep scenarios/robustness_study.yaml -o results/robustness_study.h5`).
# The paper's oscillator and gains (as oscillator_nominal.yaml) under four feedbacks -- u_ct
# (eq. PT_hom_control_robust), u_fxt (eq. FxT_hom_control), the time-varying prescribed-time
# baseline tv and the linear feedback lin = (K0 + K_T) x -- with measurement noise of amplitude
# {0, 1e-4, 1e-3, 1e-2} (uniform, a new value every 0.01 as in the paper) and the matched
# disturbance {0, B sin(5t)}: 4 x 2 x 4 = 32 cells, 1000 random x0 per cell (directions uniform on
# the Euclidean unit circle, ||x0|| log-uniform in [1e-2, 1e2]).
# The paper's qualitative claims, put into numbers by the per-cell statistics:
#  * the static feedback u_ct is less sensitive to measurement noise than the time-varying one
#    (compare final_residual_quantiles of ct and tv along noise_amplitude);
#  * the fixed-time variant u_fxt rejects larger matched disturbances (compare the settled counts
#    of ct and fxt at disturbance_amplitude 1: u_ct rejects B sin(5t) only for ||x0|| large enough).
# Settings for statistics: rtol 1e-9 (settling-time error ~1e-9 T, README); horizon 1.5 and the
# residual sup ||x|| over [1.25, 1.5]; the integrator's default step cap (max_steps 200,000 per
# run: a run that hits it ends as solver_failure with the step limit in its message, counted in
# `failed`, never dropped silently); the tv baseline at its default freeze (tv_freeze_fraction
# 1e-6: the paper's unbounded gain up to t = (1 - 1e-6) T, frozen after it so that the law is
# defined at and after T); no trajectories are kept.
name: robustness_study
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
initial_states:          # ptsim run: one representative run; ptsim sweep draws x0 (sweep.initial_state)
  - [0.2, 0]
disturbance:             # scaled by the grid's disturbance_amplitude (0: none)
  kind: sinusoid
  matched: true
  amplitude: 1.0
  frequency: 5.0
noise:                   # scaled by the grid's noise_amplitude (0: exact measurement)
  kind: random
  amplitude: 0.01
  period: 0.01
  distribution: uniform
integrator:
  rtol: 1.0e-9
horizon: 1.5
output:
  epsilons: [1.0e-2, 1.0e-4, 1.0e-6]
  final_window: 0.25
  keep_samples: false
seed: 2024
sweep:
  runs_per_cell: 1000
  initial_state:
    direction: sphere
    norm: euclidean
    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0e2}
  grid:
    controller: [ct, fxt, tv, lin]
    disturbance_amplitude: [0, 1.0]
    noise_amplitude: [0, 1.0e-4, 1.0e-3, 1.0e-2]
  histogram_bins: 40
