# Plant library: a DC motor positioning a load (n = 3, m = 1), with physical units. States: shaft
# angle theta (rad), speed omega (rad/s), armature current i (A); input: the armature voltage V (V).
# Rotor inertia J = 0.01 kg m^2, viscous friction b = 0.1 N m s, motor constant K = 0.01 N m/A
# (= V s/rad), armature resistance R = 1 ohm, inductance L = 0.5 H:
#   theta' = omega,  omega' = (-b omega + K i) / J,  i' = (-K omega - R i + V) / L.
# Shows the engine's own design on a plant with physical units and a damped (stable) open loop:
# the shaft is turned back by 1 rad and stopped, current zero, in exactly T = 1 s; the figures
# carry the names and units.
# ptsim run: one run; ptsim sweep: 2 prescribed times x 4 random x0 (the sweep block).
name: plant_dc_motor
plant:
  A: [[0, 1, 0], [0, -10, 1], [0, -0.02, -2]]
  B: [[0], [0], [2]]
  state_names: [shaft angle theta, speed omega, current i]
  state_units: [rad, rad/s, A]
  input_names: [armature voltage V]
  input_units: [V]
T: 1.0
controller:
  kind: ct
initial_states:
  - [1, 0, 0]
horizon: 2.0
output:
  sample_period: 0.001
  sampling: log_to_T
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
seed: 1
sweep:
  runs_per_cell: 4
  initial_state:
    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0e2}
  grid:
    T: [0.5, 1.0]
