#pragma once
// Canonical homogeneous norm (paper, Definition def:hom_norm_Rn, eq. hom_norm_Rn):
//   ||x||_d = e^{s_x}, where s_x solves ||d(-s_x) x|| = 1,   ||0||_d = 0,
// for the weighted Euclidean norm ||x|| = sqrt(x^T P x) and a dilation d that is strictly monotone
// with respect to it (P G_d + G_d^T P > 0, eq. mon_d_P).
//
// Algorithm. With z(s) = d(-s) x, f(s) = ln ||z(s)|| is strictly decreasing, and
//   f'(s) = - z^T P G_d z / z^T P z  in [-beta, -alpha]
// (alpha, beta: Dilation::monotonicity_rates). Hence s_x lies in the bracket
//   [ln||x|| / beta, ln||x|| / alpha]   (endpoints ordered by sign of ln||x||),
// and more generally, from one evaluation at any s0, in s0 + f(s0) [1/beta, 1/alpha]. The first
// evaluation (at the warm start, or at s0 = 0 where f(0) = ln||x|| gives the bracket above) fixes
// the bracket; s_x is then found by Newton's method on f, safeguarded by bisection inside it.
// Working with ln||z|| instead of ||z||^2 - 1 keeps every iterate finite for ||x|| from 1e-300 to
// 1e300: when an iterate's z over- or underflows, it is recomputed in the log domain.
// Stopping: |Delta s| <= kRelativeTolerance, i.e. ||x||_d to relative accuracy 1e-14 (the step
// after a quadratically convergent Newton step is far below the last |Delta s|). Because s_x is a
// double, the relative accuracy of e^{s_x} cannot be better than ~|s_x| * 2.2e-16; the tolerance
// is floored at 4 ulp(s_x), which exceeds 1e-14 from |s_x| >= 16 (e.g. ||x|| > 1e7 with
// eigenvalues ~1). NormResult::value = e^{s_x} over- or underflows for |s_x| > ~709 (possible for
// ||x|| near 1e+-300 with eigenvalues < 1); log_value is always the accurate result.
//
// The gradient is eq. hom_norm_der:
//   d||x||_d/dx = ||x||_d x^T d^T(-s) P d(-s) / (x^T d^T(-s) P G_d d(-s) x),   s = ln ||x||_d,
// and the homogeneous projection is pi(x) = d(-ln||x||_d) x, a point of the unit sphere ||.|| = 1.
//
// No call allocates on the fast path (diagonalisable G_d, see Dilation): the work vectors live in
// the object, so one HomogeneousNorm is used by one thread at a time (copy it per thread). The
// general path evaluates d(-s) by Eigen's matrix exponential at every iteration, which allocates
// and is one to two orders of magnitude slower.

#include <cstdint>
#include <limits>

#include "math/dilation.hpp"

namespace ptsim::math {

struct NormResult {
  double value = 0.0;     // ||x||_d (0 for x = 0)
  double log_value = 0;   // s_x = ln ||x||_d (-inf for x = 0)
  int iterations = 0;     // evaluations of f (Newton/bisection iterations) used
  bool converged = false; // false: value is the best iterate, not a solution; never a silent 0
                          // (NaN value and log_value for an x with a NaN or inf entry)
};

class HomogeneousNorm {
 public:
  static constexpr double kRelativeTolerance = 1e-14;
  static constexpr int kMaxIterations = 200;

  // Throws InputError if P is not symmetric positive definite or d is not strictly monotone
  // with respect to P.
  HomogeneousNorm(Dilation dilation, const Matrix& P);

  const Dilation& dilation() const { return dilation_; }
  const Matrix& P() const { return P_; }

  // ||x||_d. `warm_start_log`, if finite, is a guess of s_x = ln||x||_d (e.g. the previous value
  // along a trajectory); any finite guess is safe, since the bracket is built around it. Throws
  // InputError if x does not have size n.
  NormResult evaluate(const Eigen::Ref<const Vector>& x,
                      double warm_start_log = std::numeric_limits<double>::quiet_NaN()) const;
  // An upper bound of ln||x||_d without iterating: the upper end of the solver's bracket from
  // s0 = 0, ln||x|| / beta for ||x|| <= 1 and ln||x|| / alpha for ||x|| >= 1 (widened as the
  // bracket is; -inf for x = 0, NaN for a non-finite x). Lets a caller that only compares
  // ||x||_d with a level skip the solve when the bound is already below it. Throws InputError if
  // x does not have size n.
  double log_upper_bound(const Eigen::Ref<const Vector>& x) const;
  // ln||x||_d for an x close to the unit sphere ||x|| = 1, without iterating: the first Newton
  // step from s = 0, s1 = f(0) / |f'(0)| with f(0) = ln||x||, which costs two quadratic forms and
  // one logarithm (no exponential). Its error is <= M/(2 alpha) (f(0)/alpha)^2 (Newton's error
  // bound, |s_x| <= |f(0)|/alpha, |f'| >= alpha, M >= |f''| = 4 ||P^{1/2} G_d P^{-1/2}||^2, see
  // near_unit_error_factor_); the step is used only where that bound is <= kNearUnitError, below
  // the rounding of s itself, so the result is the one solve() gives to rounding. Elsewhere, or
  // for x = 0 or a non-finite x: NaN (the caller solves). A caller that evaluates at states
  // accurate to far less than rounding may accept a larger bound `max_error` (the polar loop's
  // graded tolerances, ControllerWorkspace::near_unit_error). Throws InputError if x does not
  // have size n.
  static constexpr double kNearUnitError = 1e-17;
  double log_near_unit(const Eigen::Ref<const Vector>& x, double max_error = kNearUnitError) const;
  // d(-s) x for |s| as small as log_near_unit() accepts (|s| < ~1e-8/alpha), by its Taylor
  // polynomial x - s G_d x + s^2/2 G_d^2 x (the omitted term is below ||G_d s||^3/6 ~ 1e-24
  // relative). Throws InputError if x or out does not have size n.
  void small_dilation(double s, const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> out) const;
  // pi(x) = d(-ln||x||_d) x into `out` (x != 0; for x = 0 `out` is NaN). Returns the norm result
  // it used.
  NormResult projection(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> out,
                        double warm_start_log = std::numeric_limits<double>::quiet_NaN()) const;
  // d||x||_d/dx (eq. hom_norm_der) into `out` (x != 0; for x = 0 `out` is NaN). Returns the norm
  // result it used.
  NormResult gradient(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> out,
                      double warm_start_log = std::numeric_limits<double>::quiet_NaN()) const;

 private:
  Dilation dilation_;
  Matrix P_;
  // Solves for s_x; leaves the scaled input in y_ (fast path: V^{-1} x 2^{-e}, general path:
  // x 2^{-e}) and e ln 2 in `log_scale`, for projection() and gradient().
  NormResult solve(const Eigen::Ref<const Vector>& x, double warm_start_log,
                   double& log_scale) const;
  // solve() for projection() and gradient() (`who`): checks the size of `out`, and fills it with
  // NaN when the result is not finite (x = 0 or a non-finite x).
  NormResult solve_for_output(const char* who, const Eigen::Ref<const Vector>& x,
                              Eigen::Ref<Vector> out, double warm_start_log,
                              double& log_scale) const;

  // Precomputed: P in the eigenbasis (V^T P V) for the fast path (z^T P G_d z = u^T P_eig Lambda u
  // is formed from the same product P_eig u), and P G_d for the general path.
  Matrix P_eig_, PG_;
  double alpha_ = 0.0, beta_ = 0.0;
  // 2 ||P^{1/2} G_d P^{-1/2}||^2 / alpha^3: log_near_unit's error is <= this times f(0)^2.
  double near_unit_error_factor_ = 0.0;
  // Integer spectrum lambda_i = m_i * lambda_min (m_i <= 16; e.g. {1, ..., k} for every design):
  // e^{-lambda_i s} = (e^{-lambda_min s})^{m_i}, one exponential per iterate. Empty otherwise.
  Eigen::VectorXi powers_;
  // Work space (mutable: evaluation does not change the norm, only scratch).
  mutable Vector y_, z_, w_;
  mutable Matrix d_;
};

}  // namespace ptsim::math
