# A random plant of tools/plant_audit.py (--random-plants 20 --seed 2: rand04_stiff, n = 5,
# m = 1, eigenvalues of A -0.5107, -5.552, -60.37, -656.3, -7135 in random coordinates, ||x0|| = 1) under
# the time-varying baseline without noise or disturbance (tests/simulation/extremes_regression_test.cpp,
# StiffRandomPlant...: the tests set the law and the condition). Its design's tv loop in
# s = -ln(1 - t/T), z' = M z with M = G_d + T (A0 + B K_T), turns at |mu| = 364 per unit s.
name: rand04_stiff
plant:
  A:
  - [6003.167397060131, 284.5309192647387, 2701.6098460168278, -1542.7461220452437, 2142.8005230539957]
  - [-3569.7916218950786, -601.8640482840541, -1552.471211264565, 1014.3355589329817, -1627.2671775674212]
  - [-17903.975300414775, -819.0422271026769, -8111.927129293441, 4563.619529667993, -6330.289099667901]
  - [25909.903116724676, 875.7128905089868, 11771.627833446242, -6540.3273935861425, 8910.95736243099]
  - [4953.637991115961, -135.8100178508776, 2374.2210736361103, -1135.3533418529742, 1393.0644241829075]
  B:
  - [0.8503920899084334]
  - [-0.7792153169495694]
  - [0.09984036646496838]
  - [1.1608077603479092]
  - [1.315500884594423]
T: 1.0
controller: {kind: tv}
initial_states:
- [-0.4131744708255581, -0.004616565871059169, 0.30374591085211505, 0.8183673152192178, 0.25938177075324054]
horizon: 2.0
output: {sample_period: 0.001}
integrator: {error_estimate: false}
