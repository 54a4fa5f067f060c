# Plant library: spacecraft attitude, small angles about rest with a momentum wheel (n = 6,
# m = 3). States: roll, pitch, yaw angles phi, theta, psi (rad) and body rates p, q, r (rad/s);
# inputs: the torques about the three body axes (N m). Inertia J = diag(10, 20, 25) kg m^2 and a
# wheel momentum h = 10 N m s along the yaw axis, which couples roll and pitch (gyroscopic
# nutation: J w' = -w x h + tau, so p' = -(h / J_x) q, q' = (h / J_y) p):
#   angles' = rates,  p' = -q + tau_x/10,  q' = 0.5 p + tau_y/20,  r' = tau_z/25.
# Shows a multi-input plant (three input blocks of the design's staircase) under the engine's own
# design, every axis at rest in exactly T = 1 s from a 0.1 rad roll, -0.05 rad pitch error and
# a yaw rate of 0.02 rad/s.
# ptsim run: one run; ptsim sweep: 2 prescribed times x 4 random x0 (the sweep block).
name: plant_spacecraft_attitude
plant:
  A: [[0, 0, 0, 1, 0, 0],
      [0, 0, 0, 0, 1, 0],
      [0, 0, 0, 0, 0, 1],
      [0, 0, 0, 0, -1, 0],
      [0, 0, 0, 0.5, 0, 0],
      [0, 0, 0, 0, 0, 0]]
  B: [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0.1, 0, 0], [0, 0.05, 0], [0, 0, 0.04]]
  state_names: [roll phi, pitch theta, yaw psi, roll rate p, pitch rate q, yaw rate r]
  state_units: [rad, rad, rad, rad/s, rad/s, rad/s]
  input_names: [roll torque, pitch torque, yaw torque]
  input_units: [N m, N m, N m]
T: 1.0
controller:
  kind: ct
initial_states:
  - [0.1, -0.05, 0, 0, 0, 0.02]
horizon: 2.0
output:
  sample_period: 0.001
  sampling: log_to_T
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
seed: 1
sweep:
  runs_per_cell: 4
  initial_state:
    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0}
  grid:
    T: [0.5, 1.0]
