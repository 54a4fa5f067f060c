#include "simulation/polar_closed_loop.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>

namespace ptsim::simulation {
namespace {

// out = M v, or out += M v (add): each row's products summed in column order from 0, then
// stored or added, which is the arithmetic of Eigen's matrix-vector kernel for fewer than 128
// columns (no FMA in this build), without its dispatch: the right-hand side's three products cost
// ~8 % of a disturbed run at n = 2 (callgrind, BM_MatchedDisturbanceRun/1); results are bit for
// bit the same (tests/cli nominal golden, bitwise).
void multiply(const Matrix& M, const Eigen::Ref<const Vector>& v, Vector& out, bool add) {
  const Eigen::Index rows = M.rows(), cols = M.cols();
  for (Eigen::Index i = 0; i < rows; ++i) {
    double sum = 0.0;
    for (Eigen::Index j = 0; j < cols; ++j) sum += M(i, j) * v[j];
    out[i] = add ? out[i] + sum : sum;
  }
}

}  // namespace

PolarClosedLoop::PolarClosedLoop(const HomogeneousCoordinates& coordinates,
                                 const control::Controller& controller, const plant::MappedSignal& q2,
                                 const plant::MappedSignal& q1, std::vector<double> epsilons,
                                 double arrival_threshold)
    : c_(coordinates),
      controller_(controller),
      q2_(q2),
      q1_(q1),
      log_arrival_(std::log(arrival_threshold)),
      lambda_(coordinates.lambda) {
  for (double e : epsilons) log_eps_.push_back(std::log(e));
  const auto n = lambda_.size();
  xi_.resize(n);
  dilation_.resize(n);
  xi_hat_.resize(n);
  u_.resize(c_.B.cols());
  F_.resize(n);
  q_.resize(n);
  w_.resize(n);
  Ptheta_.resize(n);
  dy_scratch_.resize(n + 2);
  const auto kind = controller.kind();
  if (kind == control::ControllerKind::pt || kind == control::ControllerKind::ct ||
      kind == control::ControllerKind::fxt) {
    const Matrix P_inv = c_.gains.PT.inverse();
    const Matrix KT_PKT = c_.gains.KT * P_inv * c_.gains.KT.transpose();
    ceiling_KT_ = KT_PKT.diagonal().cwiseMax(0.0).cwiseSqrt();
    ceiling_theta_ = P_inv.diagonal().cwiseMax(0.0).cwiseSqrt();
    ceiling_K0_ = c_.gains.K0.cwiseAbs();
  }
}

void PolarClosedLoop::start_run(double x0_norm, bool arrival_active, double t_stop,
                                control::ControllerWorkspace& workspace) {
  workspace_ = &workspace;
  N0_ = x0_norm;
  arrival_active_ = arrival_active;
  t_stop_ = t_stop;
  control_maximum_ = 0;
}

int PolarClosedLoop::root_count() const {
  return first_switch_root() + controller_.switch_surface_count();
}

std::vector<int> PolarClosedLoop::root_directions() const {
  std::vector<int> d(root_count(), 0);
  d[kRootStop] = +1;
  d[kRootArrival] = -1;
  d[numerical_zero_root()] = -1;
  d[handover_root()] = -1;
  return d;
}

void PolarClosedLoop::measured_state(const double* y, double scale_ratio) {
  const double rho = y[kRho], N = scale_ratio * N0_;
  const auto n = lambda_.size();
  for (Eigen::Index i = 0; i < n; ++i) {
    dilation_[i] = std::exp(lambda_[i] * rho);
    xi_[i] = N * dilation_[i] * y[kTheta + i];
  }
  if (q1_.is_zero()) {
    xi_hat_ = xi_;
  } else {
    q1_.value(signal_time(q1_, time(y)), q_);
    xi_hat_ = xi_ + q_;
  }
}

// Under graded tolerances the law's homogeneous norm is taken from one Newton step
// (HomogeneousNorm::log_near_unit) wherever its error bound is below theta's grading factor
// (tolerance_factors) times the law's error allowance (set_graded_tolerances): theta is only
// within ~that factor times rtol of the sphere there (its tolerance, accumulated over the
// steps), and the rounding-level bound (the default) sent nearly every evaluation to the full
// solve. At most kMaxNearUnitError: the step's |s| <= sqrt(bound alpha / 2) / ||H||
// (homogeneous_norm.hpp) stays where small_dilation's Taylor polynomial is exact to rounding.
void PolarClosedLoop::grade_law_accuracy(const double* y, control::ControllerWorkspace& ws) const {
  if (!graded_) return;
  const double factor = std::clamp(std::exp(-y[kRho]), 1.0, grading_cap_);
  ws.near_unit_error = std::clamp(law_error_ * direction_factor(y, factor),
                                  math::HomogeneousNorm::kNearUnitError, kMaxNearUnitError);
}

void PolarClosedLoop::state(const double* y, control::ControllerWorkspace& ws,
                            double scale_ratio) {
  measured_state(y, scale_ratio);
  grade_law_accuracy(y, ws);
  if (q1_.is_zero()) {  // x_hat = xi = N d(rho) theta: the law may use the polar form
    const Eigen::Map<const Vector> theta(y + kTheta, lambda_.size());
    controller_.control_polar(time(y), xi_hat_, scale_ratio * N0_, y[kRho], theta, u_, ws);
  } else {
    controller_.control(time(y), xi_hat_, u_, ws);
  }
}

int PolarClosedLoop::rhs(double, const double* y, double* dy) { return rhs_scaled(y, dy, 1.0); }

int PolarClosedLoop::rhs_scaled(const double* y, double* dy, double scale_ratio) {
  state(y, *workspace_, scale_ratio);
  const double t = time(y), rho = y[kRho], N = scale_ratio * N0_;
  const auto n = lambda_.size();
  multiply(c_.A, xi_, F_, false);
  multiply(c_.B, u_, F_, true);
  if (!q2_.is_zero()) {
    q2_.value(signal_time(q2_, t), q_);
    F_ += q_;
  }
  // w_i = T e^rho * (d(-rho) F / N0)_i = T e^{(1 - lambda_i) rho} F_i / N0: the sigma-rate,
  // with e^{(1 - lambda_i) rho} = e^rho / e^{lambda_i rho} from measured_state's exponentials
  // (one rounding more than a direct exponential) unless e^{lambda_i rho} left the normal range.
  const double T = c_.gains.T;
  const double e_rho = std::exp(rho);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double d = dilation_[i];
    const double rate = d >= DBL_MIN && d <= DBL_MAX ? e_rho / d : std::exp((1.0 - lambda_[i]) * rho);
    w_[i] = T * rate * F_[i] / N;
  }
  Eigen::Map<const Vector> theta(y + kTheta, n);
  multiply(c_.gains.PT, theta, Ptheta_, false);
  // theta^T P G theta > 0 by monotonicity (eq. mon_d_P); G = diag(lambda).
  double denominator = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) denominator += Ptheta_[i] * lambda_[i] * theta[i];
  const double drho = Ptheta_.dot(w_) / denominator;
  dy[kTau] = e_rho;
  dy[kRho] = drho;
  for (Eigen::Index i = 0; i < n; ++i) dy[kTheta + i] = w_[i] - drho * lambda_[i] * theta[i];
  for (Eigen::Index i = 0; i < n + 2; ++i)
    if (!std::isfinite(dy[i])) return 1;  // recoverable: CVODE retries with a smaller step
  return 0;
}

double PolarClosedLoop::direction_factor(const double* y, double factor) const {
  const double direction = std::min(factor, direction_cap_);
  if (factor > direction && control_ceiling(y) <= (1.0 - kCeilingClearance) * control_maximum_)
    return factor;
  return direction;
}

void PolarClosedLoop::tolerance_factors(const double* y, double* f) const {
  const double factor = std::clamp(std::exp(-y[kRho]), 1.0, grading_cap_);
  const double direction = direction_factor(y, factor);
  f[kTau] = 1.0;
  f[kRho] = factor;
  for (Eigen::Index i = 0; i < lambda_.size(); ++i) f[kTheta + i] = direction;
  if (forcing_floor_.size() == 0) return;
  // One floor for rho and theta: the rounding of q2 in one component's rate reaches every other
  // through the law (u depends on theta at O(1)), measured: a floor on the disturbed components
  // alone moved the rejected steps to the others (4x2 plant, 135,907 steps against 26,065).
  double floor = 0.0;
  for (Eigen::Index i = 0; i < lambda_.size(); ++i)
    floor = std::max(floor, forcing_floor_[i] * std::exp((1.0 - lambda_[i]) * y[kRho]) / N0_);
  for (Eigen::Index i = kRho; i < kTheta + lambda_.size(); ++i) f[i] = std::max(f[i], floor);
}

double PolarClosedLoop::control_ceiling(const double* y) const {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double c = workspace_ ? workspace_->normalization : 0.0;
  if (ceiling_KT_.size() == 0 || !(c > 0)) return kInf;
  const auto n = lambda_.size();
  const Matrix& P = c_.gains.PT;
  double q = 0.0;  // theta^T P theta, by loops (no temporary)
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) q += y[kTheta + i] * P(i, j) * y[kTheta + j];
  const double rho = y[kRho];
  // ||x/c||_d = (N0/c)-scaled e^rho ||theta||_d: well inside the unit ball (u is the homogeneous
  // form) when rho + ln(N0/c) < -1 and theta is within 10 % of the sphere.
  if (!(rho + std::log(N0_ / c) < -1.0) || !(q < 1.1)) return kInf;
  double ceiling = 0.0;
  for (Eigen::Index i = 0; i < ceiling_KT_.size(); ++i) {
    double linear = 0.0;
    for (Eigen::Index j = 0; j < n; ++j)
      linear += ceiling_K0_(i, j) * std::exp(lambda_[j] * rho) * ceiling_theta_[j];
    ceiling = std::max(ceiling, c * ceiling_KT_[i] + std::sqrt(q) * N0_ * linear);
  }
  return ceiling;
}

int PolarClosedLoop::roots(double, const double* y, double* g) {
  const double rho = y[kRho];
  g[kRootStop] = y[kTau] - t_stop_ / c_.gains.T;
  g[kRootArrival] = arrival_active_ ? rho - log_arrival_ : 1.0;
  for (std::size_t j = 0; j < log_eps_.size(); ++j) g[kRootEpsilon + j] = rho - log_eps_[j];
  g[numerical_zero_root()] = rho - std::log(kNumericalZero);
  g[handover_root()] = handover_function(y);
  if (controller_.switch_surface_count() > 0) {
    if (!handover_noise_) measured_state(y);  // the surfaces need x_hat only, not the control
    grade_law_accuracy(y, *workspace_);
    if (q1_.is_zero()) {
      const Eigen::Map<const Vector> theta(y + kTheta, lambda_.size());
      controller_.switch_surfaces_polar(time(y), xi_hat_, N0_, rho, theta, *workspace_,
                                        g + first_switch_root());
    } else {
      controller_.switch_surfaces(time(y), xi_hat_, *workspace_, g + first_switch_root());
    }
  }
  return 0;
}

PolarClosedLoop::Events PolarClosedLoop::events(const std::vector<int>& found) const {
  Events e;
  e.known_time = found[kRootStop] > 0;
  e.arrival = found[kRootArrival] < 0;
  e.epsilon.assign(found.begin() + kRootEpsilon, found.begin() + numerical_zero_root());
  e.numerical_zero = found[numerical_zero_root()] < 0;
  e.handover = found[handover_root()] < 0;
  for (int i = first_switch_root(); i < static_cast<int>(found.size()); ++i)
    if (found[i] != 0) e.switch_surface = true;
  return e;
}

double PolarClosedLoop::handover_function(const double* y) {
  double g = 1.0;
  if (handover_decay_) g = y[kRho] - std::log(kDecayHandover);
  if (handover_noise_) {
    measured_state(y);  // leaves q1(t) in q_
    const double noise = q_.norm();
    if (noise > 0) g = std::min(g, std::log(xi_.norm()) - std::log(kNoiseHandover * noise));
    // After T (u_fxt, and u_pt and u_ct under long holds: at all times) also where the noise is
    // 1 / kNoiseHandover of the state in the state's own homogeneous scale: ||d(-rho) q1 /
    // N0||_{P_T} against theta's 1 (polar_closed_loop.hpp).
    const bool fixed_time = controller_.kind() == control::ControllerKind::fxt;
    if (noise > 0 && (fixed_time || handover_scale_before_T_ || time(y) >= c_.gains.T)) {
      for (Eigen::Index i = 0; i < lambda_.size(); ++i) w_[i] = q_[i] / (N0_ * dilation_[i]);
      multiply(c_.gains.PT, w_, Ptheta_, false);
      g = std::min(g, -std::log(kNoiseHandover * std::sqrt(w_.dot(Ptheta_))));
    }
  }
  return g;
}

void PolarClosedLoop::evaluate(const double* y, Eigen::Ref<Vector> xi,
                               Eigen::Ref<Vector> xi_measured, Eigen::Ref<Vector> u,
                               control::ControllerWorkspace& ws) {
  state(y, ws);
  xi = xi_;
  xi_measured = xi_hat_;
  u = u_;
}

double PolarClosedLoop::rho_rate(const double* y) {
  rhs(0.0, y, dy_scratch_.data());
  return dy_scratch_[kRho] / time_rate(dy_scratch_.data());
}

}  // namespace ptsim::simulation
