# Reproduces: Polyakov & Krstic, Numerical Example, delay-free nominal case (fig:nominal_02):
# the paper's oscillator and x0 = (0.2, 0) as in oscillator_nominal.yaml, but with the gains
# computed by ptsim from (A, B, T) (Theorem 1, parts 1-2: staircase least squares and the CSDP
# solution of eq. LMI_Rn; see `ptsim design --A "0 1; -1 0" --B "0; 1" --T 1`), not the paper's.
# Expected: K0 = (1 0), G_d = diag(2, 1) as in the paper, a different (X, K), and again the
# settling time T = 1.
name: oscillator_design_computed
plant:
  A: [[0, 1], [-1, 0]]
  B: [[0], [1]]
T: 1.0
controller:
  kind: ct
initial_states:
  - [0.2, 0]
horizon: 2.0
output:
  sample_period: 0.001
  epsilons: [1.0e-3, 1.0e-6, 1.0e-9]
seed: 1
