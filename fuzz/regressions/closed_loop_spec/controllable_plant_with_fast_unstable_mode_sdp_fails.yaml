# Controllable (B = e2, A(1,2) != 0), so Theorem 1 has a solution, but the design's SDP fails at
# every time scale (CSDP status 2, "dual infeasible"); A(1,1) = 5000 still works, about 7000 not.
# closed_loop_spec.hpp documents this solver failure as a std::runtime_error (exit code 1), the one
# runtime_error the target accepts (fuzz/README.md, finding 5).
plant:
  A: [[7000, 1], [-1, 6]]
  B: [[0], [1]]
initial_states:
  - [0.2, 0]
