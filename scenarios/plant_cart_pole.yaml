# Plant library: the cart-pole linearised about upright (n = 4, m = 1, open-loop unstable: the
# pole falls at the rate sqrt((M + m) g / (M l)) = 4.65/s). The model of the landing_samples
# table (scenarios/README.md): cart M = 1 kg, pole m = 0.1 kg of length l = 0.5 m, g = 9.81 m/s^2,
# states (cart position, cart velocity, pole angle, pole rate), input the force on the cart:
#   x'' = -(m g / M) theta + F / M,   theta'' = ((M + m) g / (M l)) theta - F / (M l).
# Shows the engine's own design balancing the pole and bringing the cart back in exactly T = 1 s
# from x0 = (0.1 m, 0, 0.2 rad, 0), continuous u_ct (its max |u| is the 35 N of the README table);
# names and units label the figures.
# ptsim run: one run; ptsim sweep: 2 prescribed times x 4 random x0 (the sweep block).
name: plant_cart_pole
plant:
  A: [[0, 1, 0, 0], [0, 0, -0.981, 0], [0, 0, 0, 1], [0, 0, 21.582, 0]]
  B: [[0], [1], [0], [-2]]
  state_names: [cart position, cart velocity, pole angle, pole rate]
  state_units: [m, m/s, rad, rad/s]
  input_names: [force on the cart]
  input_units: [N]
T: 1.0
controller:
  kind: ct
initial_states:
  - [0.1, 0, 0.2, 0]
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
