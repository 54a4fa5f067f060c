#pragma once
// The exact solution of a closed loop that is linear and time-invariant between known times
// (lin and linear for the whole run, tv after its freeze), under piecewise-constant forcing:
//     x' = A_cl x + b,   A_cl = A + B K,   b = B K q1 + q2   (q1, q2 held between their jumps),
// over a stretch of length dt with b constant:
//     x(t0 + dt) = E(dt) x(t0) + F(dt) b,   E = e^{A_cl dt},   F = integral_0^dt e^{A_cl s} ds.
// E and F come from one exponential of the augmented matrix [[A_cl, I], [0, 0]] dt
// (math::zero_order_hold, Van Loan 1978), so a singular A_cl needs no inverse; with I as the
// input matrix one pair serves every value of b. The exponential is taken of A_cl balanced by a
// diagonal similarity of powers of 2 (Parlett-Reinsch): the frozen tv gain makes A_cl graded
// (entries from 1 to ~1/tv_freeze_fraction^2), where scaling and squaring of A_cl itself loses
// ~11 digits.
//
// Why: integrated step by step, the time-varying baseline after its freeze (the gain frozen at
// ~1/tv_freeze_fraction times its initial size, A_cl's eigenvalues ~1e6/T at the default freeze)
// starts a transient that fast at every jump of a held input, which cost CVODE thousands of
// steps per held value or a corrector failure; the exponential has no step size to collapse.
//
// Pairs are cached per distinct dt (the hold period and the sub-steps of a hold recur in every
// hold; kCacheSize entries, replaced round robin), so a hold costs matrix-vector products only.
// The propagator is built once per simulator (the gain is the same in every run) and is not
// thread-safe (one per simulator, as the CVODE memory).
//
// Sub-steps (substep()): within a stretch of constant b the run reports what the physical phase
// reports at each step (statistics at its end, epsilon-crossings of ||x/||x0||_d between its
// ends). They follow the loop's own time scales: from 1/(8 rho(A_cl)) after a jump, doubling
// with the time since the jump, at most a quarter turn of the fastest rotation and the slowest
// decay time; once x is at its rest point x* = -A_cl^{-1} b to kAtRest, the rest of the stretch
// is one sub-step (x(t) stays within kAtRest of x*).

#include <vector>

#include "math/linalg.hpp"

namespace ptsim::simulation {

using math::Matrix;
using math::Vector;

class LinearSegmentPropagator {
 public:
  static constexpr std::size_t kCacheSize = 32;
  // The rest point counts as reached when ||x - x*|| <= kAtRest ||x*|| (norms in the balanced
  // coordinates D^{-1} x, below): 1e3 ulp, above the rounding the products E x + F b leave at
  // the rest point (~1e-16, so a stricter test would never pass), below any printed digit.
  static constexpr double kAtRest = 1e-13;

  // A_cl (n x n, finite). Throws math::InputError otherwise.
  explicit LinearSegmentPropagator(Matrix A_cl);

  const Matrix& matrix() const { return A_cl_; }
  Eigen::Index dimension() const { return A_cl_.rows(); }

  // out = x(t0 + dt) = E(dt) x + F(dt) b, the pair cached per dt. `out` may not alias x or b.
  void advance(double dt, const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& b,
               Eigen::Ref<Vector> out);
  // The same without touching the cache (points inside a sub-step: crossings, observer nodes).
  void evaluate(double dt, const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& b,
                Eigen::Ref<Vector> out) const;

  // The rest point x* = -A_cl^{-1} b into `out`; false (out untouched) if A_cl is singular.
  bool rest_point(const Eigen::Ref<const Vector>& b, Eigen::Ref<Vector> out) const;
  // Whether x is at the rest point `rest` (kAtRest).
  bool at_rest(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& rest) const;
  // The next sub-step's length (see above), `since_jump` the time since b last changed.
  double substep(double since_jump) const;

  // Spectral data of A_cl the sub-steps follow: rho(A_cl), max |Im lambda|, min |Re lambda|.
  double spectral_radius() const { return rho_; }
  double fastest_rotation() const { return omega_; }
  double slowest_decay() const { return decay_; }

 private:
  struct Pair {
    double dt;
    Matrix E, F;
  };
  const Pair& pair(double dt);
  Pair compute(double dt) const;

  Matrix A_cl_, A_balanced_;  // A_balanced_ = D^{-1} A_cl D, D = diag(D_) (powers of 2)
  Vector D_;
  Eigen::PartialPivLU<Matrix> lu_;
  bool invertible_ = false;
  double rho_ = 0, omega_ = 0, decay_ = 0, h_min_ = 0, h_max_ = 0;
  std::vector<Pair> cache_;
  std::size_t victim_ = 0;
};

}  // namespace ptsim::simulation
