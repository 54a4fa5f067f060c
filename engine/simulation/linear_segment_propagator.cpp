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

}  // namespace

LinearSegmentPropagator::LinearSegmentPropagator(Matrix A_cl) : A_cl_(std::move(A_cl)) {
  math::require_shape(A_cl_, A_cl_.rows(), A_cl_.rows(), "LinearSegmentPropagator: A_cl");
  math::require_finite(A_cl_, "LinearSegmentPropagator: A_cl");
  const Eigen::Index n = A_cl_.rows();
  lu_.compute(A_cl_);
  // Invertible when the LU's pivots are not negligible against the matrix's size (a rest point
  // from a nearly singular matrix would not be trusted as a shortcut anyway).
  const double scale = A_cl_.cwiseAbs().maxCoeff();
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

const LinearSegmentPropagator::Pair& LinearSegmentPropagator::pair(double dt) {
  for (const Pair& p : cache_)
    if (std::abs(p.dt - dt) <= kSameStep * dt) return p;
  const Eigen::Index n = A_cl_.rows();
  auto zoh = math::zero_order_hold(A_cl_, Matrix::Identity(n, n), dt);
  Pair p{dt, std::move(zoh.Ad), std::move(zoh.Bd)};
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
  const Eigen::Index n = A_cl_.rows();
  const auto zoh = math::zero_order_hold(A_cl_, Matrix::Identity(n, n), dt);
  out.noalias() = zoh.Ad * x;
  out.noalias() += zoh.Bd * b;
}

bool LinearSegmentPropagator::rest_point(const Eigen::Ref<const Vector>& b,
                                         Eigen::Ref<Vector> out) const {
  if (!invertible_) return false;
  out = -lu_.solve(b);
  return out.allFinite();
}

double LinearSegmentPropagator::substep(double since_jump) const {
  return std::min(std::max(h_min_, since_jump), h_max_);
}

}  // namespace ptsim::simulation
