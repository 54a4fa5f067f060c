#pragma once
// The continuous-time input-delay loop with Artstein's predictor (paper, Section "Predictor-based
// stabilization of input delay LTI plant", eq. closedloop_delay_q):
//     x' = A x + B u(t - tau) + q2(t),   x(0) = x0,   u = phi on [-tau, 0)  (eq. initial_condition),
//     y(t) = e^{A tau} x(t) + int_{-tau}^0 e^{-A theta} B u(t + theta) dtheta  (eq. predictor),
//     u(t) in u_ct(y(t) + q1(t), y0)  with its Filippov set at y + q1 = 0     (eq. PT_hom_control_y).
//
// Method. Differentiating the predictor (the paper's derivation of eq. system_y / system_y_pert)
// shows that under this feedback y obeys the DELAY-FREE loop
//     y' = A y + B u(t) + e^{A tau} q2(t),   u(t) in u_ct(y + q1, y0),
//     y0 = e^{A tau} x0 + int_{-tau}^0 e^{-A theta} B phi(theta) dtheta,
// so the engine runs two interleaved integrations:
//   (a) the feedback loop: the delay-free Simulator (simulator.hpp: polar coordinates, exact
//       Filippov arrival of y at the origin) from y0, with the controller's reference y0 (+ the
//       noise's initial offset q0) and the disturbance mapped by e^{A tau} (a matched q2 = B gamma
//       becomes the unmatched e^{A tau} B gamma: it is not rejected, only ISS, eq.
//       ISS_like_estimate_delay);
//   (b) every piece of its control signal (one CVODE step, the stay at the origin, ...) is
//       appended to a ControlHistory (control_history.hpp: constant pieces exact, smooth pieces
//       as degree-8 Chebyshev interpolants in t, both limits at every breakpoint), seeded with phi
//       on [-tau, 0];
//   (c) the plant x' = A x + B u(t - tau) + q2(t) in physical time, reading u(t - tau) from the
//       history. With q2 = 0 by the closed form of its solution, step by step along the history's
//       pieces, x(b + tau) = e^{A (b - a)} x(a + tau) + int_a^b e^{A (b - s)} B u(s) ds, exact to
//       rounding for the piece's constant or polynomial u (Predictor::fit / response: one matrix
//       exponential of size n + p + 1 per step, no step size from A's spectrum; a step spans
//       several smooth pieces between breakpoints when one interpolant reproduces them within
//       rtol ||x|| + atol max ||x||). With q2 != 0 (or set_closed_form_plant(false)) by a second
//       CVODE instance (the spec's method and rtol, atol = the spec's atol times max(|x0|, |y0|),
//       a scale that follows the trajectory once it grows 64-fold: kPlantScaleGrowth), with stop
//       times (and re-initialisation) at every breakpoint of u plus tau, at the jumps of q2 and
//       at the breakpoints of phi plus tau. The plant is
//       advanced whenever the feedback loop is a fixed fraction c of tau ahead of it
//       (kPlantLagFraction in delayed_simulator.cpp), never beyond the end of the history, so the
//       predictor of x(t) is computable at every t the plant reaches; pieces older than t - tau
//       are dropped: the history holds about (1 + c) tau/(step size) pieces, bounded by tau, not
//       by the horizon.
//
// What is recorded (RunResult): t the sample times; x the directly integrated plant state;
// x_measured = x (in eq. closedloop_delay_q the noise q1 acts on the predictor, not on x); y the
// feedback loop's predictor y(t) (the state the feedback acts on; y + q1 is what the controller
// sees); u(t) the control computed at t (the plant receives it at t + tau); r = ||x/c||_d with
// c = ||x0|| (the P_T norm; ||y0|| if x0 = 0, 1 if both are 0). Both norms are evaluated in the
// design's coordinates xi = Phi^{-1} x (homogeneous_coordinates.hpp), where the pair (P_T, G_d) is
// refined and certified, as in the feedback loop; the plant itself, which needs only (A, B), is
// integrated in x.
//
// Settling time. For t >= tau, x(t) = y(t - tau) + int_{t-tau}^t e^{A(t-s)} q2(s) ds (Cauchy
// formula, proof of Theorem thm:PT_predictor and of the ISS theorem).
//   * q2 = 0: x(t) = y(t - tau) exactly, so x reaches the origin at t_y + tau and stays there
//     (Theorem thm:PT_predictor: t_y = T and the settling time is T + tau for phi = 0 and every
//     x0 != 0). Reported: settling_time = t_y + tau, with the feedback loop's error bound
//     (status settled if that is <= horizon), arrival/exit times shifted by tau. At t_y + tau the
//     plant's integrator is stopped and x is set to 0 exactly (the identity); the integrated
//     value there, ||x(t_y + tau-)||, is only as accurate as the plant's propagation and the
//     feedback loop's y: DelayedSimulator::diagnostics().snap_jump. An open-loop unstable plant's
//     x leaves the identity (its rounding grows as e^{alpha t}): a snap jump above 1e-3 max ||y||
//     or ||x(t_k)|| > 2 max ||y|| at a sample t_k >= tau is a solver_failure that says so
//     (identity_departure in delayed_simulator.cpp). If y0 = 0
//     (phi != 0 with the paper's x0* = -e^{-A tau} int e^{-A theta} B phi, the counter-example after
//     Theorem thm:PT_predictor) t_y = 0 and the settling time is tau (0 if also x0 = 0 and
//     phi = 0); the engine does not search [0, tau) for an earlier permanent zero of x, which
//     would need B phi = 0 on a stretch of (-tau, 0). y0 is computed as a difference; when it is
//     below 16 eps (||e^{A tau} x0|| + ||int e^{-A theta} B phi||) it is rounding noise of an exact
//     zero and is set to 0.
//   * q2 != 0: the integral term keeps x away from exact zero (even if y is held at 0): status
//     not_settled, settling_time NaN; the epsilon-settling times and the final residual (from the
//     integrated x) measure the practical convergence.
// epsilon_settling_times always come from the integrated x: the crossings of r are found at the
// plant's steps and located by bisection on its dense output (an excursion inside one step is not
// seen). final_residual is sup ||x|| over the final window at the plant's steps and samples.
// max_abs_u covers phi and the feedback's u; steps, rhs_evaluations and reinitializations add
// both integrations; events are the feedback loop's.

#include <memory>
#include <string>

#include "math/homogeneous_norm.hpp"
#include "simulation/control_history.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/predictor.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {

class DelayedSimulator final : public RunSimulator {
 public:
  // Validates the spec; throws math::InputError unless delay.tau > 0 and sampling.scheme is
  // continuous (use make_simulator).
  explicit DelayedSimulator(const ClosedLoopSpec& spec);
  ~DelayedSimulator() override;
  DelayedSimulator(const DelayedSimulator&) = delete;
  DelayedSimulator& operator=(const DelayedSimulator&) = delete;

  // One run from x0 (any x0, including 0: with phi != 0, y0 != 0). Throws math::InputError for a
  // wrong size or non-finite x0, or y0 = 0 with noise or a disturbance (the feedback loop's
  // coordinates are scaled by ||y0||).
  RunResult run(const Vector& x0, std::uint64_t seed) override;
  const ClosedLoopSpec& spec() const override { return spec_; }
  // Polled by the plant's steps and the predictor loop's (feedback_).
  void set_stop(StopRequest stop) override;

  // What the last run measured about itself (tests, benchmarks).
  struct Diagnostics {
    Vector y0;                         // the predictor at t = 0 (the feedback loop's x0)
    double snap_jump = std::numeric_limits<double>::quiet_NaN();  // ||x(t_y + tau-)||_2 (q2 = 0, settled)
    std::size_t max_history_pieces = 0;    // the most pieces the history held at once
    std::size_t max_history_capacity = 0;  // its largest capacity (slots)
    // With set_check_predictor(true): predicted.col(k) = Predictor::apply(x(t_k), history, t_k)
    // at every sample (n x K), and the largest ||predicted_k - y_k||_2 against the feedback
    // loop's y samples; otherwise empty and NaN.
    Matrix predicted;
    double max_predictor_mismatch = std::numeric_limits<double>::quiet_NaN();
  };
  const Diagnostics& diagnostics() const { return diagnostics_; }
  // Evaluates the predictor formula (eq. predictor) from the integrated x and the history at
  // every sample: an independent check of the method (costs a matrix exponential per piece).
  void set_check_predictor(bool on) { check_predictor_ = on; }
  // q2 = 0: the plant by its closed form per piece of the history (on, the default) or, off, by
  // CVODE in physical time as under a disturbance (the second method, for tests and benchmarks).
  void set_closed_form_plant(bool on) { closed_form_plant_ = on; }

 private:
  class Plant;
  class Run;
  ClosedLoopSpec spec_;
  std::unique_ptr<Simulator> feedback_;  // the predictor's delay-free loop
  Matrix q2_map_;                        // q2 = q2_map gamma: B (matched) or I, plant coordinates
  plant::MappedSignal q2_;
  ControlHistory history_;
  Predictor predictor_;
  HomogeneousCoordinates coordinates_;   // xi = Phi^{-1} x, the design's (P_T, G_d) in xi
  math::HomogeneousNorm norm_;           // ||.||_d in xi
  std::unique_ptr<Plant> plant_;
  std::unique_ptr<CvodeIntegrator> integrator_;
  std::vector<double> sample_times_;  // output sample times (empty: none kept)
  bool check_predictor_ = false;
  bool closed_form_plant_ = true;
  Diagnostics diagnostics_;
};

// The check of a q2 = 0 run's recorded x against the identity x(t) = y(t - tau) (proof of Theorem
// thm:PT_predictor; DelayedSimulator::run applies it, exposed for tests): the snap's jump
// ||x(t_s + tau-)|| (snap_jump, NaN if none) <= 1e-3 max ||y||, ||x(t_k)|| <= 2 max ||y|| at the
// samples t_k >= tau, and ||x(t_k) - y(t_k - tau)|| <= max(1e-3, unit kappa(t_k)) max ||y|| at the
// samples whose t_k - tau is a sample, kappa(t) = max_{r <= t} ||e^{A r}||_F the open-loop
// propagation's amplification, unit the plant's relative error per step (eps for the closed form,
// rtol for CVODE). y: the feedback loop's samples (column k at res.t[k]). Returns what failed, ""
// if nothing.
std::string identity_departure(const Matrix& A, double tau, const RunResult& res, const Matrix& y,
                               const Vector& x0, const Vector& y0, double snap_jump, double unit);

}  // namespace ptsim::simulation
