#include "control/controller.hpp"

#include <cfloat>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "math/constants.hpp"

namespace ptsim::control {

namespace {

[[noreturn]] void throw_size(const char* who, const char* what, Eigen::Index expected,
                             Eigen::Index got) {
  std::ostringstream msg;
  msg << who << ": expected " << what << " of size " << expected << ", got " << got;
  throw math::InputError(msg.str());
}

// The Filippov set data of eq. Filippov_regularization: U0 = { c K_T v : v^T P_T v <= 1 } is the
// ellipsoid { u : u^T S^{-1} u <= c^2 } with S = K_T P_T^{-1} K_T^T (substitute v = P_T^{-1/2} w,
// |w| <= 1: U0 = c K_T P_T^{-1/2} B, whose shape matrix is S). S^{-1} is formed from the
// symmetric eigendecomposition S = Q diag(sigma) Q^T, inverting only sigma_i > m eps sigma_max
// (the usual pseudo-inverse threshold). For K_T of full row rank this is the inverse; otherwise U0
// is a flat ellipsoid inside range(S) and S^{-1} is the Moore-Penrose pseudo-inverse: margin()
// then measures only the component of u in range(S) (a u with a component outside range(S) is
// not in U0 but may get a margin >= 0). The designs of ptsim have K_T of full row rank.
// Returns an empty matrix when K_T = 0 (U0 = {0}).
Matrix filippov_shape_inverse(const Matrix& KT, const Matrix& PT) {
  const Eigen::LLT<Matrix> llt(PT);  // P_T is SPD (checked by HomogeneousNorm)
  Matrix S = KT * llt.solve(KT.transpose());
  S = (0.5 * (S + S.transpose())).eval();
  const Eigen::SelfAdjointEigenSolver<Matrix> es(S);
  const Vector& sigma = es.eigenvalues();
  const double sigma_max = sigma.size() > 0 ? sigma.maxCoeff() : 0.0;
  if (!(sigma_max > 0.0)) return Matrix();
  const double threshold = static_cast<double>(S.rows()) * DBL_EPSILON * sigma_max;
  Vector inv_sigma(sigma.size());
  for (Eigen::Index i = 0; i < sigma.size(); ++i)
    inv_sigma(i) = sigma(i) > threshold ? 1.0 / sigma(i) : 0.0;
  const Matrix& Q = es.eigenvectors();
  Matrix S_inv = Q * inv_sigma.asDiagonal() * Q.transpose();
  return (0.5 * (S_inv + S_inv.transpose())).eval();
}

// ---------------------------------------------------------------------------------------------
// pt, ct, fxt: u = K0 x + c K_T pi(x / c), pi(z) = d(-ln||z||_d) z, with the min{1,.} switch
// (ct, fxt). c K_T pi(x/c) = K_T d(-ln||x/c||_d) x: the projection is bounded (||pi|| = 1), so
// the law is evaluated in that form and never multiplies a huge d(-s) by a tiny x.
class HomogeneousLaw final : public Controller {
 public:
  HomogeneousLaw(ControllerKind kind, const FeedbackGains& g)
      : kind_(kind),
        K0_(g.K0),
        KT_(g.KT),
        K_lin_(g.K0 + g.KT),
        norm_(make_norm(g)),
        S_inv_(filippov_shape_inverse(g.KT, norm_.P())) {
    // The switch surface g = ln||x_hat/c||_d is -inf at x_hat = 0; a root finder needs a finite
    // value below g of every representable x != 0. ln of the smallest positive double (-744.4) is
    // not such a bound: on an eigen-axis of G_d with eigenvalue lambda_i, g = ln(x_i sqrt(p_ii))
    // / lambda_i, below -744.4 when p_ii < 1 or lambda_i < 1. A bound that holds: for x != 0 with
    // entries >= DBL_TRUE_MIN, ||x|| >= sqrt(lambda_min(P)) DBL_TRUE_MIN and, inside the unit
    // sphere, ln||x||_d >= ln||x|| / alpha (the bracket of HomogeneousNorm). The floor is that
    // bound minus 1 (more than the bracket's 1e-6 widening and the eigensolver's error in alpha).
    const double alpha = norm_.dilation().monotonicity_rates(norm_.P()).alpha;
    const double lambda_min = math::lambda_min_sym(norm_.P());
    log_floor_ = (std::log(DBL_TRUE_MIN) + 0.5 * std::log(lambda_min)) / alpha - 1.0;
  }

  ControllerKind kind() const override { return kind_; }
  Eigen::Index input_dimension() const override { return K0_.rows(); }

  ControllerWorkspace make_workspace() const override {
    ControllerWorkspace ws;
    ws.scaled.resize(K0_.cols());
    ws.projection.resize(K0_.cols());
    ws.surface_scaled.resize(K0_.cols());
    return ws;
  }

  void reset(const Eigen::Ref<const Vector>& x0_measured, ControllerWorkspace& ws) const override {
    const Eigen::Index n = K0_.cols();
    if (x0_measured.size() != n) throw_size("Controller::reset", "x0", n, x0_measured.size());
    if (!x0_measured.allFinite())
      throw math::InputError("Controller::reset: x0 has a non-finite entry");
    // ||x0|| = sqrt(x0^T P_T x0), the norm that induces ||.||_d (Theorem 1, part 3).
    const double x0_norm = math::quadratic_norm(norm_.P(), x0_measured);
    // fxt: c = max{||x0||, 1} (eq. FxT_hom_control) is >= 1 also for x0 = 0, so the formula is
    // used as written there; pt, ct with x0 = 0 have c = 0 and fall back to K0 x resp. u_lin.
    ws.normalization = kind_ == ControllerKind::fxt ? std::max(x0_norm, 1.0) : x0_norm;
    ws.warm_start_log = kNaN;
    ws.normalized_norm = kNaN;
    ws.ready = true;
  }

  void control(double /*t*/, const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> u,
               ControllerWorkspace& ws) const override {
    check_call(x, u, ws);
    const double c = ws.normalization;
    if (c == 0.0) {  // x0 = 0 (pt, ct): the laws the paper assigns
      if (kind_ == ControllerKind::pt) {
        u.noalias() = K0_ * x;
      } else {
        u.noalias() = K_lin_ * x;
      }
      ws.normalized_norm = kNaN;
      return;
    }
    ws.scaled = x / c;
    if (ws.scaled.isZero(0.0)) {
      // x_hat = 0 (or x_hat / c underflows to 0): the element of U0 closest to 0.
      u.setZero();
      ws.normalized_norm = 0.0;
      return;
    }
    // A non-converged norm (not seen for the designs of ptsim within 200 safeguarded Newton steps)
    // leaves the best iterate; a non-finite x_hat gives NaN and the integrator reports it.
    const math::NormResult r = norm_.projection(ws.scaled, ws.projection, ws.warm_start_log);
    ws.normalized_norm = r.value;
    if (std::isfinite(r.log_value)) ws.warm_start_log = r.log_value;  // for the next call
    if (kind_ != ControllerKind::pt && r.value >= 1.0) {
      // min{1, ||x/c||_d} = 1: d(0) = I, u = u_lin (exactly, not via pi(x/c) = x/c rounded).
      u.noalias() = K_lin_ * x;
      return;
    }
    u.noalias() = K0_ * x;
    ws.projection *= c;
    u.noalias() += KT_ * ws.projection;
  }

  // x/c = (scale/c) d(rho) theta = d(rho) theta' with theta' = (scale/c) theta, so
  // ln||x/c||_d = rho + ln||theta'||_d and pi(x/c) = d(-ln||theta'||_d) theta': for theta' near
  // the sphere both come from log_near_unit and small_dilation, without exponentials of the
  // dilation. Elsewhere (theta' off the sphere, e.g. fxt from ||x0|| < 1 where scale/c = ||x0||;
  // x0 = 0; x_hat underflowed to 0) control() decides.
  void control_polar(double t, const Eigen::Ref<const Vector>& x, double scale, double rho,
                     const Eigen::Ref<const Vector>& theta, Eigen::Ref<Vector> u,
                     ControllerWorkspace& ws) const override {
    check_call(x, u, ws);
    const double c = ws.normalization;
    const double s =
        c > 0.0 ? near_unit_log(scale / c, rho, theta, x, ws.scaled, ws.near_unit_error) : kNaN;
    if (!std::isfinite(s)) {
      control(t, x, u, ws);
      return;
    }
    const double log_r = rho + s;
    ws.normalized_norm = std::exp(log_r);
    ws.warm_start_log = log_r;
    if (kind_ != ControllerKind::pt && ws.normalized_norm >= 1.0) {
      u.noalias() = K_lin_ * x;  // as in control(): min{1, ||x/c||_d} = 1
      return;
    }
    norm_.small_dilation(s, ws.scaled, ws.projection);  // d(-s) theta'
    u.noalias() = K0_ * x;
    ws.projection *= c;
    u.noalias() += KT_ * ws.projection;
  }

  void switch_surfaces_polar(double t, const Eigen::Ref<const Vector>& x, double scale,
                             double rho, const Eigen::Ref<const Vector>& theta,
                             ControllerWorkspace& ws, double* g) const override {
    const double c = ws.normalization;
    const double s = kind_ != ControllerKind::pt && c > 0.0
                         ? near_unit_log(scale / c, rho, theta, x, ws.surface_scaled,
                                         ws.near_unit_error)
                         : kNaN;
    if (std::isfinite(s)) {
      g[0] = rho + s;
    } else {
      switch_surfaces(t, x, ws, g);
    }
  }

  FilippovSet filippov_set(const ControllerWorkspace& ws) const override {
    FilippovSet set;
    if (ws.normalization > 0.0 && S_inv_.size() > 0) {
      set.S_inv = S_inv_;
      set.radius = ws.normalization;
    }
    return set;
  }

  int switch_surface_count() const override { return kind_ == ControllerKind::pt ? 0 : 1; }

  void switch_surfaces(double /*t*/, const Eigen::Ref<const Vector>& x, ControllerWorkspace& ws,
                       double* g) const override {
    if (kind_ == ControllerKind::pt) return;
    const double c = ws.normalization;
    if (c == 0.0) {
      // ct with x0 = 0 is u_lin everywhere: no switch. A positive constant (the side where
      // ||x/c||_d >= 1) never changes sign.
      g[0] = 1.0;
      return;
    }
    ws.surface_scaled = x / c;
    if (ws.surface_scaled.isZero(0.0)) {
      g[0] = log_floor_;
      return;
    }
    g[0] = norm_.evaluate(ws.surface_scaled, ws.warm_start_log).log_value;
  }

 private:
  static math::HomogeneousNorm make_norm(const FeedbackGains& g) {
    try {
      return math::HomogeneousNorm(math::Dilation(g.Gd), g.PT);
    } catch (const math::InputError& e) {
      throw math::InputError(std::string("gains (PT, Gd): ") + e.what());
    }
  }

  // ln||theta'||_d for theta' = ratio theta (into `scaled`) when log_near_unit accepts it and
  // rho is finite and x != 0 (control() returns u = 0 at x = 0); NaN otherwise.
  double near_unit_log(double ratio, double rho, const Eigen::Ref<const Vector>& theta,
                       const Eigen::Ref<const Vector>& x, Vector& scaled, double max_error) const {
    if (!std::isfinite(rho) || theta.size() != x.size() || x.isZero(0.0)) return kNaN;
    scaled = ratio * theta;
    return norm_.log_near_unit(scaled, max_error);
  }

  void check_call(const Eigen::Ref<const Vector>& x, const Eigen::Ref<Vector>& u,
                  const ControllerWorkspace& ws) const {
    if (!ws.ready) throw std::logic_error("Controller::control called before reset(x0)");
    if (x.size() != K0_.cols()) throw_size("Controller::control", "x", K0_.cols(), x.size());
    if (u.size() != K0_.rows()) throw_size("Controller::control", "u", K0_.rows(), u.size());
  }

  ControllerKind kind_;
  Matrix K0_, KT_, K_lin_;
  math::HomogeneousNorm norm_;
  Matrix S_inv_;
  double log_floor_ = 0.0;
};

// ---------------------------------------------------------------------------------------------
// tv: u = (K0 + K_T d(-ln(1 - t/T))) x for t < t_freeze, (K0 + K_T d(-ln f)) x after.
class TimeVaryingLaw final : public Controller {
 public:
  TimeVaryingLaw(const FeedbackGains& g, double freeze_fraction)
      : K0_(g.K0), KT_(g.KT), dilation_(make_dilation(g.Gd)), T_(g.T),
        t_freeze_(g.T * (1.0 - freeze_fraction)) {
    K_frozen_ = K0_ + KT_ * dilation_.matrix(-std::log(freeze_fraction));
  }

  ControllerKind kind() const override { return ControllerKind::tv; }
  Eigen::Index input_dimension() const override { return K0_.rows(); }
  ControllerWorkspace make_workspace() const override {
    ControllerWorkspace ws;
    ws.scaled.resize(K0_.cols());
    return ws;
  }
  void reset(const Eigen::Ref<const Vector>& x0_measured, ControllerWorkspace& ws) const override {
    if (x0_measured.size() != K0_.cols())
      throw_size("Controller::reset", "x0", K0_.cols(), x0_measured.size());
    ws.ready = true;
  }

  void control(double t, const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> u,
               ControllerWorkspace& ws) const override {
    if (!ws.ready) throw std::logic_error("Controller::control called before reset(x0)");
    if (x.size() != K0_.cols()) throw_size("Controller::control", "x", K0_.cols(), x.size());
    if (u.size() != K0_.rows()) throw_size("Controller::control", "u", K0_.rows(), u.size());
    if (t >= t_freeze_) {
      u.noalias() = K_frozen_ * x;
      return;
    }
    // -ln(1 - t/T) as -log1p(-t/T): accurate for small t, where 1 - t/T rounds.
    dilation_.apply(-std::log1p(-t / T_), x, ws.scaled);  // d(-ln(1 - t/T)) x
    u.noalias() = K0_ * x;
    u.noalias() += KT_ * ws.scaled;
  }

  FilippovSet filippov_set(const ControllerWorkspace& /*ws*/) const override { return {}; }
  double linear_from() const override { return t_freeze_; }
  Matrix linear_gain() const override { return K_frozen_; }
  int switch_surface_count() const override { return 1; }
  void switch_surfaces(double t, const Eigen::Ref<const Vector>& /*x*/,
                       ControllerWorkspace& /*ws*/, double* g) const override {
    g[0] = t - t_freeze_;
  }

 private:
  static math::Dilation make_dilation(const Matrix& Gd) {
    try {
      return math::Dilation(Gd);
    } catch (const math::InputError& e) {
      throw math::InputError(std::string("gains.Gd: ") + e.what());
    }
  }

  Matrix K0_, KT_, K_frozen_;
  math::Dilation dilation_;
  double T_, t_freeze_;
};

// ---------------------------------------------------------------------------------------------
// lin: u = (K0 + K_T) x;  linear: u = K_lin x. Continuous, so U0 = {0} and no switch.
class LinearLaw final : public Controller {
 public:
  LinearLaw(ControllerKind kind, Matrix K) : kind_(kind), K_(std::move(K)) {}
  ControllerKind kind() const override { return kind_; }
  Eigen::Index input_dimension() const override { return K_.rows(); }
  ControllerWorkspace make_workspace() const override { return {}; }
  void reset(const Eigen::Ref<const Vector>& x0_measured, ControllerWorkspace& ws) const override {
    if (x0_measured.size() != K_.cols())
      throw_size("Controller::reset", "x0", K_.cols(), x0_measured.size());
    ws.ready = true;
  }
  void control(double /*t*/, const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> u,
               ControllerWorkspace& /*ws*/) const override {
    if (x.size() != K_.cols()) throw_size("Controller::control", "x", K_.cols(), x.size());
    if (u.size() != K_.rows()) throw_size("Controller::control", "u", K_.rows(), u.size());
    u.noalias() = K_ * x;
  }
  FilippovSet filippov_set(const ControllerWorkspace& /*ws*/) const override { return {}; }
  double linear_from() const override { return -std::numeric_limits<double>::infinity(); }
  Matrix linear_gain() const override { return K_; }

 private:
  ControllerKind kind_;
  Matrix K_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------

double FilippovSet::margin(const Eigen::Ref<const Vector>& u) const {
  if (radius == 0.0) return u.isZero(0.0) ? 0.0 : -u.squaredNorm();
  if (u.size() != S_inv.rows()) throw_size("FilippovSet::margin", "u", S_inv.rows(), u.size());
  // u^T S^{-1} u by loops: no temporary (the simulator calls this while monitoring the origin).
  double q = 0.0;
  for (Eigen::Index j = 0; j < u.size(); ++j) q += u(j) * S_inv.col(j).dot(u);
  return radius * radius - q;
}

Vector FilippovSet::closest_point(const Eigen::Ref<const Vector>& u) const {
  Vector out(u.size());
  closest_point(u, out);
  return out;
}

void FilippovSet::closest_point(const Eigen::Ref<const Vector>& u, Eigen::Ref<Vector> out) const {
  if (out.size() != u.size()) throw_size("FilippovSet::closest_point", "out", u.size(), out.size());
  if (radius == 0.0) {
    out.setZero();
    return;
  }
  const double m = margin(u);
  if (m >= 0.0) {
    out = u;
    return;
  }
  // On the ray t u, t >= 0, the boundary u^T S^{-1} u = c^2 is at t = c / sqrt(u^T S^{-1} u)
  // (> 0 here since the margin is negative).
  const double q = radius * radius - m;
  out = u * (radius / std::sqrt(q));
}

std::string to_string(ControllerKind kind) { return math::name_of(kControllerKindNames, kind); }

ControllerKind parse_controller_kind(const std::string& name) {
  if (auto k = math::value_named(kControllerKindNames, name)) return *k;
  throw math::InputError("controller: unknown kind \"" + name + "\", expected one of " +
                         math::names_list(kControllerKindNames));
}

std::unique_ptr<Controller> make_controller(const ControllerOptions& options,
                                            const FeedbackGains& gains) {
  // Sizes from G_d (n) and K0 (m); every other matrix is checked against them.
  const Eigen::Index n = gains.Gd.rows();
  if (n == 0) throw math::InputError("gains.Gd: expected a non-empty square matrix, got 0x0");
  math::require_shape(gains.Gd, n, n, "gains.Gd");
  math::require_shape(gains.K0, -1, n, "gains.K0");
  const Eigen::Index m = gains.K0.rows();
  if (m == 0) throw math::InputError("gains.K0: expected at least one row, got 0x" +
                                     std::to_string(n));
  math::require_shape(gains.KT, m, n, "gains.KT");
  math::require_shape(gains.PT, n, n, "gains.PT");
  math::require_finite(gains.Gd, "gains.Gd");
  math::require_finite(gains.K0, "gains.K0");
  math::require_finite(gains.KT, "gains.KT");
  math::require_finite(gains.PT, "gains.PT");
  if (!(gains.T > 0.0) || !std::isfinite(gains.T)) {
    std::ostringstream msg;
    msg << "gains.T: expected a finite number > 0, got " << gains.T;
    throw math::InputError(msg.str());
  }

  switch (options.kind) {
    case ControllerKind::pt:
    case ControllerKind::ct:
    case ControllerKind::fxt:
      return std::make_unique<HomogeneousLaw>(options.kind, gains);
    case ControllerKind::lin:
      return std::make_unique<LinearLaw>(ControllerKind::lin, gains.K0 + gains.KT);
    case ControllerKind::tv: {
      const double f = options.tv_freeze_fraction;
      if (!(f > 0.0 && f < 1.0)) {
        std::ostringstream msg;
        msg << "controller.tv_freeze_fraction: expected a number in (0, 1), got " << f;
        throw math::InputError(msg.str());
      }
      return std::make_unique<TimeVaryingLaw>(gains, f);
    }
    case ControllerKind::linear:
      math::require_shape(options.linear_gain, m, n, "controller.linear_gain");
      math::require_finite(options.linear_gain, "controller.linear_gain");
      return std::make_unique<LinearLaw>(ControllerKind::linear, options.linear_gain);
  }
  throw math::InputError("controller: unknown kind");
}

}  // namespace ptsim::control
