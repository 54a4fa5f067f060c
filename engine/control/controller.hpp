#pragma once
// Feedback laws of the paper and baselines, behind one interface. A controller sees only the
// measurement x_hat = x + q1(t) and its own initial measurement x_hat_0 = x0 + q0
// (Remark rem:hatx_0); it knows nothing of the plant's integrator or of any output format.
//
//   pt    u = K0 x + K_T d(-ln ||x/||x0|| ||_d) x                       eq. PT_hom_control
//   ct    u = K0 x + K_T d(-ln min{1, ||x/||x0|| ||_d}) x                eq. PT_hom_control_robust
//   fxt   u = K0 x + K_T d(-ln min{1, ||x/max{||x0||,1}||_d}) x          eq. FxT_hom_control
//   lin   u = (K0 + K_T) x                                              u_lin (ct for x0 = 0)
//   tv    u = (K0 + K_T d(-ln(1 - t/T))) x                              time-varying baseline
//         (the structure of Song et al. 2017: a linear feedback whose gain -> infinity as t -> T).
//         The gain is frozen at t_freeze = T (1 - tv_freeze_fraction): for t >= t_freeze it is
//         K0 + K_T d(-ln tv_freeze_fraction), so the law is defined (and finite) at and after T.
//   linear u = K_lin x                                                  a plain linear feedback
// with K_T = K d(-ln T), ||.|| = sqrt(x^T P_T x), P_T = d(-ln T)^T X^{-1} d(-ln T) (Theorem 1,
// part 3) and ||.||_d the canonical homogeneous norm it induces. For x0 = 0, ct uses u_lin and
// pt uses K0 x (as in the paper); fxt needs no special case, since max{||0||, 1} = 1: it uses its
// formula with c = 1 (so U0 has radius 1 and the min{1,.} switch is ||x||_d = 1).
//
// At x_hat = 0 the homogeneous laws are discontinuous; their Filippov regularisation
// (eq. Filippov_regularization) is the set  U0 = { c K_T v : v^T P_T v <= 1 },  c = ||x0|| for
// pt/ct and max{||x0||, 1} for fxt; the continuous laws have U0 = {0}. FilippovSet describes U0
// as the ellipsoid { u : u^T S^{-1} u <= c^2 }, S = K_T P_T^{-1} K_T^T.
//
// Coordinates: the gains may be given in any coordinates (the simulator passes them in the
// coordinates where G_d is diagonal); the controller applies them as given.

#include <limits>
#include <memory>
#include <string>

#include "math/enum_names.hpp"
#include "math/homogeneous_norm.hpp"

namespace ptsim::control {

using math::Matrix;
using math::Vector;

enum class ControllerKind { pt, ct, fxt, lin, tv, linear };
inline constexpr math::EnumNames<ControllerKind, 6> kControllerKindNames{
    {{ControllerKind::pt, "pt"},
     {ControllerKind::ct, "ct"},
     {ControllerKind::fxt, "fxt"},
     {ControllerKind::lin, "lin"},
     {ControllerKind::tv, "tv"},
     {ControllerKind::linear, "linear"}}};
// "pt", "ct", "fxt", "lin", "tv", "linear"; parse throws math::InputError listing the valid names.
std::string to_string(ControllerKind kind);
ControllerKind parse_controller_kind(const std::string& name);

// The data of Theorem 1 a feedback needs, in one coordinate system.
struct FeedbackGains {
  Matrix K0, KT, PT, Gd;
  double T = 1.0;
};

struct FilippovSet {
  Matrix S_inv;      // (K_T P_T^{-1} K_T^T)^{-1}, m x m (empty when radius == 0)
  double radius = 0; // c; 0 means U0 = {0}
  // c^2 - u^T S^{-1} u: >= 0 iff u is in U0.
  double margin(const Eigen::Ref<const Vector>& u) const;
  // The point of U0 on the ray of u closest to u in the S^{-1} metric (u itself if inside).
  Vector closest_point(const Eigen::Ref<const Vector>& u) const;
  // The same into `out` (may alias u), without allocating (sampled loops call it every sample).
  void closest_point(const Eigen::Ref<const Vector>& u, Eigen::Ref<Vector> out) const;
};

// The per-run data of a law: the law is the model (immutable, shared by every run of a
// simulator), the workspace is the data (Pinocchio's Model/Data, Drake's System/Context). It holds
// what reset() derives from x_hat_0, the warm start of the homogeneous norm's Newton iteration,
// the norm of the last evaluation, and preallocated scratch. Every evaluation takes the workspace
// of its run explicitly: an evaluation that must not perturb a run (dense samples, observers)
// runs on a copy of the run's workspace, so that a run with samples is bitwise the run without.
// Make it with Controller::make_workspace() (sized for the law; copies then do not allocate).
struct ControllerWorkspace {
  bool ready = false;  // reset() was called
  // The reference c of normalized_norm: ||x_0|| for pt and ct, max{||x_0||, 1} for fxt; NaN
  // for the laws without one (lin, tv, linear).
  double normalization = std::numeric_limits<double>::quiet_NaN();
  // ln ||x_hat/c||_d of the last control() call (NaN if none or not applicable): the warm start
  // of the next norm evaluation. It only speeds the next call up, but it changes the result in
  // the last bits, which is why it belongs to one run.
  double warm_start_log = std::numeric_limits<double>::quiet_NaN();
  // ||x_hat / c||_d of the last control() call (NaN if not applicable): lets tests and outputs
  // see r without recomputing it.
  double normalized_norm = std::numeric_limits<double>::quiet_NaN();
  Vector scaled, projection, surface_scaled;  // scratch: x_hat / c, pi(x_hat / c), d(.) x
  // The largest error of ln||x/c||_d that control_polar() and switch_surfaces_polar() accept
  // from HomogeneousNorm::log_near_unit instead of solving: rounding by default; the polar
  // loop's graded tolerances raise it with theirs (PolarClosedLoop::set_graded_tolerances).
  double near_unit_error = math::HomogeneousNorm::kNearUnitError;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual ControllerKind kind() const = 0;
  virtual Eigen::Index input_dimension() const = 0;
  // A workspace for one run of this law (scratch preallocated; not yet reset).
  virtual ControllerWorkspace make_workspace() const = 0;
  // Called once per run with the measured initial state x_hat_0: fills the run's workspace.
  virtual void reset(const Eigen::Ref<const Vector>& x0_measured,
                     ControllerWorkspace& ws) const = 0;
  // u(t, x_hat) for the run of `ws` (reset before). No allocation. For the homogeneous laws,
  // x_hat = 0 gives u = 0 (the element of U0 closest to 0); the simulator handles the origin
  // through filippov_set().
  virtual void control(double t, const Eigen::Ref<const Vector>& x_measured, Eigen::Ref<Vector> u,
                       ControllerWorkspace& ws) const = 0;
  // control() for a measurement known in the polar form of the continuous loop
  // (simulation/polar_closed_loop.hpp): x_hat = scale d(rho) theta, with theta near the unit
  // sphere theta^T P_T theta = 1 (on it in exact arithmetic; the integrator's error moves it off
  // by ~rtol). The homogeneous laws read ||x_hat/c||_d = e^rho ||(scale/c) theta||_d off it
  // without a norm solve where (scale/c) theta is close enough to the sphere
  // (math::HomogeneousNorm::log_near_unit: the result is control()'s to rounding) and call
  // control() elsewhere; the other laws call control().
  virtual void control_polar(double t, const Eigen::Ref<const Vector>& x_measured, double scale,
                             double rho, const Eigen::Ref<const Vector>& theta,
                             Eigen::Ref<Vector> u, ControllerWorkspace& ws) const {
    (void)scale, (void)rho, (void)theta;
    control(t, x_measured, u, ws);
  }
  // U0 at x_hat = 0 for the x_hat_0 of the run of `ws`.
  virtual FilippovSet filippov_set(const ControllerWorkspace& ws) const = 0;
  // Switch surfaces g_i(t, x_hat) whose sign change is a non-smoothness of the law: for ct,
  // g = ln ||x_hat/||x_hat_0|| ||_d (the min{1,.} switch), for fxt its counterpart, for tv
  // g = t - t_freeze. Root-finding on them lets the integrator restart at each switch. Uses the
  // warm start of `ws` and its scratch, and leaves the warm start as it was.
  // The time from which the law is u = K x_hat with one constant gain K (linear_gain()): the
  // whole run (-infinity) for lin and linear, the freeze time for tv, never (+infinity) for the
  // homogeneous laws. The simulator solves the loop exactly from there on when its forcing is
  // piecewise constant (simulation/linear_segment_propagator.hpp).
  virtual double linear_from() const { return std::numeric_limits<double>::infinity(); }
  // K (m x n) for t >= linear_from(); empty where linear_from() is +infinity.
  virtual Matrix linear_gain() const { return Matrix(); }
  virtual int switch_surface_count() const { return 0; }
  virtual void switch_surfaces(double /*t*/, const Eigen::Ref<const Vector>& /*x_measured*/,
                               ControllerWorkspace& /*ws*/, double* /*g*/) const {}
  // switch_surfaces() for a measurement in the polar form of control_polar(), without a norm
  // solve where control_polar() needs none.
  virtual void switch_surfaces_polar(double t, const Eigen::Ref<const Vector>& x_measured,
                                     double scale, double rho,
                                     const Eigen::Ref<const Vector>& theta,
                                     ControllerWorkspace& ws, double* g) const {
    (void)scale, (void)rho, (void)theta;
    switch_surfaces(t, x_measured, ws, g);
  }
};

struct ControllerOptions {
  ControllerKind kind = ControllerKind::ct;
  Matrix linear_gain;               // K_lin for kind == linear (m x n)
  double tv_freeze_fraction = 1e-6; // tv: the gain is frozen at t = T (1 - this)
};

// Builds the controller. Throws math::InputError for wrong gain sizes (expected vs got) or a
// tv_freeze_fraction outside (0, 1).
std::unique_ptr<Controller> make_controller(const ControllerOptions& options,
                                            const FeedbackGains& gains);

}  // namespace ptsim::control
