#pragma once
// The polar closed loop (polar_closed_loop.hpp) integrated in the frame that moves with its
// nominal flow. In the regularised time sigma the nominal loop under u_pt / u_ct is linear with
// a constant matrix (proof of Theorem thm:PT_hom_control; nominal_closed_form.hpp):
//     rho' = -1,   theta' = M_T theta,   M_T = T (A0 + B K_T) + G_d,   tau' = e^rho,
// so that from a state (tau0, rho0, theta0) at sigma0, with s = sigma - sigma0,
//     tau = tau0 + e^rho0 (1 - e^-s),   rho = rho0 - s,   theta = e^{s M_T} theta0.
// CVODE integrates the deviation from that flow instead of the state:
//     tau = tau0 + e^rho0 (1 - e^-s) + zeta,   rho = rho0 - s + eta,   theta = e^{s M_T} phi,
//     zeta' = tau' - e^{rho0 - s} = e^{rho0 - s} (e^eta - 1),   eta' = rho' + 1,
//     phi'  = e^{-s M_T} (theta' - M~ theta),
// which is zero on the nominal loop: its steps are then limited by the events and by
// kMaxFrameStep only, not by the 5.4 turns of e^{s M_T} on the way to r = 1e-12 that Adams
// resolves step by step in the fixed frame. Under a disturbance the deviation carries what the
// disturbance adds to the polar right-hand side. The transformation is exact for any state (it
// is a change of variables, not an approximation); M~ is the generator of the exponential
// actually evaluated (control::HomogeneousFlow::apply_generator), so the frame is consistent to
// rounding whatever the conditioning of M_T's eigenvectors. The frame is anchored at every
// (re)start (PolarIntegrator::reset): s stays the regularised time since the last event.
//
// The frame's polar coordinates are those of the law's own normalisation c (eqs.
// PT_hom_control_robust, FxT_hom_control): xi = c d(rho_c) theta_c with rho_c = ln||x/c||_d, in
// which the nominal flow is the one above. For pt and ct, c = ||x0||: they are the run's polar
// coordinates (tau, rho, theta) themselves. For fxt from ||x0|| < 1, c = 1: then x / ||x0|| =
// k d(rho_c) theta_c with k = c / ||x0|| > 1, a scaling that is not a dilation, so in the run's
// coordinates ||x/||x0|| ||_d = e^rho_c ||k theta_c||_d, and the nominal flow there is e^{s M_T}
// distorted by the map theta_c -> pi(k theta_c) and run at the direction-dependent speed
// ||k theta_c||_d (the oscillator from (0.2, 0): 4,403 steps in the fixed frame, 4,256 in a
// frame of the run's coordinates). The frame converts (one homogeneous-norm solve each way):
//     rho = rho_c + a,   theta = d(-a) k theta_c,   a = ln||k theta_c||_d,
// and integrates in its own regularised time sigma_c (dt/dsigma_c = T e^rho_c). The run sees
// the states (tau, rho, theta) at the frame's s = sigma_c: its regularised time is the active
// frame's, which the simulator only uses as the integration variable (restarts, dense output;
// an observed run keeps the fixed frame, Simulator::Run::execute).
//
// Ill-conditioned eigenbases (cond(V) > kMaxEigenbasisCondition, e.g. the integrator chains of
// length >= 5): the basis psi = W theta_c, P_T = W^T W (Cholesky), in which the unit sphere is
// |psi| = 1 and S = W M_T W^{-1} is skew up to the design's settling-rate error, so that its
// eigenvectors are unitary. In xi the loop's right-hand side there cancels terms far larger
// than itself (the ten-integrator chain: theta_c has components up to ~1.5e3 on its unit
// sphere, cond P_T = 1.2e8, and K_T theta_c sums terms 5e3 times u), so its rounding, ~1e-9
// in psi', held Adams to ~1e-3 steps (21,276 steps in the frame, 50,380 fixed). In psi the
// frame evaluates the nominal loop itself (rhs_psi): with q = W theta_c on the sphere,
//     w = T (A0 + B K_T) q (in psi),   rho' = q^T w / q^T H q,   q' = w - rho' H q,
// H = W G_d W^{-1} (u = K0 x + c K_T pi(x / c) with A = A0 - B K0 cancelled exactly; the
// terms' sum is within 3x of u). The frame's state is psi = d(a) p with p = pi(psi) on the
// sphere, its rotation e^{s S_k} with S_k = (S - S^T)/2 (exactly norm-preserving), and
//     theta_c = W^{-1} e^{s S_k} p,   rho_c = rho0 - s + eta + a,   a = ln||psi||_d,
//     p' = e^{-s S_k} (q' - S_k q),   psi' = d(a) p'   (a is constant),   eta' = rho' + 1,
// so that the integrated deviation is the design's own (S - S_k and the rate error q^T S q),
// not a drift of theta_c off the sphere amplified by [G_d, M_T] (measured: chain, T = 1, 970
// steps, settling within 1.3e-12 T).
//
// The fixed frame in the law's scale: a run of fxt from ||x0|| < 1 that does not take the
// rotating frame (noise, an observed run such as the delayed simulator's predictor, a
// disturbance without graded tolerances) integrates the loop in the coordinates of c all the
// same, through this frame with M = 0 (no rotation; the conversions above, the loop's own
// right-hand side rhs_scaled in the coordinates of c). In the run's coordinates of ||x0|| the
// fixed-time law is the nominal flow distorted by theta_c -> pi(k theta_c) (above), and at
// T = 100 (||x0|| down to 6e-5 in P_T, k up to 1.6e4) the delayed DC motor settled 3.0e-9 T
// late (154,913 steps); in c it settles within 1.4e-13 T (97,462).
//
// PolarIntegrator integrates the polar loop in the fixed frame (CVODE on (tau, rho, theta)
// directly) or in the rotating one, and presents polar states (tau, rho, theta) either way: the
// simulator's polar phase reads states, dense output and roots from it without knowing the frame.

#include <functional>
#include <memory>
#include <utility>
#include <vector>

#include "control/homogeneous_flow.hpp"
#include "math/homogeneous_norm.hpp"
#include "simulation/closed_loop_spec.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/polar_closed_loop.hpp"

namespace ptsim::simulation {

class RotatingFrame final : public OdeSystem {
 public:
  // Largest step in sigma: one step never shrinks r by more than e^-8 (3.4e-4), so a step never
  // lands far beyond the arrival level or the numerical zero (r = 1e-150, sigma ~ 345), where the
  // state underflows; on the nominal loop the run to r = 1e-12 (sigma = 27.6) is then a few steps.
  static constexpr double kMaxFrameStep = 8.0;

  // Largest cond(V) of M_T's eigenvectors for which the frame is used. e^{-s M_T} amplifies the
  // rounding of the polar right-hand side by up to cond(V), and Adams' error estimate (differences
  // of the right-hand side) sees that noise: measured on the integrator chains (engine design,
  // T = 1, rtol 1e-12) cond(V) = 2.2 / 5.0 / 15 / 54 / 189 for n = 2 / 3 / 4 / 5 / 6 gave 5 / 10 /
  // 79 / 504 / 7,098 steps in this frame (n = 7, 8, 9: 85,000 steps to the step cap). Above the
  // limit the frame works in the P_T-orthonormal basis psi (above), where cond(V) ~ 1.
  static constexpr double kMaxEigenbasisCondition = 20.0;

  // `flow` is the nominal flow in the frame's basis psi = W theta (`basis` W; empty: W = I).
  RotatingFrame(PolarClosedLoop& loop, const control::ModalExponential& flow,
                const HomogeneousCoordinates& coordinates, Matrix basis);
  // k = c / ||x0|| of the next run (before its anchor): 1 for pt and ct (no conversion).
  void set_scale_ratio(double k) { k_ = k; }
  // Anchors the frame at (sigma0, y0) (the run's polar state) and writes the frame's state
  // there: (0, 0, theta_c0).
  void anchor(double sigma0, const Eigen::Ref<const Vector>& y0, Eigen::Ref<Vector> z0);
  // The run's polar state y at sigma from the frame's state z (and its sigma-derivative dy from
  // dz).
  void to_polar(double sigma, const double* z, double* y) const;
  void to_polar_rate(double sigma, const double* z, const double* dz, double* dy) const;

  // The law on the frame's nominal flow, for max|u| (Simulator::Run::record_control_inside_step).
  // In the frame's coordinates xi = c d(rho_c) theta_c, so u = K0 xi + c K_T pi(xi / c)
  // (eqs. PT_hom_control, PT_hom_control_robust, FxT_hom_control) is
  //     u = c (K0 d(rho_c) + K_T) theta_c   (rho_c < 0),   u = c (K0 + K_T) d(rho_c) theta_c
  // (rho_c >= 0, ct and fxt), with theta_c = e^{s M_T} phi = sum_k V_k e^{s mu_k} (V^{-1} phi)_k.
  // Over a step each mode's amplitude |(V^{-1} phi)_k| is bounded by its larger value at the
  // step's ends (phi is constant on the nominal loop, up to the integration's deviation) and
  // |e^{s mu_k}| <= max(1, e^{s Re mu_k}), so with a_k these amplitudes
  //     |u_i| / c <= sum_k |(K_T V)_ik| a_k + sum_j |K0_ij| e^{lambda_j rho_max} sum_k |V_jk| a_k,
  // rho_max the largest rho_c from s on (rho_c falls: rho_c' = -1 + eta'). For one pair of modes
  // (n = 2, or n = 3 with a zero mode) the first sum is the supremum the trajectory reaches every
  // turn. bound_step prepares a step from the frame's states z0, z1 at its ends (s1: its end);
  // control_bound(s) is then the bound of max_i |u_i| / c over [s, s1].
  void bound_step(double s1, const double* z0, const double* z1);
  double control_bound(double s) const;
  // The fastest mode's angular rate max_k |Im mu_k| (rad per unit of s): theta_c turns by at most
  // this times a step's length in s.
  double rotation_rate() const { return rotation_rate_; }

  int dimension() const override { return loop_.dimension(); }
  int root_count() const override { return loop_.root_count(); }
  std::vector<int> root_directions() const override { return loop_.root_directions(); }
  int rhs(double sigma, const double* z, double* dz) override;
  int roots(double sigma, const double* z, double* g) override;

 private:
  // The frame's polar state y_c (coordinates of c) from z, and its derivative.
  void frame_polar(double sigma, const double* z, double* yc) const;
  void frame_polar_rate(double sigma, const double* z, const double* dz, double* dyc) const;
  // y = the run's polar state of the frame's polar state yc (k != 1), and its derivative dy from
  // dyc (after from_frame at the same yc). Each is exact: the norm is solved to 1e-14.
  void from_frame(const double* yc, double* y) const;
  void from_frame_rate(const double* y, const double* dyc, double* dy) const;

  PolarClosedLoop& loop_;
  const control::ModalExponential& flow_;
  math::HomogeneousNorm norm_;
  Vector lambda_;
  Matrix W_, W_inv_;  // the frame's basis psi = W theta (empty: W = I) and its inverse
  // The basis psi (W non-empty): T A0, T B K_T and G_d there, the homogeneous norm of (H, I),
  // and of the last frame_polar p = pi(psi), a = ln||psi||_d, q = e^{s S} p = W theta_c.
  Matrix A0_psi_, BKT_psi_, H_;
  std::unique_ptr<math::HomogeneousNorm> psi_norm_;
  mutable Vector q_, p_, w2_, dq_;
  mutable double a_frame_ = 0;
  int rhs_psi(double s, const double* z, double* dz);
  static constexpr double kFrameProjectionError = 1e-15;
  double k_ = 1.0;
  double sigma0_ = 0, tau0_ = 0, rho0_ = 0;
  // control_bound's data: |K_T V|, |K0|, |K0 + K_T|, |V|, and per step the amplitudes a_k, the
  // bound of |theta_c,j|, sum_k |(K_T V)_ik| a_k, and the largest eta at the step's ends.
  Matrix KTV_abs_, K0_abs_, Klin_abs_, V_abs_;
  double rotation_rate_ = 0;
  Vector amplitude_, theta_bound_, modal_bound_;
  double eta_max_ = 0;
  mutable Eigen::VectorXcd modes_;
  mutable double a_ = 0;  // ln||k theta_c||_d of the last from_frame
  mutable Vector y_, dy_, v_, w_, yc_, dyc_, yr_, kv_, u_;
};

class PolarIntegrator {
 public:
  // The rotating frame is available when `rotating` and M_T has an eigenbasis with
  // cond(V) <= RotatingFrame::kMaxEigenbasisCondition in xi or in psi (RotatingFrame); the fixed
  // frame always.
  // `fixed` integrates the loop itself (the fixed frame: CVODE, or the one-step method under held
  // noise, simulator.hpp "Phases"); the rotating frame always runs on CVODE with `settings`.
  // `scaled` (if given) builds the integrator of the fixed frame in the law's scale c: the
  // frame above with a zero generator (RotatingFrame's conversions with M = 0: the loop's own
  // right-hand side in the coordinates of c, presented in the run's), the same method as `fixed`.
  PolarIntegrator(PolarClosedLoop& loop, const HomogeneousCoordinates& coordinates,
                  const CvodeSettings& settings, bool rotating, std::unique_ptr<Integrator> fixed,
                  const std::function<std::unique_ptr<Integrator>(OdeSystem&)>& scaled = {});
  // Chooses the frame of the next run (before its reset): rotating if asked and available, with
  // the ratio c / ||x0|| of the law's normalisation to ||x0|| (see above); else, for a ratio
  // other than 1, the fixed frame in the law's scale where it was built.
  void select(bool rotating, double scale_ratio = 1.0) {
    active_ = rotating && rotating_           ? rotating_.get()
              : scale_ratio != 1.0 && scaled_ ? scaled_.get()
                                              : fixed_.get();
    if (frame_) frame_->set_scale_ratio(scale_ratio);
    if (scaled_frame_) scaled_frame_->set_scale_ratio(scale_ratio);
  }
  bool rotating() const { return active_ == rotating_.get(); }
  // Whether the active integrator steps the run's own polar state (the fixed frame in the scale
  // ||x0||), whose dt/dsigma is T e^rho of that state; not in the rotating frame or the fixed
  // frame in the law's scale, whose states dense() converts.
  bool run_coordinates() const { return active_ == fixed_.get(); }

  // The Integrator interface, in polar states (tau, rho, theta).
  void reset(double s0, const Eigen::Ref<const Vector>& y0, double initial_step = 0.0);
  Integrator::Outcome step(double s_limit);
  double s() const { return active_->s(); }
  const Vector& y() const { return y_; }
  double last_step() const { return active_->last_step(); }
  void dense(double s, Eigen::Ref<Vector> out, int derivative = 0) const;
  // Integrator::accurate_state of the active integrator, in the polar coordinates.
  bool accurate_state(double s, Eigen::Ref<Vector> out) const;
  const std::vector<int>& roots_found() const { return active_->roots_found(); }
  // Over both frames' integrators (a run's count is the difference of two calls).
  long steps() const {
    return fixed_->steps() + (rotating_ ? rotating_->steps() : 0) + (scaled_ ? scaled_->steps() : 0);
  }
  long rhs_evaluations() const {
    return fixed_->rhs_evaluations() + (rotating_ ? rotating_->rhs_evaluations() : 0) +
           (scaled_ ? scaled_->rhs_evaluations() : 0);
  }
  const Integrator& active() const { return *active_; }
  // CvodeIntegrator's BDF alternative (CvodeSettings::stiff_alternative) of the active
  // integrator, the one that steps: the fixed frame in the run's scale or in the law's (the
  // rotating frame and the one-step method have none). Without one, can_use_stiff() is false,
  // stiff_active() false and use_stiff(false) does nothing.
  bool can_use_stiff() const { return stiff_capable() != nullptr; }
  void use_stiff(bool on);
  bool stiff_active() const;
  // The rotating frame's bound of max_i |u_i| / c over [s, end of the last step] (c the law's
  // normalisation; RotatingFrame::control_bound), +infinity in the fixed frame. The first call
  // after a step prepares it (RotatingFrame::bound_step).
  double control_bound(double s);
  // RotatingFrame::rotation_rate() in the rotating frame, 0 in the fixed one.
  double rotation_rate() const { return rotating() ? frame_->rotation_rate() : 0.0; }
  // The rotating frame's rotation_rate() whichever frame is active (0 where it is unavailable).
  double frame_rotation_rate() const { return rotating_ ? frame_->rotation_rate() : 0.0; }

 private:
  std::unique_ptr<control::HomogeneousFlow> flow_;
  control::ModalExponential psi_modes_;  // the skew part of S in psi (W non-empty)
  std::unique_ptr<RotatingFrame> frame_;
  std::unique_ptr<Integrator> fixed_, rotating_;
  // The fixed frame in the law's scale (constructor's `scaled`): its frame and integrator.
  control::ModalExponential zero_modes_;
  std::unique_ptr<RotatingFrame> scaled_frame_;
  std::unique_ptr<Integrator> scaled_;
  Integrator* active_ = nullptr;
  RotatingFrame* active_frame() const;  // the active frame's conversions (null: fixed)
  CvodeIntegrator* stiff_capable() const;  // the active integrator if it can_use_stiff()
  Vector y_, z_, z_start_;  // z_start_: the frame's state at the last step's start
  bool bound_ready_ = false;
  mutable Vector z_dense_, dz_dense_;
};

}  // namespace ptsim::simulation
