#include "simulation/rotating_frame.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

namespace ptsim::simulation {

using K = PolarClosedLoop;

RotatingFrame::RotatingFrame(PolarClosedLoop& loop, const control::HomogeneousFlow& flow,
                             const HomogeneousCoordinates& c)
    : loop_(loop),
      flow_(flow),
      norm_(math::Dilation(c.gains.Gd), c.gains.PT),
      lambda_(c.lambda) {
  const int d = loop_.dimension();
  y_.resize(d);
  dy_.resize(d);
  yc_.resize(d);
  dyc_.resize(d);
  yr_.resize(d);
  v_.resize(d - K::kTheta);
  w_.resize(d - K::kTheta);
  kv_.resize(d - K::kTheta);
  u_.resize(d - K::kTheta);
  const Eigen::MatrixXcd& V = flow_.eigenvectors();
  KTV_abs_ = (c.gains.KT.cast<std::complex<double>>() * V).cwiseAbs();
  K0_abs_ = c.gains.K0.cwiseAbs();
  Klin_abs_ = (c.gains.K0 + c.gains.KT).cwiseAbs();
  V_abs_ = V.cwiseAbs();
  rotation_rate_ = flow_.eigenvalues().imag().cwiseAbs().maxCoeff();
  amplitude_.resize(d - K::kTheta);
  theta_bound_.resize(d - K::kTheta);
  modal_bound_.resize(c.gains.KT.rows());
  modes_.resize(d - K::kTheta);
}

void RotatingFrame::bound_step(double s1, const double* z0, const double* z1) {
  const auto n = v_.size();
  const Eigen::VectorXcd& mu = flow_.eigenvalues();
  amplitude_.setZero();
  for (const double* z : {z0, z1}) {
    modes_.noalias() =
        flow_.inverse_eigenvectors() * Eigen::Map<const Vector>(z + K::kTheta, n).cast<std::complex<double>>();
    amplitude_ = amplitude_.cwiseMax(modes_.cwiseAbs());
  }
  for (Eigen::Index k = 0; k < n; ++k)
    amplitude_[k] *= std::exp(std::max(0.0, mu[k].real()) * (s1 - sigma0_));
  theta_bound_.noalias() = V_abs_ * amplitude_;
  modal_bound_.noalias() = KTV_abs_ * amplitude_;
  eta_max_ = std::max(z0[K::kRho], z1[K::kRho]);
}

double RotatingFrame::control_bound(double s) const {
  const auto n = v_.size();
  const double rho_max = rho0_ - (s - sigma0_) + eta_max_;
  for (Eigen::Index j = 0; j < n; ++j) kv_[j] = std::exp(lambda_[j] * rho_max) * theta_bound_[j];
  double bound = 0.0;
  for (Eigen::Index i = 0; i < modal_bound_.size(); ++i) {
    double b = modal_bound_[i] + K0_abs_.row(i).dot(kv_);
    // The linear region of ct and fxt (||x/c||_d >= 1); within rounding of it, either form.
    if (rho_max >= -1e-9) b = std::max(b, Klin_abs_.row(i).dot(kv_));
    bound = std::max(bound, b);
  }
  return bound;
}

void RotatingFrame::anchor(double sigma0, const Eigen::Ref<const Vector>& y0,
                           Eigen::Ref<Vector> z0) {
  sigma0_ = sigma0;
  z0 = y0;
  if (k_ != 1.0) {
    // x / c = d(rho) theta / k: rho_c = rho + ln||theta / k||_d, theta_c = pi(theta / k).
    const auto n = v_.size();
    kv_ = y0.tail(n) / k_;
    z0[K::kRho] = y0[K::kRho] + norm_.projection(kv_, z0.tail(n)).log_value;
  }
  tau0_ = z0[K::kTau];
  rho0_ = z0[K::kRho];
  z0[K::kTau] = 0.0;
  z0[K::kRho] = 0.0;
}

void RotatingFrame::frame_polar(double sigma, const double* z, double* yc) const {
  const double s = sigma - sigma0_;
  const auto n = v_.size();
  // e^rho0 (1 - e^-s) as -expm1(-s): exact for the short s after a restart.
  yc[K::kTau] = tau0_ + std::exp(rho0_) * -std::expm1(-s) + z[K::kTau];
  yc[K::kRho] = rho0_ - s + z[K::kRho];
  flow_.rotate(s, Eigen::Map<const Vector>(z + K::kTheta, n), Eigen::Map<Vector>(yc + K::kTheta, n));
}

void RotatingFrame::frame_polar_rate(double sigma, const double* z, const double* dz,
                                     double* dyc) const {
  const double s = sigma - sigma0_;
  const auto n = v_.size();
  dyc[K::kTau] = dz[K::kTau] + std::exp(rho0_ - s);
  dyc[K::kRho] = dz[K::kRho] - 1.0;
  // theta' = e^{s M} (phi' + M~ phi)
  flow_.apply_generator(Eigen::Map<const Vector>(z + K::kTheta, n), w_);
  w_ += Eigen::Map<const Vector>(dz + K::kTheta, n);
  flow_.rotate(s, w_, Eigen::Map<Vector>(dyc + K::kTheta, n));
}

void RotatingFrame::from_frame(const double* yc, double* y) const {
  const auto n = v_.size();
  kv_ = k_ * Eigen::Map<const Vector>(yc + K::kTheta, n);
  a_ = norm_.projection(kv_, Eigen::Map<Vector>(y + K::kTheta, n)).log_value;
  y[K::kTau] = yc[K::kTau];
  y[K::kRho] = yc[K::kRho] + a_;
}

void RotatingFrame::from_frame_rate(const double* y, const double* dyc, double* dy) const {
  // theta = u = d(-a) v with v = k theta_c and u^T P u = 1, so u' = d(-a) v' - a' G u and
  // u^T P u' = 0 give a' = u^T P d(-a) v' / u^T P G u.
  const auto n = v_.size();
  Eigen::Map<const Vector> u(y + K::kTheta, n);
  for (Eigen::Index i = 0; i < n; ++i) kv_[i] = std::exp(-lambda_[i] * a_) * k_ * dyc[K::kTheta + i];
  u_.noalias() = norm_.P() * u;
  double denominator = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) denominator += u_[i] * lambda_[i] * u[i];
  const double da = u_.dot(kv_) / denominator;
  dy[K::kTau] = dyc[K::kTau];
  dy[K::kRho] = dyc[K::kRho] + da;
  for (Eigen::Index i = 0; i < n; ++i) dy[K::kTheta + i] = kv_[i] - da * lambda_[i] * u[i];
}

void RotatingFrame::to_polar(double sigma, const double* z, double* y) const {
  if (k_ == 1.0) {
    frame_polar(sigma, z, y);
    return;
  }
  frame_polar(sigma, z, yc_.data());
  from_frame(yc_.data(), y);
}

void RotatingFrame::to_polar_rate(double sigma, const double* z, const double* dz,
                                  double* dy) const {
  if (k_ == 1.0) {
    frame_polar_rate(sigma, z, dz, dy);
    return;
  }
  frame_polar(sigma, z, yc_.data());
  frame_polar_rate(sigma, z, dz, dyc_.data());
  from_frame(yc_.data(), yr_.data());
  from_frame_rate(yr_.data(), dyc_.data(), dy);
}

int RotatingFrame::rhs(double sigma, const double* z, double* dz) {
  const double s = sigma - sigma0_;
  const auto n = v_.size();
  frame_polar(sigma, z, y_.data());
  const int flag = loop_.rhs_scaled(y_.data(), dy_.data(), k_);
  if (flag != 0) return flag;
  // zeta' = e^{rho0 - s} (e^eta - 1): the expm1 form is exactly zero on the nominal loop.
  dz[K::kTau] = std::exp(rho0_ - s) * std::expm1(z[K::kRho]);
  dz[K::kRho] = dy_[K::kRho] + 1.0;
  // phi' = e^{-s M} (theta' - M~ theta)
  flow_.apply_generator(y_.tail(n), v_);
  v_ = dy_.tail(n) - v_;
  flow_.rotate(-s, v_, Eigen::Map<Vector>(dz + K::kTheta, n));
  for (int i = 0; i < dimension(); ++i)
    if (!std::isfinite(dz[i])) return 1;  // recoverable, as in the fixed frame
  return 0;
}

int RotatingFrame::roots(double sigma, const double* z, double* g) {
  to_polar(sigma, z, y_.data());
  return loop_.roots(sigma, y_.data(), g);
}

PolarIntegrator::PolarIntegrator(PolarClosedLoop& loop, const HomogeneousCoordinates& c,
                                 const CvodeSettings& settings, bool rotating,
                                 std::unique_ptr<Integrator> fixed)
    : fixed_(std::move(fixed)) {
  if (rotating) {
    flow_ = std::make_unique<control::HomogeneousFlow>(c.A, c.B, c.gains);
    if (flow_->has_eigenbasis() &&
        flow_->eigenbasis_condition() <= RotatingFrame::kMaxEigenbasisCondition)
      frame_ = std::make_unique<RotatingFrame>(loop, *flow_, c);
  }
  if (frame_) {
    CvodeSettings s = settings;
    s.max_step = s.max_step > 0 ? std::min(s.max_step, RotatingFrame::kMaxFrameStep)
                                : RotatingFrame::kMaxFrameStep;
    rotating_ = std::make_unique<CvodeIntegrator>(*frame_, s);
  }
  active_ = rotating_ ? rotating_.get() : fixed_.get();
  const int d = loop.dimension();
  y_.resize(d);
  z_.resize(d);
  z_dense_.resize(d);
  z_start_.resize(d);
  dz_dense_.resize(d);
}

void PolarIntegrator::reset(double s0, const Eigen::Ref<const Vector>& y0, double initial_step) {
  y_ = y0;
  if (!rotating()) {
    active_->reset(s0, y0, initial_step);
    return;
  }
  frame_->anchor(s0, y0, z_);
  active_->reset(s0, z_, initial_step);
}

Integrator::Outcome PolarIntegrator::step(double s_limit) {
  if (rotating()) z_start_ = active_->y();
  bound_ready_ = false;
  const auto outcome = active_->step(s_limit);
  if (!rotating()) {
    y_ = active_->y();
  } else {
    frame_->to_polar(active_->s(), active_->y().data(), y_.data());
  }
  return outcome;
}

void PolarIntegrator::dense(double s, Eigen::Ref<Vector> out, int derivative) const {
  if (!rotating()) {
    active_->dense(s, out, derivative);
    return;
  }
  active_->dense(s, z_dense_, 0);
  if (derivative == 0) {
    frame_->to_polar(s, z_dense_.data(), out.data());
    return;
  }
  active_->dense(s, dz_dense_, 1);
  frame_->to_polar_rate(s, z_dense_.data(), dz_dense_.data(), out.data());
}

double PolarIntegrator::control_bound(double s) {
  if (!rotating()) return std::numeric_limits<double>::infinity();
  if (!bound_ready_) {
    frame_->bound_step(active_->s(), z_start_.data(), active_->y().data());
    bound_ready_ = true;
  }
  return frame_->control_bound(s);
}

}  // namespace ptsim::simulation
