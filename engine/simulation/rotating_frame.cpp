#include "simulation/rotating_frame.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <stdexcept>

namespace ptsim::simulation {

using K = PolarClosedLoop;

RotatingFrame::RotatingFrame(PolarClosedLoop& loop, const control::ModalExponential& flow,
                             const HomogeneousCoordinates& c, Matrix basis)
    : loop_(loop),
      flow_(flow),
      norm_(math::Dilation(c.gains.Gd), c.gains.PT),
      lambda_(c.lambda),
      W_(std::move(basis)) {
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
  // The modes in theta: W^{-1} V (V: the flow's eigenvectors in the frame's basis psi = W theta).
  Eigen::MatrixXcd V = flow_.eigenvectors();
  if (W_.size() != 0) {
    W_inv_ = W_.inverse();
    V = W_inv_.cast<std::complex<double>>() * V;
    for (Vector* v : {&q_, &p_, &w2_, &dq_}) v->resize(d - K::kTheta);
    const double T = c.gains.T;
    A0_psi_ = T * (W_ * (c.A + c.B * c.gains.K0) * W_inv_);
    BKT_psi_ = T * (W_ * c.B) * (c.gains.KT * W_inv_);
    H_ = W_ * c.gains.Gd * W_inv_;
    psi_norm_ = std::make_unique<math::HomogeneousNorm>(math::Dilation(H_),
                                                        Matrix::Identity(H_.rows(), H_.cols()));
  }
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
  if (W_.size() != 0) {  // psi = W theta_c, and rho0 takes -a0 (frame_polar)
    v_ = z0.tail(v_.size());
    z0.tail(v_.size()).noalias() = W_ * v_;
    rho0_ -= psi_norm_->evaluate(z0.tail(v_.size()), 0.0).log_value;
  }
}

void RotatingFrame::frame_polar(double sigma, const double* z, double* yc) const {
  const double s = sigma - sigma0_;
  const auto n = v_.size();
  // e^rho0 (1 - e^-s) as -expm1(-s): exact for the short s after a restart.
  yc[K::kTau] = tau0_ + std::exp(rho0_) * -std::expm1(-s) + z[K::kTau];
  yc[K::kRho] = rho0_ - s + z[K::kRho];
  Eigen::Map<Vector> theta(yc + K::kTheta, n);
  if (W_.size() == 0) {
    flow_.rotate(s, Eigen::Map<const Vector>(z + K::kTheta, n), theta);
    return;
  }
  // p = pi(psi) (psi = d(a) p, |p| = 1), rho += a, theta = W^{-1} e^{s S} p
  const Eigen::Map<const Vector> psi(z + K::kTheta, n);
  a_frame_ = psi_norm_->log_near_unit(psi, kFrameProjectionError);
  if (std::isfinite(a_frame_)) {
    psi_norm_->small_dilation(a_frame_, psi, p_);
  } else {
    a_frame_ = psi_norm_->projection(psi, p_, 0.0).log_value;
  }
  yc[K::kRho] += a_frame_;
  flow_.rotate(s, p_, q_);
  theta.noalias() = W_inv_ * q_;
}

void RotatingFrame::frame_polar_rate(double sigma, const double* z, const double* dz,
                                     double* dyc) const {
  const double s = sigma - sigma0_;
  const auto n = v_.size();
  dyc[K::kTau] = dz[K::kTau] + std::exp(rho0_ - s);
  dyc[K::kRho] = dz[K::kRho] - 1.0;
  // theta' = e^{s M} (phi' + M~ phi)
  flow_.apply_generator(Eigen::Map<const Vector>(z + K::kTheta, n), w_);
  Eigen::Map<Vector> dtheta(dyc + K::kTheta, n);
  if (W_.size() == 0) {
    w_ += Eigen::Map<const Vector>(dz + K::kTheta, n);
    flow_.rotate(s, w_, dtheta);
    return;
  }
  // After frame_polar at z: psi = d(a) p gives d(-a) psi' = a' H p + p' with p^T p' = 0, and
  // theta' = W^{-1} (S~ q + e^{s S} p'), rho' = eta' - 1 + a'.
  psi_norm_->small_dilation(a_frame_, Eigen::Map<const Vector>(dz + K::kTheta, n), w2_);
  dq_.noalias() = H_ * p_;
  const double da = p_.dot(w2_) / p_.dot(dq_);
  dyc[K::kRho] += da;
  w2_ -= da * dq_;
  flow_.rotate(s, w2_, dq_);
  flow_.apply_generator(q_, w2_);
  w2_ += dq_;
  dtheta.noalias() = W_inv_ * w2_;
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
  if (W_.size() != 0) return rhs_psi(s, z, dz);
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

// The nominal polar loop in the basis psi (rotating_frame.hpp): at q = W theta_c on the unit
// sphere, w = T (A0 + B K_T) theta_c in psi (the homogeneous law u = K0 x + c K_T pi(x / c),
// eqs. PT_hom_control, PT_hom_control_robust, FxT_hom_control, with A = A0 - B K0 cancelled
// exactly), rho' = q^T w / q^T H q and q' = w - rho' H q. The frame runs nominal loops only
// (PolarIntegrator), from rho_c <= 0 with rho_c' = -1: inside the unit ball of c, where ct and
// fxt are the homogeneous law too (on its boundary the linear one equals it).
int RotatingFrame::rhs_psi(double s, const double* z, double* dz) {
  const auto n = v_.size();
  // The law at pi(q): q leaves the sphere by the rounding of e^{s S} only.
  double b = psi_norm_->log_near_unit(q_, kFrameProjectionError);
  if (!std::isfinite(b)) b = 0.0;
  psi_norm_->small_dilation(b, q_, w2_);
  dq_.noalias() = BKT_psi_ * w2_;
  dq_.noalias() += A0_psi_ * q_;
  w2_.noalias() = H_ * q_;
  const double drho = q_.dot(dq_) / q_.dot(w2_);
  dq_ -= drho * w2_;
  dz[K::kTau] = std::exp(rho0_ - s) * std::expm1(z[K::kRho] + a_frame_);
  dz[K::kRho] = drho + 1.0;
  // p' = e^{-s S} (q' - S~ q), psi' = d(a) p' (a = ln||psi||_d stays constant).
  flow_.apply_generator(q_, w2_);
  dq_ -= w2_;
  flow_.rotate(-s, dq_, w2_);
  psi_norm_->small_dilation(-a_frame_, w2_, Eigen::Map<Vector>(dz + K::kTheta, n));
  for (int i = 0; i < dimension(); ++i)
    if (!std::isfinite(dz[i])) return 1;
  return 0;
}

int RotatingFrame::roots(double sigma, const double* z, double* g) {
  to_polar(sigma, z, y_.data());
  return loop_.roots(sigma, y_.data(), g);
}

PolarIntegrator::PolarIntegrator(PolarClosedLoop& loop, const HomogeneousCoordinates& c,
                                 const CvodeSettings& settings, bool rotating,
                                 std::unique_ptr<Integrator> fixed,
                                 const std::function<std::unique_ptr<Integrator>(OdeSystem&)>& scaled)
    : fixed_(std::move(fixed)) {
  if (scaled) {
    // The fixed frame in the law's scale: the frame of the zero generator (rotating_frame.hpp).
    const auto n = c.lambda.size();
    zero_modes_ = control::ModalExponential(Matrix::Zero(n, n), RotatingFrame::kMaxEigenbasisCondition);
    scaled_frame_ = std::make_unique<RotatingFrame>(loop, zero_modes_, c, Matrix());
    scaled_ = scaled(*scaled_frame_);
  }
  if (rotating) {
    flow_ = std::make_unique<control::HomogeneousFlow>(c.A, c.B, c.gains);
    if (flow_->has_eigenbasis() &&
        flow_->eigenbasis_condition() <= RotatingFrame::kMaxEigenbasisCondition) {
      frame_ = std::make_unique<RotatingFrame>(loop, flow_->modes(), c, Matrix());
    } else {
      // The P_T-orthonormal basis psi = W theta, P_T = W^T W (Cholesky), rotating with the skew
      // part of S = W M_T W^{-1} (rotating_frame.hpp).
      const Matrix W = Eigen::LLT<Matrix>(c.gains.PT).matrixU();
      const Matrix S = W * flow_->MT() * W.inverse();
      psi_modes_ = control::ModalExponential(0.5 * (S - S.transpose()),
                                             RotatingFrame::kMaxEigenbasisCondition);
      if (psi_modes_.has_eigenbasis())
        frame_ = std::make_unique<RotatingFrame>(loop, psi_modes_, c, W);
    }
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

RotatingFrame* PolarIntegrator::active_frame() const {
  if (active_ == rotating_.get()) return frame_.get();
  if (active_ == scaled_.get()) return scaled_frame_.get();
  return nullptr;
}

CvodeIntegrator* PolarIntegrator::stiff_capable() const {
  auto* cvode = dynamic_cast<CvodeIntegrator*>(active_);
  return cvode && cvode->can_use_stiff() ? cvode : nullptr;
}

void PolarIntegrator::use_stiff(bool on) {
  CvodeIntegrator* cvode = stiff_capable();
  if (cvode) {
    cvode->use_stiff(on);
  } else if (on) {
    throw std::logic_error("PolarIntegrator: the active integrator has no stiff alternative");
  }
}

bool PolarIntegrator::stiff_active() const {
  const CvodeIntegrator* cvode = stiff_capable();
  return cvode && cvode->stiff_active();
}

void PolarIntegrator::reset(double s0, const Eigen::Ref<const Vector>& y0, double initial_step) {
  y_ = y0;
  RotatingFrame* frame = active_frame();
  if (!frame) {
    active_->reset(s0, y0, initial_step);
    return;
  }
  frame->anchor(s0, y0, z_);
  active_->reset(s0, z_, initial_step);
}

Integrator::Outcome PolarIntegrator::step(double s_limit) {
  RotatingFrame* frame = active_frame();
  if (frame) z_start_ = active_->y();
  bound_ready_ = false;
  const auto outcome = active_->step(s_limit);
  if (!frame) {
    y_ = active_->y();
  } else {
    frame->to_polar(active_->s(), active_->y().data(), y_.data());
  }
  return outcome;
}

void PolarIntegrator::dense(double s, Eigen::Ref<Vector> out, int derivative) const {
  const RotatingFrame* frame = active_frame();
  if (!frame) {
    active_->dense(s, out, derivative);
    return;
  }
  active_->dense(s, z_dense_, 0);
  if (derivative == 0) {
    frame->to_polar(s, z_dense_.data(), out.data());
    return;
  }
  active_->dense(s, dz_dense_, 1);
  frame->to_polar_rate(s, z_dense_.data(), dz_dense_.data(), out.data());
}

bool PolarIntegrator::accurate_state(double s, Eigen::Ref<Vector> out) const {
  const RotatingFrame* frame = active_frame();
  if (!frame) return active_->accurate_state(s, out);
  if (!active_->accurate_state(s, z_dense_)) return false;
  frame->to_polar(s, z_dense_.data(), out.data());
  return true;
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
