# Plant library: a stiff plant, open-loop eigenvalues 0, -1 and -1000 (three decades apart): a
# mass with viscous damping (time constant 1 s) driven through a fast actuator (time constant
# 1 ms). States: position (m), velocity (m/s), actuator force per unit mass (m/s^2); input: the
# actuator command (m/s^2):
#   position' = velocity,  velocity' = -velocity + a,  a' = 1000 (u - a).
# Shows the engine's design and the polar integration on a plant whose fastest mode is 1000 times
# its slowest: the run must still arrive at exactly T = 1 from x0 = (1, 0, 0). BDF (the stiff
# method of CVODE) is used, as a stiff plant asks for.
# ptsim run: one run; ptsim sweep: 2 prescribed times x 4 random x0 (the sweep block).
name: plant_stiff
plant:
  A: [[0, 1, 0], [0, -1, 1], [0, 0, -1000]]
  B: [[0], [0], [1000]]
  state_names: [position, velocity, actuator force a]
  state_units: [m, m/s, m/s^2]
  input_names: [actuator command u]
  input_units: [m/s^2]
T: 1.0
controller:
  kind: ct
initial_states:
  - [1, 0, 0]
integrator:
  method: bdf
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
