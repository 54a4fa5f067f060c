#pragma once
// The fast regime's held values in polar coordinates centred on the law's singular point
// (simulator.cpp, "The fast regime"; README, Known limits). After T, under small held noise, each
// held value of pt, ct and fxt is a transient of the measurement x_hat = xi + q1 from its
// homogeneous size r0 ~ 1e-4 at the jump to its rest point r* ~ 2e-7 (rest_point.hpp), lasting
// ~r0 T: its time scale ~r T shrinks 3-4 decades along it, and so do the components of x_hat (at
// the powers lambda_i of r). In the physical phase (t, w = x_hat / S) every integrator resolves
// that collapse step by step: CVODE's Adams 157 steps per held value (ct, noise 1e-6 ||x0|| held
// 1e-2). Here the same loop, xi' = A xi + B u(x_hat) + q2 (PhysicalClosedLoop::rhs), is integrated
// in the law's homogeneous polar coordinates and regularised time about x_hat = 0, as the polar
// phase does about x = 0 (polar_closed_loop.hpp), re-anchored at every jump:
//     x_hat = c d(rho) theta,   theta^T P_T theta = 1,   dt/dsigma = T e^rho,
// (c the law's normalisation, ||x0|| or for fxt max{||x0||, 1}: fxt in the coordinates of
// ||x0|| = 0.38 took 9,648 steps instead of 6,166, rest_point_test.cpp, its law's field being
// homogeneous about c, not ||x0||)
// with the state y = ((t - t0) / (T e^rho0), rho - rho0, theta) from the anchor (t0, rho0) of
// the jump (every component O(1): the first is 1 - e^-sigma on the nominal flow). The loop's
// rates v = d(-rho) x_hat' / c give (x' = c d(rho) (G theta rho_t + theta_t), G = diag(lambda))
//     rho_t = theta^T P_T v / (theta^T P_T G theta),   theta_t = v - G theta rho_t,
// times T e^rho in sigma: the transient's time scale is O(1) in sigma at every r (the rest point
// is a focus with eigenvalues ~ -1.3 +- 0.8 i per unit sigma), and rho and theta carry one
// relative accuracy of x_hat throughout. The method is the one-step pair (ErkIntegrator: no order
// to rebuild at each jump). Why this formulation (tools/fast_frame_prototype.py, 4 held values of
// ct under noise 1e-6 ||x0|| held 1e-2 from T, each from the engine's x(t_k), against DOP853 at
// rtol 1e-13 in t; steps / rhs per held value at the error ||x0|| shown): VODE's Adams (CVODE's
// ancestor, order <= 8) in t 141-151 / 313-345 at 1.4-2.3e-8, in these coordinates ~130 / 230 at
// 1.7e-8, in the frame rotating with the nominal flow (rotating_frame.hpp) 128 / 233 at 1.6e-8;
// Dormand-Prince 5(4) in t 86 / 754 at 3.0e-8, here 44.5 / 308 at 6.2e-9, rotating 44.5 / 355 at
// 1.2e-8. The rotating frame does not pay: near the rest point p = q2 - A q1 is as large as the
// law's field, so the nominal flow is not the leading order where most steps are, and a multistep
// method's steps fall only like (deviation / tolerance)^{1/(q+1)} where it is. In the engine
// (ptsim run, horizon 2, tolerance kCentredPolarLoosening): ct 16,338 -> 8,289 steps (noise 1e-6
// held 1e-2), 2,373 -> 1,627 (held 1e-1), fxt 23,628 -> 12,057 / 3,673 -> 2,688; right-hand side
// evaluations 1.2-1.6x (the pair's 6 per step against Adams' ~2.7, and the dense output below).
//
// DOP853's 8th-order method (erk_integrator.hpp, ErkTable::dormand_prince_8_5, the simulator's
// choice: IntegratorSettings::centred_polar_dop853) instead of Dormand-Prince 5(4): at equal
// error ~half the steps (12 right-hand sides per step instead of 6, ~0.85x the evaluations),
// stepped by ARKODE with its 5th-order embedding and ARKODE's default controller (the tolerance
// factor for equal error: simulator.cpp, kCentredPolarLooseningDop853). Neither the samples nor
// the roots need an interpolant of the method's order: samples come from the second solve below,
// the jump's time is exact (Newton on the interpolant's t, then the second solve and a
// first-order correction), and the loop's own roots (epsilon levels, the scale's bounds) are
// located on ARKODE's cubic interpolant, their state then taken from the second solve there.
//
// To the physical phase this is an Integrator in (t, w) like the others (the simulator does not
// know the coordinates): s() is t, y() is w, step(t_limit) stops exactly at t_limit (a root of
// t(sigma) - t_limit, then t = t_limit), the loop's own roots are located in sigma, dense(t)
// inverts t(sigma) on the step's interpolant (Newton on its first component, monotone: dt/dsigma
// > 0) and takes the state there from a second solve of the step's start (accurate_state: the
// cubic interpolant was 30x less accurate than the steps), last_step() is the last step's length
// in t. Its tolerances: the physical phase's factor
// (Integrator::set_tolerance_factor, the fast regime's tau) times `loosening`, as one absolute
// tolerance on every component of y (all O(1); rho and theta are relative in x_hat).
//
// The rest point's frame. Near the end of a held value the state rings into its rest point, a
// focus: on the dc motor (fxt, noise 1e-3 ||x0|| held 1e-2 T at T = 100) with eigenvalues of the
// polar loop's (rho, theta) rates ~-1.5 +- 25.4 i, -2.0 and 0 (the invariant theta^T P_T theta)
// per unit sigma, 2.6 turns per e-folding of its distance d, ~100 turns per held value, 60 of
// them before the linearised solution's bound admits it (Simulator::Run::rest_until, d ~ 1e-6
// at the held values' tolerance ~1e-9); DOP853 resolves them at ~8-14 steps per turn (its
// accuracy, h |mu| ~ 0.45, not its stability), 450 of the 577 steps of a held value. Once the
// simulator has found the rest point w* (enter_rest_frame, Simulator::Run::rest_until), the held
// value continues in the frame of its linearisation: with u = (rho - rho0, theta), u* that of w*,
// J the Jacobian of u's rates at u* (central differences) and its modal exponential
// (control::ModalExponential: J~ = V diag(mu) V^{-1} the generator actually evaluated),
//     u = u* + e^{(sigma - sigma_c) J} phi,   phi' = e^{-(sigma - sigma_c) J} (u' - J~ (u - u*)),
// an exact change of variables (whatever J's error, which only leaves more in phi'): phi' is the
// field's part beyond the linearisation, O(d^2), so the steps follow the nonlinearity, not the
// turns, and grow as d falls. The frame's origin sigma_c moves with the state (kRestFrameRebase).
// It is entered only about a focus whose turns set the steps (kRestFrameTurns,
// kRestFrameStepTurn), left where its steps shrink (kRestFrameShrink), and a new held value
// (restart) starts in the fixed coordinates again. Measured (tools/plant_audit.py, dc motor,
// steps before -> after): T = 1, noise 1e-6 ||x0|| held 1e-2: fxt 8,380 -> 6,587, pt / ct 8,455 ->
// 6,867 (budget 6,000: the held values' transient before their rest point, ~39 of ~78 steps
// each, ~10 steps per turn of the nominal flow's e^{sigma M_T}, M_T's eigenvalues +- 7.4 i, is
// not this frame's); T = 100, noise 1e-3 held 1e-2: fxt 121,522 -> 60,553; 1e-6 held 1e-2: fxt
// 56,332 -> 33,924, pt / ct 11,543 / 11,538 -> 8,155 / 8,161. Against the physical-time
// reference: noise_fidelity_plants_test.cpp (RestPointFrameAtLongPrescribedTime..., 1.7e-9 ||x0||).
#include <memory>

#include "control/homogeneous_flow.hpp"
#include "simulation/erk_integrator.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/physical_closed_loop.hpp"

namespace ptsim::simulation {

class CentredPolarIntegrator final : public Integrator {
 public:
  // The longest step in sigma (r changes by at most ~e^8 in one step; the transient lasts ~6-9
  // units of sigma): also the bound ARKODE's first-step estimate is given.
  static constexpr double kMaxSigmaStep = 8.0;
  // The difference step of the rest point's frame's Jacobian (O(1) components: truncation
  // ~1e-12, rounding ~1e-10 relative, which only moves the frame, not the solution).
  static constexpr double kRestFrameDifference = 1e-6;
  // The frame's origin moves to the current sigma (a restart of the one-step method there) once
  // e^{(sigma - sigma_c) max|Re mu|} exceeds e^kRestFrameRebase (advance()).
  static constexpr double kRestFrameRebase = 0.3;
  // The frame only about a focus that turns at least this many radians per e-folding of its
  // fastest mode (max|Im mu| / max|Re mu|): dc motor 3.9 (T = 1) and 12.7 (T = 100); the paper's
  // oscillator's rest points (~-1.3 +- 0.8 i) ring too little for the frame's restarts to pay.
  static constexpr double kRestFrameTurns = 2.0;
  // The frame is left (for the rest of the held value) where its step falls below this fraction
  // of the last one before it.
  static constexpr double kRestFrameShrink = 0.25;
  // ... and entered only where the steps are set by the focus's turns: the last step turned it by
  // at least this many radians (dc motor ~0.5; the fast-mode plant's rest points ~0.01, its steps
  // set by its gains of 5e7, where the frame's entries and exits cost 3-21 % more steps).
  static constexpr double kRestFrameStepTurn = 0.1;
  // The collapse's tolerance (simulator.cpp, "The fast regime"). A held value whose anchor lies at
  // least kCollapseTimeScales of its time scales T e^rho0 before the jump it is integrated to is a
  // collapse of rho from rho0 to its rest point at rho' ~ -1 per unit sigma (the homogeneous
  // law's nominal rate), which then has many of its own time scales to forget the errors made on
  // the way; more than kCollapseOnset below the anchor's size its tolerance is loosened by
  // e^{kCollapseExponent (rho0 - rho - kCollapseOnset)}, at most kCollapseGainMax. The exponent:
  // x_hat = c d(rho) theta, so an error delta of theta_i at rho is an error c e^{lambda_i rho}
  // delta in x_hat; with delta = tol e^{beta (rho0 - rho)} it is the anchor's c e^{lambda_i rho0}
  // tol times e^{(lambda_i - beta)(rho - rho0)}, and with beta = lambda_min / 2 (G_d's spectrum
  // is {1, ..., k}) every step's share falls at least like e^{(rho - rho0) / 2} along the
  // collapse. The onset: from e^4 = 55 times below the anchor, where the measured errors of every
  // cell below stayed at or below main's (from the anchor on, the fast-mode plant's collapses of
  // only ~3.6 doubled its error). The rest point's frame keeps the phase's tolerance. Ratios of
  // the time left to the time scale (T = 1, noise 1e-6 ||x0|| held 1e-2 T, fxt): attitude 10-100
  // (every held value reaches its rest point), fast-mode plant 280-930, dc motor and triple
  // integrator all below 10 (95 / 101 below 3; a third of them end before their rest point and
  // hand their error on). Measured: RestPoint.FixedTimeLawOnTheAttitudePlantUnderSmallNoise...,
  // the report of branch attitude (tools/plant_audit.py; the measurement-centred reference with
  // samples every 1e-5 T, ~40 inside each transient, RestPoint.DISABLED_MeasureScenarioFile...).
  // Rejected: no onset (attitude 4,775 steps, 2.7e-8 ||x0||, but the fast-mode plant fxt noise
  // 1e-6 held 1e-2 over 0.12 T 4.6e-7 ||x0|| against main's 2.1e-7); exponent 1 (attitude 3,929
  // steps but 6.6e-8 ||x0||, 1.7x main's: the steps' shares no longer fall); exponent 1 without
  // the time-scale test (dc motor fxt noise 1e-6 held 1e-2 1.5e-7 ||x0||, at T = 100 noise 1e-3
  // held T/100 1.7e-7; triple integrator ct 5.5e-7). kCollapseGainMax is a bound only (the
  // attitude plant's collapses by ~9.3 reach ~14).
  static constexpr double kCollapseTimeScales = 10.0;
  static constexpr double kCollapseExponent = 0.5;
  static constexpr double kCollapseOnset = 4.0;
  static constexpr double kCollapseGainMax = 1e3;
  // `physical`: the physical phase's tolerances (n components), whose factor the phase sets;
  // the polar state gets the absolute tolerance `loosening` times physical.rtol times that factor.
  // `table`: the one-step pair (Dormand-Prince 5(4) or DOP853's dormand_prince_8_5, above).
  CentredPolarIntegrator(PhysicalClosedLoop& loop, const HomogeneousCoordinates& coordinates,
                         const ToleranceSettings& physical, double loosening, ErkTable table);
  ~CentredPolarIntegrator() override;

  double last_step() const override { return last_step_; }
  void dense(double t, Eigen::Ref<math::Vector> out, int derivative = 0) const override;
  // The cubic interpolant's state (no second solve): ~1e-7 ||x0|| off inside long steps.
  void dense_estimate(double t, Eigen::Ref<math::Vector> out) const override;
  const char* solver_name() const override { return "ARKODE"; }
  void begin_run() override;
  // The rest point's frame (the header) about w* (loop coordinates) for the rest of the held
  // value, from the current state: false (nothing changed) where it cannot be built.
  bool enter_rest_frame(const math::Vector& w_star);
  bool in_rest_frame() const;

 private:
  class PolarLoop;

  Counters counters() const override;
  void restart(double t0, double initial_step) override;
  Advance advance(double t_limit, double& t_out) override;
  std::string flag_name(int flag) const override;
  void apply_tolerances(double rtol) override;

  // The inner method's tolerance for the next step: the phase's factor times the collapse's gain
  // (kCollapseTimeScales) for a step towards t_limit.
  void follow_collapse(double t_limit);
  // sigma inside the inner method's last step where t(sigma) = t.
  double sigma_at(double t) const;
  void accurate_state(double sigma, math::Vector& out) const;

  PhysicalClosedLoop& loop_;
  control::ModalExponential rest_modes_;  // e^{s J} of the rest point's frame
  long rest_evaluations_ = 0;             // the frame's Jacobians
  double rest_growth_ = 0;                // max |Re mu| of J
  bool rest_frame_refused_ = false;       // enter_rest_frame declined in this held value
  double rest_entry_step_ = 0;            // the last step before the frame
  std::unique_ptr<PolarLoop> polar_;
  std::unique_ptr<ErkIntegrator> inner_;
  // The dense output's second solve (accurate_state), on its own loop and workspace copy.
  std::unique_ptr<PolarLoop> probe_loop_;
  std::unique_ptr<ErkIntegrator> probe_;
  mutable control::ControllerWorkspace probe_ws_;
  double rtol_, loosening_;
  double phase_factor_ = 1.0;   // the inner method's factor without the collapse's gain
  double collapse_gain_ = 1.0;  // (kCollapseTimeScales)
  double last_step_ = 0, t_prev_ = 0, sigma_prev_ = 0;
  bool started_ = false, retried_ = false;
  mutable math::Vector z_, dz_, za_, w_;
};

}  // namespace ptsim::simulation
