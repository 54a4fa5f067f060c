#include "simulation/linear_segment_propagator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "math/zero_order_hold.hpp"

namespace ptsim::simulation {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// A cached pair serves a dt within this relative distance: the stretches between known times are
// differences of absolute times (k h - t), equal in exact arithmetic from hold to hold but not in
// their last bits; a relative difference of 8 ulp is a shift of the known time below its own
// rounding.
constexpr double kSameStep = 8 * std::numeric_limits<double>::epsilon();

// Parlett-Reinsch balancing (Numerical Recipes' balanc, without permutations): a diagonal D of
// powers of 2 with the rows and columns of D^{-1} A D of similar norms, so D and D^{-1} scale
// without rounding.
Vector balancing(const Matrix& A) {
  constexpr double kRadix = 2.0;
  const Eigen::Index n = A.rows();
  Matrix a = A;
  Vector d = Vector::Ones(n);
  for (bool done = false; !done;) {
    done = true;
    for (Eigen::Index i = 0; i < n; ++i) {
      double c = 0, r = 0;
      for (Eigen::Index j = 0; j < n; ++j)
        if (j != i) {
          c += std::abs(a(j, i));
          r += std::abs(a(i, j));
        }
      if (c == 0 || r == 0) continue;
      const double s = c + r;
      double f = 1;
      for (double g = r / kRadix; c < g; c *= kRadix * kRadix) f *= kRadix;
      for (double g = r * kRadix; c > g; c /= kRadix * kRadix) f /= kRadix;
      if ((c + r) / f < 0.95 * s) {
        done = false;
        d[i] *= f;
        a.row(i) /= f;
        a.col(i) *= f;
      }
    }
  }
  return d;
}

}  // namespace

LinearSegmentPropagator::LinearSegmentPropagator(Matrix A_cl) : A_cl_(std::move(A_cl)) {
  math::require_shape(A_cl_, A_cl_.rows(), A_cl_.rows(), "LinearSegmentPropagator: A_cl");
  math::require_finite(A_cl_, "LinearSegmentPropagator: A_cl");
  const Eigen::Index n = A_cl_.rows();
  D_ = balancing(A_cl_);
  A_balanced_ = D_.cwiseInverse().asDiagonal() * A_cl_ * D_.asDiagonal();
  lu_.compute(A_balanced_);
  // Invertible when the LU's pivots are not negligible against the matrix's size (a rest point
  // from a nearly singular matrix would not be trusted as a shortcut anyway).
  const double scale = A_balanced_.cwiseAbs().maxCoeff();
  double smallest_pivot = kInf;
  for (Eigen::Index i = 0; i < n; ++i)
    smallest_pivot = std::min(smallest_pivot, std::abs(lu_.matrixLU()(i, i)));
  invertible_ = n > 0 && smallest_pivot > 1e-12 * scale;
  const Eigen::VectorXcd lambda = Eigen::EigenSolver<Matrix>(A_cl_, false).eigenvalues();
  decay_ = kInf;
  for (Eigen::Index i = 0; i < lambda.size(); ++i) {
    rho_ = std::max(rho_, std::abs(lambda[i]));
    omega_ = std::max(omega_, std::abs(lambda[i].imag()));
    if (std::abs(lambda[i]) > 0) decay_ = std::min(decay_, std::abs(lambda[i]));
  }
  h_min_ = rho_ > 0 ? 0.125 / rho_ : kInf;
  h_max_ = std::min(omega_ > 0 ? 0.5 * math::kPi / omega_ : kInf, 1.0 / decay_);
  cache_.reserve(kCacheSize);
}

// E = D e^{A_b dt} D^{-1}, F = D (integral_0^dt e^{A_b s} ds) D^{-1} for the balanced
// A_b = D^{-1} A_cl D: the same pair in exact arithmetic, and to rounding in floating point where
// the exponential of A_cl itself is not (the frozen tv loop at the default freeze, entries from 1
// to 2e12: relative error 2e-5 unbalanced, 1e-16 balanced, tests/simulation/linear_segment_test.cpp).
LinearSegmentPropagator::Pair LinearSegmentPropagator::compute(double dt) const {
  const Eigen::Index n = A_cl_.rows();
  auto zoh = math::zero_order_hold(A_balanced_, Matrix::Identity(n, n), dt);
  const auto D = D_.asDiagonal();
  const auto D_inv = D_.cwiseInverse().asDiagonal();
  return Pair{dt, D * zoh.Ad * D_inv, D * zoh.Bd * D_inv};
}

const LinearSegmentPropagator::Pair& LinearSegmentPropagator::pair(double dt) {
  for (const Pair& p : cache_)
    if (std::abs(p.dt - dt) <= kSameStep * dt) return p;
  Pair p = compute(dt);
  if (cache_.size() < kCacheSize) {
    cache_.push_back(std::move(p));
    return cache_.back();
  }
  Pair& slot = cache_[victim_];
  victim_ = (victim_ + 1) % kCacheSize;
  slot = std::move(p);
  return slot;
}

void LinearSegmentPropagator::advance(double dt, const Eigen::Ref<const Vector>& x,
                                      const Eigen::Ref<const Vector>& b, Eigen::Ref<Vector> out) {
  const Pair& p = pair(dt);
  out.noalias() = p.E * x;
  out.noalias() += p.F * b;
}

void LinearSegmentPropagator::evaluate(double dt, const Eigen::Ref<const Vector>& x,
                                       const Eigen::Ref<const Vector>& b,
                                       Eigen::Ref<Vector> out) const {
  const Pair p = compute(dt);
  out.noalias() = p.E * x;
  out.noalias() += p.F * b;
}

bool LinearSegmentPropagator::rest_point(const Eigen::Ref<const Vector>& b,
                                         Eigen::Ref<Vector> out) const {
  if (!invertible_) return false;
  out = -(D_.asDiagonal() * lu_.solve(D_.cwiseInverse().asDiagonal() * b));
  return out.allFinite();
}

bool LinearSegmentPropagator::at_rest(const Eigen::Ref<const Vector>& x,
                                      const Eigen::Ref<const Vector>& rest) const {
  return (x - rest).cwiseQuotient(D_).norm() <= kAtRest * rest.cwiseQuotient(D_).norm();
}

double LinearSegmentPropagator::substep(double since_jump) const {
  return std::min(std::max(h_min_, since_jump), h_max_);
}

}  // namespace ptsim::simulation
