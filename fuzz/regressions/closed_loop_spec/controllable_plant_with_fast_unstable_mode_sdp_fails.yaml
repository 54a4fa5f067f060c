# Controllable (B = e2, A(1,2) != 0), so Theorem 1 has a solution, but the design's SDP fails
# at every time scale (CSDP status 2, "dual infeasible") and closed_loop_spec lets the
# std::runtime_error through although its header promises a math::InputError. Works up to
# A(1,1) = 5000; fails from about 7000 (fuzz/README.md, known finding 4).
plant:
  A: [[7000, 1], [-1, 6]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
