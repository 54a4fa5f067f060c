#pragma once
// An independent reference for noisy runs of the delay-free simulator (issue 12, item 3), shared
// by the fidelity tests of the paper's oscillator (noise_fidelity_test.cpp) and of the plant
// library (noise_fidelity_plants_test.cpp).
//
// The reference rebuilds the run's held noise sequence from its seed (seeds.hpp: the noise of run
// `seed` is the random signal seeded with stream_seed(seed, SeedStream::noise)) and integrates the
// same closed loop,
//     x' = A x + B u(t, x + q1_k),    t in [k h, (k+1) h),   q1_k the k-th held value,
// in a different formulation: the plant's own coordinates and matrices (not the structured xi of
// HomogeneousCoordinates), physical time from t = 0 (no polar coordinates, no regularised time,
// no hand-over, no centring on x_hat = 0, no rescaling), BDF throughout, a fresh CVODE start at
// every jump of q1 (and at the tv law's freeze time), and a tolerance 100 times tighter than the
// run's. The law itself is the engine's (built from the design's gains in plant coordinates):
// what is checked is the integration of the noisy loop (phases, hand-over, restarts that keep
// their step, the measurement-centred physical phase, the switch to BDF), not the formula of u.
// After the tv law's freeze the loop is linear with constant coefficients on each hold and the
// reference solves it in closed form (an eigendecomposition in long double, noise_reference.cpp).
// The reference's own error is bounded by running it at two tolerances (compare_with_reference).
#include <cstdint>
#include <string>

#include "simulation/simulator.hpp"

namespace ptsim::simulation::testing {

struct Reference {
  Matrix x;         // n x samples, at `times`
  long steps = 0;
  bool ok = true;
  std::string failure;  // why not ok: CVODE's message or the step cap
};

// The reference at `times` (sorted, in [0, horizon]), stopping at every jump of the run's noise,
// at every sample time and at `extra_stop` (the tv freeze; NaN: none), with BDF at (rtol, atol),
// and at most `max_steps` steps (then ok = false). in_s (the tv law only): before the freeze
// not BDF but the exact solution per hold in s = -ln(1 - t/T), in the coordinates where G_d is
// diagonal, by an eigendecomposition (long double where rtol < 1e-13, double otherwise, so the
// two tolerances' spread is its rounding). It shares the transformation to (s, z = d(s) x_hat)
// with the engine's tv phase (not its method: no matrix exponential); BDF in t loses ~lambda
// 1e-16 T / (T - t) of the gain near the freeze (1e-10 relative at the default freeze).
Reference reference_run(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                        const Eigen::VectorXd& times, double rtol, double atol, double extra_stop,
                        long max_steps = 10'000'000, bool in_s = false);

// A run of the engine against the reference at every output sample of the run.
struct Agreement {
  double worst = 0, sup_x = 0, reference_spread = 0;
  double worst_time = 0;  // where the worst difference is
  Eigen::VectorXd t, difference;  // |x - x_ref| at each output sample t (for diagnosis)
  long run_steps = 0, reference_steps = 0;
  long run_rhs = 0;  // the run's right-hand side evaluations (its cost beside its steps)
  RunStatus status = RunStatus::solver_failure;
  std::string message;
  bool reference_ok = true;
  std::string reference_failure;
};

// The reference's tolerances: rtol and atol of the tighter of its two runs (0: 1e-2 times the
// run's rtol, 1e-4 times its atol); the other at 10 times both.
struct ReferenceSettings {
  double rtol = 0, atol = 0;
  long max_steps = 10'000'000;  // of each of the two runs
  bool in_s = false;  // the tv law before its freeze exactly per hold in s (reference_run)
};

// The run of `spec` from x0 with `seed` and the reference at two tolerances, by default 1e-2 and
// 1e-1 times the run's rtol (atol 1e-4 and 1e-3 times the run's): the tighter one is the
// reference, their difference (reference_spread) bounds its error (BDF's error is roughly
// proportional to rtol, so the tighter one is ~10x closer to the truth).
Agreement compare_with_reference(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                                 const ReferenceSettings& reference = {});

// "worst |x - x_ref| = ..., reference spread ..., sup |x| ..., steps ... (reference ...), message".
std::string describe(const Agreement& a);

}  // namespace ptsim::simulation::testing
