#include "simulation/centred_polar_integrator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "math/dilation.hpp"
#include "math/homogeneous_norm.hpp"

namespace ptsim::simulation {

// The loop in y = ((t - t0) / (T e^rho0), rho - rho0, theta) and sigma (the header). Roots: the
// physical loop's (at (t, w)), then t - t_limit (increasing).
class CentredPolarIntegrator::PolarLoop final : public OdeSystem {
 public:
  // `with_roots` false: no root functions (the dense output's probe, below).
  PolarLoop(PhysicalClosedLoop& loop, const HomogeneousCoordinates& c, bool with_roots)
      : with_roots_(with_roots),
        loop_(loop),
        lambda_(c.lambda),
        P_(c.gains.PT),
        T_(c.gains.T),
        norm_(math::Dilation(c.gains.Gd), c.gains.PT) {
    const auto n = lambda_.size();
    w_.resize(n);
    dw_.resize(n);
    v_.resize(n);
    gt_.resize(n);
    u_.resize(n + 1);
    du_.resize(n + 1);
    m_.resize(n + 1);
  }

  // Anchors y = 0 at (t0, x_hat0 = S w0): writes theta0 into y (size n + 2).
  void anchor(double t0, const double* w0, Eigen::Ref<Vector> y) {
    const auto n = lambda_.size();
    t0_ = t0;
    // The law's own normalisation c (||x0||, fxt max{||x0||, 1}): its homogeneous time scale.
    const double c = loop_.workspace().normalization;
    N0_ = c > 0 ? c : loop_.x0_norm();
    const Vector z = Eigen::Map<const Vector>(w0, n) * (loop_.scale() / N0_);
    Vector theta(n);
    rho0_ = norm_.projection(z, theta).log_value;
    time_scale_ = T_ * std::exp(rho0_);
    y.setZero();
    y.tail(n) = theta;
    rest_modes_ = nullptr;  // a new held value starts in the fixed coordinates
  }
  // The rest point's frame (the header, "The rest point's frame"): from sigma_c on, the state's
  // last n + 1 components are phi with u = (rho - rho0, theta) = u* + e^{(sigma - sigma_c) J} phi.
  bool in_rest_frame() const { return rest_modes_ != nullptr; }
  void enter_rest_frame(const control::ModalExponential* modes, const Vector& u_star,
                        double sigma_c) {
    rest_modes_ = modes;
    u_star_ = u_star;
    sigma_c_ = sigma_c;
  }
  double frame_age(double sigma) const { return sigma - sigma_c_; }
  // Back to the fixed coordinates at sigma (the same state).
  void leave_rest_frame(double sigma, Eigen::Ref<Vector> y) {
    polar_state(sigma, y.data(), u_);
    y.tail(u_.size()) = u_;
    rest_modes_ = nullptr;
  }
  // Moves the frame's origin to sigma (the same state): phi = u - u*.
  void rebase(double sigma, Eigen::Ref<Vector> y) {
    polar_state(sigma, y.data(), u_);
    y.tail(u_.size()) = u_ - u_star_;
    sigma_c_ = sigma;
  }
  // u = (rho - rho0, theta) at (sigma, y) in either coordinates.
  void polar_state(double sigma, const double* y, Eigen::Ref<Vector> u) const {
    const Eigen::Map<const Vector> phi(y + 1, u.size());
    if (rest_modes_) {
      rest_modes_->rotate(sigma - sigma_c_, phi, u);
      u += u_star_;
    } else {
      u = phi;
    }
  }
  // (rho - rho0, theta) of w (the anchor's projection, as anchor() does).
  void polar_of(const Vector& w, Eigen::Ref<Vector> u) const {
    const auto n = lambda_.size();
    const Vector z = w * (loop_.scale() / N0_);
    Vector theta(n);
    u[0] = norm_.projection(z, theta).log_value - rho0_;
    u.tail(n) = theta;
  }
  void set_limit(double t_limit) { t_limit_ = t_limit; }
  // The anchor of `other`, and the workspace the law is evaluated on (null: the run's).
  void copy_anchor(const PolarLoop& other) {
    t0_ = other.t0_;
    rho0_ = other.rho0_;
    N0_ = other.N0_;
    time_scale_ = other.time_scale_;
    rest_modes_ = other.rest_modes_;
    u_star_ = other.u_star_;
    sigma_c_ = other.sigma_c_;
  }
  void use_workspace(control::ControllerWorkspace* ws) { ws_ = ws; }
  double time(const double* y) const { return t0_ + time_scale_ * y[0]; }
  double anchor_time() const { return t0_; }
  double time_scale() const { return time_scale_; }
  // w = x_hat / S at (sigma, y).
  void to_w(double sigma, const double* y, Eigen::Ref<Vector> w) const {
    polar_state(sigma, y, u_);
    const double rho = rho0_ + u_[0];
    const double k = N0_ / loop_.scale();
    for (Eigen::Index i = 0; i < w.size(); ++i) w[i] = k * std::exp(lambda_[i] * rho) * u_[1 + i];
  }
  // dw/dt at (sigma, y) from dy/dsigma (the dense output's derivative); in the rest point's frame
  // u' = J~ e^{(sigma - sigma_c) J} phi + e^{(sigma - sigma_c) J} phi'.
  void to_w_rate(double sigma, const double* y, const double* dy, Eigen::Ref<Vector> dw) const {
    const auto n1 = u_.size();
    polar_state(sigma, y, u_);
    if (rest_modes_) {
      rest_modes_->rotate(sigma - sigma_c_, Eigen::Map<const Vector>(y + 1, n1), m_);
      rest_modes_->apply_generator(m_, du_);
      rest_modes_->rotate(sigma - sigma_c_, Eigen::Map<const Vector>(dy + 1, n1), m_);
      du_ += m_;
    } else {
      du_ = Eigen::Map<const Vector>(dy + 1, n1);
    }
    const double rho = rho0_ + u_[0];
    const double k = N0_ / loop_.scale() / (time_scale_ * dy[0]);
    for (Eigen::Index i = 0; i < dw.size(); ++i)
      dw[i] = k * std::exp(lambda_[i] * rho) * (lambda_[i] * u_[1 + i] * du_[0] + du_[1 + i]);
  }

  int dimension() const override { return static_cast<int>(lambda_.size()) + 2; }
  int root_count() const override { return with_roots_ ? loop_.root_count() + 1 : 0; }
  std::vector<int> root_directions() const override {
    if (!with_roots_) return {};
    std::vector<int> d = loop_.root_directions();
    d.push_back(+1);
    return d;
  }
  int rhs(double sigma, const double* y, double* dy) override {
    const auto n = lambda_.size();
    to_w(sigma, y, w_);
    const int flag = ws_ ? loop_.rhs_with(time(y), w_.data(), dw_.data(), *ws_)
                         : loop_.rhs(time(y), w_.data(), dw_.data());
    if (flag != 0) return flag;
    // v = d(-rho) x_hat' / N0, x_hat' = S w'.
    const double rho = rho0_ + u_[0];
    const double k = loop_.scale() / N0_;
    const auto theta = u_.tail(n);  // set by to_w
    for (Eigen::Index i = 0; i < n; ++i) v_[i] = k * std::exp(-lambda_[i] * rho) * dw_[i];
    gt_ = lambda_.cwiseProduct(theta);
    const double rho_t = theta.dot(P_ * v_) / theta.dot(P_ * gt_);
    const double g = T_ * std::exp(rho);  // dt/dsigma
    dy[0] = std::exp(u_[0]);              // g / (T e^rho0)
    Eigen::Map<Vector> du(dy + 1, n + 1);
    du[0] = g * rho_t;
    du.tail(n) = g * (v_ - gt_ * rho_t);
    if (rest_modes_) {
      // phi' = e^{-(sigma - sigma_c) J} (u' - J~ u~), u~ = e^{(sigma - sigma_c) J} phi: the
      // field's part beyond the rest point's linearisation, carried back to sigma_c.
      rest_modes_->rotate(sigma - sigma_c_, Eigen::Map<const Vector>(y + 1, n + 1), m_);
      rest_modes_->apply_generator(m_, du_);
      m_ = du - du_;
      rest_modes_->rotate(-(sigma - sigma_c_), m_, du);
    }
    return 0;
  }
  int roots(double sigma, const double* y, double* g) override {
    if (!with_roots_) return 0;
    to_w(sigma, y, w_);
    const int flag = loop_.roots(time(y), w_.data(), g);
    // (t - t_limit) / (dt/dsigma): slope ~1 in sigma. Unscaled, its slope e^(rho - rho0) is ~1e-4
    // near the rest point, below the root finding's resolution ("root at and very near").
    g[loop_.root_count()] = (y[0] - (t_limit_ - t0_) / time_scale_) * std::exp(-u_[0]);
    return flag;
  }

 private:
  bool with_roots_;
  PhysicalClosedLoop& loop_;
  const control::ModalExponential* rest_modes_ = nullptr;  // e^{s J}, or null: fixed
  Vector u_star_;
  double sigma_c_ = 0;
  control::ControllerWorkspace* ws_ = nullptr;
  Vector lambda_;
  Matrix P_;
  double T_;
  math::HomogeneousNorm norm_;
  double t0_ = 0, rho0_ = 0, N0_ = 1, time_scale_ = 1;
  double t_limit_ = std::numeric_limits<double>::infinity();
  Vector w_, dw_, v_, gt_;
  mutable Vector u_, du_, m_;
};

namespace {
// The range of theta's components beyond which their absolute tolerance grows with the range.
// On the unit sphere theta^T P_T theta = 1 component i reaches sqrt((P_T^-1)_ii): O(1) on every
// library plant (at most 12.4, the stiff plant) but the ten-integrator chain, whose P_T spans
// ~16 decades (ranges up to 2,389, theta ~1e3 with alternating signs at its hand-over). There the
// loop's rate rho_t = theta^T P_T v / theta^T P_T G theta cancels terms ~1e6 times the result,
// and the one absolute tolerance (~1.6e-10 at rtol 1e-12 under the factors) sat at the rounding
// of the right-hand side: DOP853's steps fell ~100x, in proportion to the tolerance (factor 1 /
// 10 / 100 on it: 7,192 / ~800 / ~100 steps in one held value; ct and fxt under noise 1e-6
// ||x0|| held 1e-2: ~1,000 steps per held value while ||x_hat|| >~ N0, ~20 after), where the
// same held value cost Adams in t 429. So the tolerance of such a component is the absolute
// one times range / kThetaRange, i.e. relative to its range; ranges within kThetaRange keep it
// (every other library plant: bitwise unchanged). Measured (tools/plant_audit.py, T = 1, the
// chain, with the hand-over's held value in these coordinates, simulator.cpp): kThetaRange 1 /
// 10 / 20 / 30 / 100: ct noise 1e-6 held 1e-2 2,292 / 2,626 / 2,699 / 2,786 / 3,115 steps (6,555
// without), held 1e-1 2,471 / 2,748 / 2,807 / 2,941 / 3,615 (9,904 without, 3,143 with Adams'
// hand-over). 20: above the library's well-conditioned ranges with margin.
constexpr double kThetaRange = 20;

ToleranceSettings polar_tolerances(const ToleranceSettings& physical, const Matrix& P, int n) {
  ToleranceSettings s;
  // One absolute tolerance on every O(1) component (the header); the relative one is a tiny
  // fraction of it, so that rho's size (|rho - rho0| up to ~10) does not loosen rho's.
  s.rtol = 1e-3 * physical.rtol;
  s.atol.assign(n + 2, physical.rtol);
  const Matrix P_inv = P.inverse();
  for (int i = 0; i < n; ++i)
    s.atol[2 + i] *= std::max(1.0, std::sqrt(std::max(0.0, P_inv(i, i))) / kThetaRange);
  return s;
}
}  // namespace

CentredPolarIntegrator::CentredPolarIntegrator(PhysicalClosedLoop& loop,
                                               const HomogeneousCoordinates& coordinates,
                                               const ToleranceSettings& physical, double loosening,
                                               ErkTable table)
    : Integrator(loop, physical),
      loop_(loop),
      polar_(std::make_unique<PolarLoop>(loop, coordinates, true)),
      probe_loop_(std::make_unique<PolarLoop>(loop, coordinates, false)),
      rtol_(physical.rtol),
      loosening_(loosening) {
  const int n = loop.dimension();
  // Tried before DOP853 (the header): Fehlberg 8(7) (its samples accurate by accurate_state) ct /
  // fxt noise 1e-6 ||x0|| held 1e-2 8,289 -> 6,683 / 12,057 -> 9,610 steps but 1.38x the
  // evaluations, CPU 1.20x the session's starting binary against 0.93x (ptsim run, 11 runs minus
  // 1, medians of 3); Verner 6(5) 11,786 / 17,096: not used.
  ErkSettings settings = erk_settings(polar_tolerances(physical, coordinates.gains.PT, n));
  settings.table = table;
  inner_ = std::make_unique<ErkIntegrator>(*polar_, settings);
  phase_factor_ = loosening_;
  inner_->set_tolerance_factor(loosening_);
  probe_ = std::make_unique<ErkIntegrator>(*probe_loop_, settings);
  probe_loop_->use_workspace(&probe_ws_);
  z_.resize(n + 2);
  dz_.resize(n + 2);
  za_.resize(n + 2);
  w_.resize(n);
}

CentredPolarIntegrator::~CentredPolarIntegrator() = default;

void CentredPolarIntegrator::begin_run() {
  inner_->begin_run();
  probe_->begin_run();
  started_ = false;
}

Integrator::Counters CentredPolarIntegrator::counters() const {
  return Counters{inner_->steps(),
                  inner_->rhs_evaluations() + probe_->rhs_evaluations() + rest_evaluations_};
}

void CentredPolarIntegrator::restart(double t0, double initial_step) {
  // The polar state is anchored at the jump; the step in sigma is kept from the last held value
  // (the transients are alike in sigma); the first one is the physical phase's step in t.
  polar_->anchor(t0, state_data(), z_);
  rest_frame_refused_ = false;
  double h = started_ ? inner_->last_step() : initial_step / polar_->time_scale();
  if (!(h > 0)) h = 0.0;
  h = std::min(h, kMaxSigmaStep);
  inner_->reset(0.0, z_, h);
  started_ = true;
  t_prev_ = t0;
  sigma_prev_ = 0.0;
  last_step_ = 0.0;
}

Integrator::Advance CentredPolarIntegrator::advance(double t_limit, double& t_out) {
  polar_->set_limit(t_limit);
  Advance a;
  const double sigma0 = inner_->s();
  const double step_bound =
      polar_->in_rest_frame() ? std::min(kMaxSigmaStep, 1.0 / rest_growth_) : kMaxSigmaStep;
  if (polar_->in_rest_frame() && inner_->last_step() < kRestFrameShrink * rest_entry_step_) {
    // Its steps fell below the fixed coordinates' (the fast-mode plant's rest points before T,
    // fxt noise 1e-1 ||x0|| held 1e-2: 1e-4 of the entry's, the step limit at t = 0.85, where its
    // field's rounding, through gains of 5e7, dominates phi'): the fixed coordinates again.
    z_ = inner_->y();
    polar_->leave_rest_frame(sigma0, z_);
    inner_->reset(sigma0, z_, rest_entry_step_);
    rest_frame_refused_ = true;
  } else if (polar_->in_rest_frame() &&
             polar_->frame_age(sigma0) * rest_growth_ > kRestFrameRebase) {
    // e^{-(sigma - sigma_c) J} amplifies the rounding of the field in phi' (measured: steps
    // ~1.5x longer per 15 steps without it, dc motor fxt T = 100 noise 1e-3 held 1e-2 79,718
    // steps against 64,791 at 0.3, 65,751 at 1, 69,720 at 3, 72,080 at 0.1).
    // The restart takes the step the controller proposed after the last one, not the last one
    // itself: otherwise, once every step is long enough to rebase before the next, each restarts
    // at the same length and the steps stop growing (dc motor fxt T = 100 noise 1e-3 held 1e-2:
    // runs of 20-30 equal steps in t per held value at the end of the frame). Measured
    // (tools/plant_audit.py, steps): T = 100 fxt noise 1e-3 / 1e-6 held 1e-2, 14 runs, 286,167 ->
    // 280,317 (cart-pole 1e-6 24,449 -> 21,660, dc motor 39,994 -> 38,850 / 17,519 -> 16,855,
    // none dearer); T = 1, 162 pt / ct / fxt runs, 214,871 -> 212,868, none > 2 % dearer. Against
    // the physical-time reference (noise_fidelity_plants_test.cpp, dc motor fxt T = 100 noise
    // 1e-3 held 1e-2, seed 7, horizon 60 / 120): 5.8e-9 -> 2.2e-8 / 1.5e-8 -> 2.6e-8 ||x0||
    // (the steps now at the tolerance the frame is given, no longer below it). Under ct (cart-pole
    // / triple integrator, T = 100, noise 1e-6 ||x0|| held T/100) the last step had frozen them at
    // 0.0245 / 0.0247 in t for ~25 steps per held value, h |mu| ~ 3.2 / 3.7 with d falling 100x.
    z_ = inner_->y();
    polar_->rebase(sigma0, z_);
    inner_->reset(sigma0, z_, inner_->next_step());
  }
  follow_collapse(t_limit);
  auto outcome = inner_->step(sigma0 + step_bound);
  if (outcome == Outcome::failure && !retried_) {
    // ARKODE refuses a root function that is zero at a returned root and a rounding step beyond
    // it ("Root found at and very near", ARK_ILL_INPUT): an epsilon level grazed by the swing,
    // flat in sigma (ct, noise 1e-6 held 1e-2 at t = 1.9313: three crossings of r = 1e-3 within
    // 7e-4 T). A restart at the root (which ignores roots at its first point) continues past it.
    retried_ = true;
    inner_->reset(sigma0, inner_->y(), inner_->last_step());
    outcome = inner_->step(sigma0 + step_bound);
  }
  if (outcome != Outcome::failure) retried_ = false;
  if (outcome == Outcome::failure) {
    a.flag = -1;
    return a;
  }
  z_ = inner_->y();
  double t = polar_->time(z_.data());
  Eigen::Map<Vector> w(state_data(), loop_.dimension());
  const double t_start = t_prev_;
  sigma_prev_ = sigma0;
  if (outcome == Outcome::root) {
    const auto& found = inner_->roots_found();
    const int m = loop_.root_count();
    for (int i = 0; i < m; ++i) {
      roots_found_[i] = found[i];
      if (found[i] != 0) a.root = true;
    }
    // ARKODE's state at a root is its cubic interpolant's: the state there is recomputed on the
    // step itself (accurate_state), and at the stop time t(sigma) = t_limit exactly.
    if (found[m] != 0) {
      a.stop_time = true;
      last_step_ = t_limit - t_start;
      t_prev_ = t_limit;
      dense(t_limit, w, 0);
      t_out = t_limit;
      return a;
    }
    accurate_state(inner_->s(), z_);
    t = std::min(polar_->time(z_.data()), t_limit);
  }
  polar_->to_w(inner_->s(), z_.data(), w);
  last_step_ = t - t_start;
  t_prev_ = t;
  t_out = t;
  return a;
}

void CentredPolarIntegrator::follow_collapse(double t_limit) {
  double gain = 1.0;
  if (!polar_->in_rest_frame() &&
      t_limit - polar_->anchor_time() >= kCollapseTimeScales * polar_->time_scale()) {
    const double below = std::max(-inner_->y()[1] - kCollapseOnset, 0.0);  // rho0 - rho - onset
    gain = std::min(std::exp(kCollapseExponent * below), kCollapseGainMax);
  }
  if (gain == collapse_gain_) return;
  collapse_gain_ = gain;
  inner_->set_tolerance_factor(phase_factor_ * gain);
}

bool CentredPolarIntegrator::in_rest_frame() const { return polar_->in_rest_frame(); }

bool CentredPolarIntegrator::enter_rest_frame(const math::Vector& w_star) {
  if (polar_->in_rest_frame() || !started_ || rest_frame_refused_) return false;
  rest_frame_refused_ = true;  // until it is entered, or the next held value (restart)
  const Eigen::Index n1 = loop_.dimension() + 1;
  const double sigma = inner_->s();
  // u* and the Jacobian of the polar loop's (rho, theta) rates there, by central differences
  // (steps kRestFrameDifference of the O(1) components), in the fixed coordinates.
  Vector u_star(n1), y(n1 + 1), fp(n1 + 1), fm(n1 + 1);
  polar_->polar_of(w_star, u_star);
  Matrix J(n1, n1);
  probe_ws_ = loop_.workspace();
  probe_loop_->copy_anchor(*polar_);
  y[0] = 0.0;
  for (Eigen::Index j = 0; j < n1; ++j) {
    y.tail(n1) = u_star;
    y[1 + j] += kRestFrameDifference;
    if (probe_loop_->rhs(sigma, y.data(), fp.data()) != 0) return false;
    y[1 + j] -= 2 * kRestFrameDifference;
    if (probe_loop_->rhs(sigma, y.data(), fm.data()) != 0) return false;
    J.col(j) = (fp.tail(n1) - fm.tail(n1)) / (2 * kRestFrameDifference);
  }
  rest_evaluations_ += 2 * n1;
  if (!J.allFinite()) return false;
  rest_modes_ = control::ModalExponential(J, control::HomogeneousFlow::kMaxEigenbasisCondition);
  if (!rest_modes_.has_eigenbasis()) return false;
  // Where it pays (kRestFrameTurns) and where its steps are not bounded below the current one by
  // e^{-(sigma - sigma_c) J}'s growth (advance(): a step of at most 1 / max|Re mu|; the fast-mode
  // plant's stiff rest points, |Re mu| h >> 1, went to the step limit before T).
  const double growth = rest_modes_.eigenvalues().real().cwiseAbs().maxCoeff();
  const double turning = rest_modes_.eigenvalues().imag().cwiseAbs().maxCoeff();
  const double h = inner_->last_step();
  if (!(turning >= kRestFrameTurns * growth) || !(growth * h <= 1.0) ||
      !(turning * h >= kRestFrameStepTurn))
    return false;
  rest_growth_ = growth;
  rest_entry_step_ = inner_->last_step();
  rest_frame_refused_ = false;
  // phi at sigma_c = sigma: u - u* (e^{0 J} = I).
  z_ = inner_->y();
  z_.tail(n1) -= u_star;
  polar_->enter_rest_frame(&rest_modes_, u_star, sigma);
  inner_->reset(sigma, z_, inner_->last_step());
  return true;
}

double CentredPolarIntegrator::sigma_at(double t) const {
  // t(sigma) increases (dt/dsigma = T e^rho > 0): Newton on the interpolant's first component,
  // kept inside the step's bracket (bisection where Newton leaves it).
  double lo = sigma_prev_, hi = inner_->s();
  const double t0 = t_prev_ - last_step_;
  if (!(t > t0)) return lo;
  if (!(t < t_prev_)) return hi;
  double s = lo + (hi - lo) * (t - t0) / (t_prev_ - t0);
  for (int it = 0; it < 60; ++it) {
    inner_->dense(s, z_, 0);
    const double f = polar_->time(z_.data()) - t;
    if (f == 0) break;
    (f > 0 ? hi : lo) = s;
    inner_->dense(s, dz_, 1);
    double next = s - f / (polar_->time_scale() * dz_[0]);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - s) <= 1e-15 * std::max(1.0, std::abs(s))) {
      s = next;
      break;
    }
    s = next;
  }
  return s;
}

// The state at sigma inside the method's last internal step [tn - h, tn], to the integration's
// own accuracy: one more solve by the same method from the step's start (where the interpolant
// is the step's own state), on a copy of the run's controller workspace. ARKODE's cubic Hermite
// interpolant (erk_integrator.cpp: degrees 4 and 5 would evaluate the run's law) was off by up to
// 5e-7 ||x0|| at samples inside the long steps in sigma (ct, noise 1e-6 ||x0|| held 1e-2), 30x
// the integration's error.
void CentredPolarIntegrator::accurate_state(double sigma, math::Vector& out) const {
  const double tn = inner_->current_time();
  const double sa = tn - inner_->last_step();
  if (!(sigma < tn)) {
    inner_->dense(tn, out, 0);
    return;
  }
  inner_->dense(sa, za_, 0);
  if (!(sigma > sa)) {
    out = za_;
    return;
  }
  probe_ws_ = loop_.workspace();
  probe_loop_->copy_anchor(*polar_);
  probe_->set_tolerance_factor(inner_->tolerance_factor());
  probe_->reset(sa, za_, sigma - sa);
  while (probe_->s() < sigma) {
    if (probe_->step(sigma) == Outcome::failure) {  // keep the interpolant's value
      inner_->dense(sigma, out, 0);
      return;
    }
  }
  out = probe_->y();
}

void CentredPolarIntegrator::dense(double t, Eigen::Ref<math::Vector> out, int derivative) const {
  const double s = sigma_at(t);
  if (derivative == 0) {
    // The state at sigma on the step itself, then to t to first order (t(sigma) - t is the
    // interpolant's error in t, ~1e-12 of the step: its square is far below rounding).
    accurate_state(s, z_);
    polar_->to_w(s, z_.data(), out);
    const double dt = t - polar_->time(z_.data());
    probe_loop_->copy_anchor(*polar_);
    if (dt != 0 && probe_loop_->rhs(s, z_.data(), dz_.data()) == 0) {
      polar_->to_w_rate(s, z_.data(), dz_.data(), w_);
      out += dt * w_;
    }
    return;
  }
  inner_->dense(s, z_, 0);
  if (derivative != 1) throw std::invalid_argument("CentredPolarIntegrator: derivative 0 or 1");
  inner_->dense(s, dz_, 1);
  polar_->to_w_rate(s, z_.data(), dz_.data(), out);
}

void CentredPolarIntegrator::dense_estimate(double t, Eigen::Ref<math::Vector> out) const {
  const double s = sigma_at(t);
  inner_->dense(s, z_, 0);
  polar_->to_w(s, z_.data(), out);
}

std::string CentredPolarIntegrator::flag_name(int /*flag*/) const {
  return inner_->failure_message();
}

void CentredPolarIntegrator::apply_tolerances(double rtol) {
  phase_factor_ = loosening_ * rtol / rtol_;
  inner_->set_tolerance_factor(phase_factor_ * collapse_gain_);
}

}  // namespace ptsim::simulation
