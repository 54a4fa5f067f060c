#include "simulation/physical_closed_loop.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "math/dilation.hpp"

namespace ptsim::simulation {

PhysicalClosedLoop::PhysicalClosedLoop(const HomogeneousCoordinates& coordinates,
                                       const control::Controller& controller,
                                       const plant::MappedSignal& q2,
                                       const plant::MappedSignal& q1, std::vector<double> epsilons)
    : c_(coordinates),
      controller_(controller),
      q2_(q2),
      q1_(q1),
      norm_(math::Dilation(coordinates.gains.Gd), coordinates.gains.PT),
      log_r_warm_(std::numeric_limits<double>::quiet_NaN()) {
  for (double e : epsilons) log_eps_.push_back(std::log(e));
  const auto n = c_.lambda.size();
  xi_.resize(n);
  xi_hat_.resize(n);
  u_.resize(c_.B.cols());
  F_.resize(n);
  q_.resize(n);
  centre_ = Vector::Zero(n);
  w0_.resize(n);
}

double PhysicalClosedLoop::distance_from_centre(double t, const Eigen::Ref<const Vector>& xi) {
  if (!centred_) return xi.norm();
  q1_.value(t, q_);
  return (xi + q_).norm();
}

const Vector& PhysicalClosedLoop::start_segment(double t_segment, const Eigen::Ref<const Vector>& xi,
                                                double scale_floor) {
  t_segment_ = t_segment;
  if (centred_) {
    q1_.value(t_segment, q_);
    centre_ = -q_;
    w0_ = xi + q_;  // x_hat at the segment's start
  } else {
    w0_ = xi;
  }
  S_ = std::max(w0_.norm(), scale_floor);
  S_tol_ = S_;
  log_scale_ratio_ = 0.0;
  w0_ /= S_;
  return w0_;
}

void PhysicalClosedLoop::state(const Eigen::Ref<const Vector>& w, Eigen::Ref<Vector> xi) const {
  xi = S_ * w;
  if (centred_) xi += centre_;
}

PhysicalClosedLoop::Events PhysicalClosedLoop::events(const std::vector<int>& found) const {
  Events e;
  e.rescale = found[kRootShrink] < 0 || found[kRootGrow] > 0;
  e.epsilon.assign(found.begin() + kRootEpsilon, found.begin() + first_switch_root());
  for (int i = first_switch_root(); i < static_cast<int>(found.size()); ++i)
    if (found[i] != 0) e.switch_surface = true;
  return e;
}

int PhysicalClosedLoop::root_count() const {
  return first_switch_root() + controller_.switch_surface_count();
}

std::vector<int> PhysicalClosedLoop::root_directions() const {
  std::vector<int> d(root_count(), 0);
  d[kRootShrink] = -1;
  d[kRootGrow] = +1;
  return d;
}

void PhysicalClosedLoop::measured_state(double t, const double* w) {
  const auto n = c_.lambda.size();
  xi_ = S_ * Eigen::Map<const Vector>(w, n);
  if (q1_.is_zero()) {
    xi_hat_ = xi_;
  } else if (centred_) {
    // x_hat = S w + (q1(t) - q1(t_segment)): the bracket is exactly 0 for a held q1, so x_hat
    // carries the full relative accuracy of w however close it is to 0.
    q1_.value(signal_time(q1_, t), q_);
    xi_hat_ = xi_ + (q_ + centre_);
    xi_ += centre_;
  } else {
    q1_.value(signal_time(q1_, t), q_);
    xi_hat_ = xi_ + q_;
  }
}

int PhysicalClosedLoop::rhs(double t, const double* w, double* dw) {
  return rhs_with(t, w, dw, *workspace_);
}

int PhysicalClosedLoop::rhs_with(double t, const double* w, double* dw,
                                 control::ControllerWorkspace& ws) {
  measured_state(t, w);
  controller_.control(t, xi_hat_, u_, ws);
  F_.noalias() = c_.A * xi_;
  F_.noalias() += c_.B * u_;
  if (!q2_.is_zero()) {
    q2_.value(signal_time(q2_, t), q_);
    F_ += q_;
  }
  const auto n = c_.lambda.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    dw[i] = F_[i] / S_;
    if (!std::isfinite(dw[i])) return 1;  // recoverable: CVODE retries with a smaller step
  }
  return 0;
}

double PhysicalClosedLoop::log_r(const double* w) {
  const auto n = c_.lambda.size();
  xi_ = (S_ / N0_) * Eigen::Map<const Vector>(w, n);
  if (centred_) xi_ += centre_ / N0_;
  const auto nr = norm_.evaluate(xi_, log_r_warm_);
  if (std::isfinite(nr.log_value)) log_r_warm_ = nr.log_value;
  return nr.log_value;
}

void PhysicalClosedLoop::component_scales(const Eigen::Ref<const Vector>& w,
                                          Eigen::Ref<Vector> scale) {
  // In the law's normalisation c (component_scales in the header): ||x0|| for pt and ct, so
  // bitwise as before there.
  const double c = workspace_->normalization > 0 ? workspace_->normalization : N0_;
  xi_ = (S_ / c) * w;
  const double log_rho = norm_.evaluate(xi_).log_value;
  for (Eigen::Index i = 0; i < scale.size(); ++i)
    scale[i] = (c / S_) * std::exp(c_.lambda[i] * log_rho);
}

int PhysicalClosedLoop::roots(double t, const double* w, double* g) {
  const auto n = c_.lambda.size();
  // ln(||xi - c|| / S_tol): ln||w|| itself unless the centred phase follows its scale.
  const double log_w = std::log(Eigen::Map<const Vector>(w, n).norm()) + log_scale_ratio_;
  g[kRootShrink] = rescaling_down() ? log_w - std::log(kRescaleLow) : 1.0;
  g[kRootGrow] = log_w - std::log(kRescaleHigh);
  if (!log_eps_.empty()) {
    const double lr = log_r(w);
    for (std::size_t j = 0; j < log_eps_.size(); ++j) g[kRootEpsilon + j] = lr - log_eps_[j];
  }
  if (controller_.switch_surface_count() > 0) {
    measured_state(t, w);  // the surfaces need x_hat only, not the control
    controller_.switch_surfaces(t, xi_hat_, *workspace_, g + first_switch_root());
  }
  return 0;
}

void PhysicalClosedLoop::evaluate(double t, const double* w, Eigen::Ref<Vector> xi,
                                  Eigen::Ref<Vector> xi_measured, Eigen::Ref<Vector> u,
                                  control::ControllerWorkspace& ws) {
  measured_state(t, w);
  controller_.control(t, xi_hat_, u_, ws);
  xi = xi_;
  xi_measured = xi_hat_;
  u = u_;
}

}  // namespace ptsim::simulation
