#pragma once
// The closed loop in homogeneous polar coordinates and regularised time (see simulator.hpp for the
// derivation): state y = (t, rho, theta) with xi = ||x0|| d(rho) theta, dt/dsigma = T e^rho.
// An OdeSystem for CvodeIntegrator; it composes the plant (A, B, q2 in xi), the measurement
// (q1 in xi) and the controller, and owns none of them.
//
// Root functions, in this order:
//   0              (t - t_stop)/T    (+1)  next known time: a jump of q1/q2, or the horizon
//   1              rho - ln eps_a    (-1)  arrival at the origin (only when active)
//   2 .. 2+E-1     rho - ln eps_j    (both) epsilon-crossings
//   2+E            rho - ln r_floor  (-1)  numerical zero (r_floor = 1e-150): below it xi underflows
//   3+E            the hand-over to the physical-time phase (-1; simulator.hpp), only when set:
//                  rho - ln kDecayHandover for a law continuous at the origin, and
//                  ln ||xi|| - ln(kNoiseHandover ||q1(t)||) under measurement noise (the smaller
//                  of the two when both apply); 1 otherwise. Under noise after T also
//                  -ln(kNoiseHandover ||d(-rho) q1(t) / N0||_{P_T}): the noise against theta
//                  (P_T norm 1), i.e. in the state's own homogeneous scale. A plant whose
//                  components differ in weight keeps its fast ones far above the noise while its
//                  slow ones carry it: the cart-pole under noise 1e-6 ||x0|| (weights up to 4)
//                  hovers after T at r ~ (1e-6)^(1/4) ~ 0.03 with ||x|| ~ 1e5 ||q1||, where the
//                  Euclidean test never fired and the polar phase centred on x = 0 resolved the
//                  law about x_hat = 0 (39,152 steps; now 4,877, the measurement-centred physical
//                  phase after the jump at T; tests/simulation/noise_fidelity_plants_test.cpp).
//                  u_fxt (eq. FxT_hom_control) has that test at all times: its law does not
//                  depend on t, and its state reaches the noise's size at its fixed-time
//                  arrival, before T (cart-pole, noise 1e-6 ||x0|| held 1e-2: 23,679 -> 6,839
//                  steps over 2 T, 5.6e-8 ||x0|| from the reference before T, 1.4e-8 with the
//                  test after T only; tools/plant_audit.py T = 1: fxt 25 (main) -> 16 of 54 cells over
//                  the budget). So do u_pt and u_ct under noise held longer than
//                  kOneStepMaxHold T (set_handover's scale_before_T; simulator.cpp): their state,
//                  too, reaches the noise's homogeneous size before T where the noise is small
//                  against the slow components (cart-pole, noise 1e-6 ||x0|| held 1e-1: at t = 0.956, where the
//                  polar phase then resolved the law about x_hat = 0 up to T; 2,614 -> 2,039
//                  steps, 1,728 with the hand-over's held value in the centred polar coordinates,
//                  simulator.cpp; the ten-integrator chain at t ~ 0.7: 4,154 -> 2,807 with
//                  centred_polar_integrator.cpp, kThetaRange; cart-pole 2.9e-9
//                  ||x0|| from the reference, noise_fidelity_plants_test.cpp). Since the physical
//                  phase integrates the time-varying law exactly as the polar one does, a
//                  hand-over before T changes the method, not the loop. Under shorter holds the
//                  physical phase steps in t (no centred polar coordinates), where the hand-over
//                  before T cost more (held 1e-3 T: the chain +12..+42 %, cart-pole +6.7 %).
//   4+E ..         the controller's switch surfaces (both)

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "control/controller.hpp"
#include "plant/signal.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/homogeneous_coordinates.hpp"

namespace ptsim::simulation {

class PolarClosedLoop final : public OdeSystem {
 public:
  static constexpr int kTau = 0, kRho = 1, kTheta = 2;
  static constexpr int kRootStop = 0, kRootArrival = 1, kRootEpsilon = 2;
  static constexpr double kNumericalZero = 1e-150;
  // Hand-over levels (simulator.hpp, "Phases"): r below which a law that is continuous at the
  // origin decays exponentially (where the regularised time degenerates), and the ratio
  // ||x|| / ||q1|| below which the noisy law's singular point x = -q1 is as close as the origin.
  static constexpr double kDecayHandover = 1e-3;
  static constexpr double kNoiseHandover = 10.0;

  // The events of one root return, by name (from CvodeIntegrator::roots_found()).
  struct Events {
    bool known_time = false;      // t reached the stop time
    bool arrival = false;         // r fell to the arrival threshold
    bool numerical_zero = false;  // r fell below kNumericalZero
    bool handover = false;        // the physical-time phase takes over
    bool switch_surface = false;  // a switch surface of the controller
    std::vector<int> epsilon;     // per level: -1 down, +1 up, 0 none (observations only)
    bool needs_restart() const {
      return known_time || arrival || numerical_zero || handover || switch_surface;
    }
  };
  Events events(const std::vector<int>& found) const;

  PolarClosedLoop(const HomogeneousCoordinates& coordinates, const control::Controller& controller,
                  const plant::MappedSignal& q2, const plant::MappedSignal& q1,
                  std::vector<double> epsilons, double arrival_threshold);

  // Per run: ||x0|| (P_T norm, > 0), whether arrival is detected, the first stop time, and the
  // run's controller workspace (owned by the run) that rhs() and roots() evaluate the law with.
  void start_run(double x0_norm, bool arrival_active, double t_stop,
                 control::ControllerWorkspace& workspace);
  // Which hand-overs to the physical-time phase the run watches (root 3+E): decay (a law
  // continuous at the origin) and noise (a measurement with noise). Both false: the root is off.
  // `scale_before_T`: the noise's homogeneous-scale test before T for every law (u_fxt has it
  // always; above).
  void set_handover(bool on_decay, bool on_noise, bool scale_before_T = false) {
    handover_decay_ = on_decay;
    handover_noise_ = on_noise;
    handover_scale_before_T_ = scale_before_T;
  }
  // The hand-over root function at a state (<= 0: hand over), +1 when off.
  double handover_function(const double* y);
  void set_stop_time(double t_stop) { t_stop_ = t_stop; }
  // Tolerances graded by the state (OdeSystem::tolerance_factors; simulator.cpp, "The accuracy
  // of disturbed runs"): rho's rtol and atol times f = clamp(e^-rho, 1, cap), theta's times
  // min(f, direction_cap) unless the law cannot reach the run's max|u| at the state
  // (control_ceiling), then f; tau's as configured. The law's homogeneous norm may then err by
  // up to f law_error (relative; grade_law_accuracy). Set before an integrator is built on the
  // loop; off by default.
  void set_graded_tolerances(bool on, double cap, double direction_cap, double law_error) {
    graded_ = on;
    grading_cap_ = cap;
    direction_cap_ = direction_cap;
    law_error_ = law_error;
  }
  // Under an unmatched disturbance (simulator.cpp, "Unmatched disturbances near the origin"):
  // every graded factor but tau's is at least max_i forcing_floor_i e^{(1 - lambda_i) rho} / ||x0||,
  // the rounding of q2 relative to the state's rates (forcing_floor = K eps T |q2 amplitude_i| /
  // rtol in xi). Empty (the default): no floor. Set before a run.
  void set_forcing_floor(Vector forcing_floor) { forcing_floor_ = std::move(forcing_floor); }
  // The run's max_i |u_i| so far (the simulator sets it after every step; start_run: 0).
  void set_control_maximum(double max_abs_u) { control_maximum_ = max_abs_u; }
  // Below this fraction of the run's max|u| the law's ceiling lets theta's tolerance grow.
  static constexpr double kCeilingClearance = 1e-3;
  // An upper bound of max_i |u_i| over every state with the rho and ||theta|| of y (+infinity
  // where none is known: laws other than pt, ct, fxt, or ||x/c||_d near 1). For pt, ct, fxt
  // inside ||x/c||_d < 1, u = K0 x + c K_T pi(x/c) (eqs. PT_hom_control, PT_hom_control_robust,
  // FxT_hom_control) with pi(x/c) on the unit sphere and x = ||x0|| d(rho) theta, so
  //     |u_i| <= c sqrt(K_T,i P^-1 K_T,i^T)
  //              + q^(1/2) sum_j |K0_ij| ||x0|| e^{lambda_j rho} (P^-1)_jj^(1/2),
  // q = theta^T P theta (max of e_j^T theta over theta^T P theta = q).
  double control_ceiling(const double* y) const;
  // Piecewise-constant inputs evaluated at the start t_segment of the integration segment (the
  // last restart) instead of at t: a step of the one-step method that overshoots the next jump
  // then sees a smooth right-hand side, and the jump is located as the known-time root
  // (simulator.hpp, "Phases"). NaN (the default): at t.
  void set_segment_start(double t_segment) { t_segment_ = t_segment; }
  // t = T tau of a polar state, and its inverse.
  double time(const double* y) const { return c_.gains.T * y[kTau]; }
  void set_time(double* y, double t) const { y[kTau] = t / c_.gains.T; }
  // dt/dsigma at a state (for dense output).
  double time_rate(const double* dy) const { return c_.gains.T * dy[kTau]; }
  double stop_time() const { return t_stop_; }
  int numerical_zero_root() const { return kRootEpsilon + static_cast<int>(log_eps_.size()); }
  int handover_root() const { return numerical_zero_root() + 1; }
  int first_switch_root() const { return handover_root() + 1; }

  int dimension() const override { return static_cast<int>(lambda_.size()) + 2; }
  int root_count() const override;
  std::vector<int> root_directions() const override;
  int rhs(double sigma, const double* y, double* dy) override;
  bool graded_tolerances() const override { return graded_; }
  void tolerance_factors(const double* y, double* f) const override;
  // The right-hand side in the polar coordinates of the scale `scale_ratio` ||x0|| instead of
  // ||x0||: xi = scale_ratio ||x0|| d(rho) theta, dt/dsigma = T e^rho (the rotating frame's
  // coordinates for fxt, rotating_frame.hpp). scale_ratio = 1 is rhs().
  int rhs_scaled(const double* y, double* dy, double scale_ratio);
  int roots(double sigma, const double* y, double* g) override;

  // Physical quantities at a polar state (for samples and statistics), in xi coordinates, with
  // the law evaluated on `ws` (a copy of the run's workspace leaves the run unperturbed).
  void evaluate(const double* y, Eigen::Ref<Vector> xi, Eigen::Ref<Vector> xi_measured,
                Eigen::Ref<Vector> u, control::ControllerWorkspace& ws);
  // d rho / d t at y (from the right-hand side).
  double rho_rate(const double* y);

 private:
  void measured_state(const double* y, double scale_ratio = 1.0);  // fills xi_, xi_hat_ for y
  double signal_time(const plant::MappedSignal& q, double t) const {
    return !std::isnan(t_segment_) && q.source().piecewise_constant() ? t_segment_ : t;
  }
  void state(const double* y, control::ControllerWorkspace& ws, double scale_ratio = 1.0);  // and u_
  void grade_law_accuracy(const double* y, control::ControllerWorkspace& ws) const;
  static constexpr double kMaxNearUnitError = 1e-9;
  // theta's grading factor at y given rho's `factor` (tolerance_factors).
  double direction_factor(const double* y, double factor) const;

  const HomogeneousCoordinates& c_;
  const control::Controller& controller_;
  control::ControllerWorkspace* workspace_ = nullptr;  // the run's (start_run)
  const plant::MappedSignal& q2_;
  const plant::MappedSignal& q1_;
  std::vector<double> log_eps_;
  double log_arrival_;
  Vector lambda_;
  double N0_ = 1, t_stop_ = 0, t_segment_ = std::numeric_limits<double>::quiet_NaN();
  bool arrival_active_ = false, handover_decay_ = false, handover_noise_ = false,
       handover_scale_before_T_ = false;
  bool graded_ = false;
  double grading_cap_ = 1, direction_cap_ = 1, law_error_ = 0, control_maximum_ = 0;
  Vector forcing_floor_;  // set_forcing_floor
  // control_ceiling's data: sqrt(K_T,i P^-1 K_T,i^T) per input, |K0|, sqrt((P^-1)_jj); empty
  // for laws without the homogeneous form.
  Vector ceiling_KT_, ceiling_theta_;
  Matrix ceiling_K0_;
  // dilation_: e^{lambda_i rho} of the last measured_state(), shared with rhs_scaled().
  Vector xi_, dilation_, xi_hat_, u_, F_, q_, w_, Ptheta_, dy_scratch_;
};

}  // namespace ptsim::simulation
