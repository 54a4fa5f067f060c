#pragma once
// Closed-loop simulation of  x' = A x + B u + q2(t),  u = controller(t, x + q1(t); x0 + q0)
// on CVODE and ARKODE (SUNDIALS 6.4), with the Filippov switch at x = 0 and the min{1,.} switch
// as events.
//
// Coordinates and time (why): near the origin the state's components shrink at different powers
// of (T - t), the eigenvalues of G_d, and ||x||_d ~ (T - t): in the plant's coordinates and in t
// the approach is log-periodic with ever shorter steps and tolerances swamp the small components.
// The simulator therefore integrates in homogeneous polar coordinates of the coordinates xi in
// which G_d is diagonal (xi = Phi^{-1} x, Phi = eigenvectors of G_d):
//     xi = ||x0|| d(rho) theta,   rho = ln ||x/||x0|| ||_d,   theta^T P theta = 1,
// in the regularised time sigma with dt/dsigma = T e^rho (tau = t/T is carried as a state). With
// w = d(-rho) (dxi/dt)/||x0||,
//     drho/dsigma   = T e^rho  theta^T P w / theta^T P G theta,
//     dtheta/dsigma = T e^rho (w - (drho/dt) G theta),
// every component is O(1) and smooth; the nominal loop under u_ct has drho/dsigma = -1 exactly.
// In xi the design's exact structure is enforced: G = diag of the integers 1..k, A0 has entries
// only where lambda_i = lambda_j + 1, B has rows only where lambda_i = 1 (eq. hom_A0), so the
// homogeneity that makes the settling time exact holds to the last bit as the state shrinks.
//
// Events (CVODE root finding, then CVodeReInit): the controller's switch surfaces and arrival
// rho = ln(arrival_threshold); the epsilon-crossings of rho - ln(eps) are recorded without a
// restart (they are observations, not discontinuities). Known times in t (jumps of
// piecewise-constant noise and disturbances, the horizon) cannot be CVODE stop times because the
// independent variable is sigma, and t(sigma) is not known in advance; they are the roots of the
// state component tau - t_k/T, which crosses zero transversally (dtau/dsigma = e^rho > 0), and t is
// then set to t_k exactly before the restart, so no held value is ever used on the wrong side of
// its jump.
//
// Phases. A run is a sequence of phases (Simulator::Run in simulator.cpp, a method each):
//   polar     the formulation above, from t = 0;
//   origin    x = 0 held while the equivalent control exists (below), then the polar phase again;
//   physical  physical time t in xi = S w (physical_closed_loop.hpp), from the hand-over to the
//             horizon; known times are CVODE stop times there.
//   tv        the time-varying baseline under held noise from t = 0 to its freeze: linear with
//             constant coefficients in s = -ln(1 - t/T) and z = d(s) x_hat, solved exactly
//             per held value like the linear phase (simulator.cpp), then the linear phase;
//   linear    for a loop linear and time-invariant from then on (lin, linear; tv once frozen)
//             under any forcing (noise and disturbance none, constant, held or sinusoidal):
//             the physical phase's state solved exactly from one known time (jumps, the
//             horizon) to the next, one step per such segment, sinusoids exact through their
//             oscillators (linear_segment_propagator.hpp).
// The polar formulation is centred on x = 0, the singular point of the nominal law; it degenerates
// where the law has no singularity there. The hand-over to the physical phase (a root of the polar
// loop, exact in t; x is continuous across it) happens
//   * for a law continuous at the origin (U0 = {0}: lin, linear, tv) when r falls to
//     PolarClosedLoop::kDecayHandover: from there on
//     the loop is (nearly) linear and decays exponentially, which costs the regularised time
//     dt/dsigma = T r ever more sigma per unit t (tv frozen at 0.99 T took > 200,000 steps before);
//   * under measurement noise when ||x|| <= PolarClosedLoop::kNoiseHandover ||q1(t)||: the law's
//     singular point x_hat = 0 is
//     x = -q1, as close as the origin, and the state passes near x = 0 with a non-zero velocity,
//     each passage costing the polar coordinates ~ln(1/r) units of sigma (the noisy robustness
//     study hit its step caps there).
// Runs without noise under the discontinuous laws (pt, ct, fxt) never hand over: they keep the
// polar method and its exact arrival bitwise. In every phase a restart at a jump of a held input
// keeps the last step size (Integrator::reset's initial step).
// The method. Under held (random) measurement noise every jump restarts the integration, and a
// multistep method pays for each restart: CVODE's Adams climbs back from order 1, ~19 steps per
// held value at rtol 1e-12 whatever the initial step. Such runs therefore integrate the polar
// phase and the non-stiff physical phase with a one-step method (ErkIntegrator, ARKODE's
// Dormand-Prince 5(4), chosen by measurement: erk_integrator.cpp), which keeps nothing but the
// step size across a restart: ~1 step per held value where the hold is shorter than the natural
// step (ct, noise 1e-3 ||x0|| held 1e-4 T: 1.08 per held value before T, 19-20 with Adams). In the
// polar phase the held inputs are then evaluated at the start of the segment
// (PolarClosedLoop::set_segment_start), so the step that overshoots the next jump sees a smooth
// right-hand side and the jump is its known-time root. Runs without held noise keep CVODE,
// bitwise. The physical phase of pt, ct and fxt keeps Adams where the noise is held longer than
// kOneStepMaxHold T (simulator.cpp: the rest points' transients cost less with a multistep
// method). Where the natural step is shorter than the hold (hold >= 1e-1 T, noise <= 1e-3) the
// order-5 pair costs up to ~1.3 times Adams (bench/README.md, "Noisy runs against the step budget").
// In the physical phase the time-varying baseline integrates with BDF (its frozen gain makes the
// loop stiff by the factor 1/tv_freeze_fraction), every other law with the configured method (the
// one-step method under held noise).
// Under noise the physical phase is centred on x_hat = 0 (physical_closed_loop.hpp, "The
// centre") and integrates to the run's own absolute accuracy rtol ||x0||, at most 1e-6 relative to
// x_hat, instead of rtol relative to x_hat (simulator.cpp, "The accuracy of noisy runs"). For pt, ct and fxt between jumps of held inputs the loop is autonomous: once the
// state is certified to sit at a stable rest point of the held value (rest_point.hpp), the run
// advances to the next jump in one step (the fast regime after T, where x_hat rests far below
// the noise). Other laws switch to BDF for the rest of the run once one held value costs the
// configured method more than kStiffSegmentSteps steps (simulator.cpp). A held value after one
// that ended at its rest point (the fast regime, held longer than kOneStepMaxHold T) is
// integrated in polar coordinates and regularised time centred on x_hat = 0 instead, by the
// one-step method (centred_polar_integrator.hpp: ~70 steps per held value against ~150 with
// Adams in t).
//
// Settling time. ||x||_d reaches 0 without a sign change, so arrival is detected when r crosses
// arrival_threshold = eps_a (default 1e-12) at t_a; then the remaining time is extrapolated with
// the rate at the event: t_s = t_a + eps_a / |dr/dt|(t_a). Nominally dr/dt = -1/T exactly (proof
// of Theorem thm:PT_hom_control), so t_s = t_a + T eps_a. The error bound reported is
// eps_a / |dr/dt| (the full remaining time), i.e. T eps_a = 1e-12 T nominally
// (settling_time_error_bound); the integration error of t(sigma) comes on top, and
// settling_time_error_estimate accounts for both (settling_error_estimate.hpp).
//
// The origin (sliding mode). At x = 0 the feedback is the set U0 (Controller::filippov_set). If
// the measurement is exact and the equivalent control u_eq with B u_eq + q2(t) = 0 exists and lies
// in U0, x = 0 is held (x' = 0) and the run continues in "origin mode": U0 membership of u_eq(t)
// is monitored on a grid of step h_check (for a sinusoid: a fixed number of points per period and
// per horizon, the named constants of Run::sinusoid_check_step in simulator.cpp) refined by
// bisection; when u_eq leaves U0 (or q2 is not in range(B)) the state leaves the origin with
// x' = B u* + q2, u* the point of U0 closest to u_eq, and polar integration restarts at
// r = 4 eps_a after the short explicit step that gets it there. Arrival and exit times are
// recorded. With measurement noise, x_hat != 0 at x = 0 and the control is single-valued: no
// sliding mode exists and integration continues through the origin's neighbourhood.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "control/controller.hpp"
#include "control/sampled_feedback.hpp"
#include "plant/signal.hpp"
#include "simulation/closed_loop_spec.hpp"
#include "simulation/control_history.hpp"
#include "simulation/run_result.hpp"

namespace ptsim::simulation {

// A request to end the runs in progress early (the command running them saw SIGINT or SIGTERM;
// the simulators know nothing of signals): true once they are to stop. Called from the thread
// that runs the simulator, so it must be safe to call there (e.g. read an atomic flag).
using StopRequest = std::function<bool()>;

// How often a run polls its StopRequest: at every accepted step of an integrator (polar,
// physical, centred, stiff; the delayed plant's CVODE or closed-form steps), every
// kStopPollSubsteps sub-steps of the exact propagators (linear phase, u_ct's linear region, the
// time-varying baseline before its freeze: a held value can take ~4e7 of them, simulator.cpp
// kLinearSubstepsPerStep) and every kStopPollInstants instants of a sampled loop without a
// disturbance (its hold is one matrix product). A step costs microseconds and 256 sub-steps
// ~0.1 ms (the frozen tv loop of tests/data/random_plant_rand04_stiff.yaml under held noise:
// 5e6 sub-steps in ~1.2 s), so a stop is seen within a millisecond: `ptsim run` on that run
// exited 23 ms after SIGINT, the run written. The poll costs nothing measurable (2026-12-25,
// against main ffdfc84: a 640-run sweep of ct, fxt, lin, tv x noise 0, 1e-3 x continuous,
// explicit took 1.00-1.02 s of CPU with either binary; that tv run 1.39 s against 1.49 s, the
// machine's noise) and changes no number (the 24 single-run scenarios/ and that sweep: /runs
// bitwise the same).
inline constexpr long kStopPollSubsteps = 256;
inline constexpr long kStopPollInstants = 256;

// Any closed-loop simulator: built once for a spec (validated, design transformed, memory
// allocated), then run for many initial states and seeds (sweeps).
class RunSimulator {
 public:
  virtual ~RunSimulator() = default;
  // One run from x0 with the run's seed (see simulate_run()).
  virtual RunResult run(const Vector& x0, std::uint64_t seed) = 0;
  virtual const ClosedLoopSpec& spec() const = 0;
  // Polled during every later run (kStopPollSubsteps above); once it returns true the run ends
  // at the time t it reached with status interrupted (message interrupted_text(t)), keeping the
  // samples and statistics recorded up to t: those of the uninterrupted run, bitwise (the poll
  // changes nothing else). Empty (the default): never. Simulators made of others (the delayed
  // loop's feedback Simulator, EstimatingSimulator's companion) pass it on.
  virtual void set_stop(StopRequest stop) { stop_ = std::move(stop); }

 protected:
  bool stop_requested() const { return stop_ && stop_(); }

 private:
  StopRequest stop_;
};

// The simulator the spec asks for: the continuous delay-free Simulator below, the continuous
// predictor loop for tau > 0 (delayed_simulator.hpp), or the sampled-data loop for the explicit
// and consistent schemes (sampled_simulator.hpp), wrapped in an EstimatingSimulator when
// spec.integrator.error_estimate is on (settling_error_estimate.hpp). Validates the spec first.
std::unique_ptr<RunSimulator> make_simulator(const ClosedLoopSpec& spec);

class PolarClosedLoop;
class PhysicalClosedLoop;
class LinearSegmentPropagator;
class Integrator;
class CvodeIntegrator;
class PolarIntegrator;
struct HomogeneousCoordinates;

// Observes the control signal u(t) of a Simulator run (the delayed simulator records it in its
// ControlHistory, delayed_simulator.hpp). Pieces are reported in increasing t and tile [0, end of
// the run] without gaps (each starts where the previous one ended): one per accepted CVODE step
// (in the rotating frame pieces of it, simulator.cpp kObservedRotatingTurnRate; smooth; `source` evaluates u on the step's dense output, in physical time), the short
// extrapolated stretch [t_a, t_s] before the origin (u(t_a), constant), the stay at the origin
// (the equivalent control: constant between jumps of q2, or smooth stretches of at most
// h_check), and the explicit exit step (constant). `breakpoint`: u or one of its derivatives may
// jump at t0 (the integration restarted there after an event or a known time). With an observer
// the controller is also evaluated at the interpolation nodes, on a copy of the run's controller
// workspace (as dense samples are), so the run is bitwise the unobserved one.
class ControlObserver {
 public:
  virtual ~ControlObserver() = default;
  virtual void smooth(double t0, double t1, bool breakpoint, const ControlSource& source) = 0;
  virtual void constant(double t0, double t1, bool breakpoint, const Eigen::Ref<const Vector>& u) = 0;
  // The state reached the origin at t_s (the run's arrival time, after extrapolation).
  virtual void arrived(double /*t_s*/) {}
};

// A simulator for one closed-loop specification, reused across runs (sweeps): the design is
// transformed, the controller built and the CVODE memory allocated once.
// The continuous-time, delay-free loop (spec.delay.tau = 0, spec.sampling.scheme = continuous).
class Simulator final : public RunSimulator {
 public:
  // Validates the spec (validate(), closed_loop_spec.hpp); throws math::InputError for a delayed
  // or sampled spec. disturbance_map: if non-empty (n x k), q2 = disturbance_map gamma(t) with
  // gamma in R^k the disturbance signal, in the plant's coordinates, and disturbance.matched is
  // ignored. The delayed simulator passes e^{A tau} B (or e^{A tau}) for the loop of its
  // predictor, y' = A y + B u + e^{A tau} q2 (eq. system_y_pert), where a matched q2 becomes
  // unmatched.
  explicit Simulator(const ClosedLoopSpec& spec, const Matrix& disturbance_map = Matrix());
  ~Simulator() override;
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;
  // One run (see simulate_run()).
  RunResult run(const Vector& x0, std::uint64_t seed) override { return run(x0, seed, nullptr); }
  // The same run, reporting its control signal to `observer` (if not null) as it is computed.
  RunResult run(const Vector& x0, std::uint64_t seed, ControlObserver* observer);
  const ClosedLoopSpec& spec() const override { return spec_; }

 private:
  class Run;
  ClosedLoopSpec spec_;
  std::unique_ptr<HomogeneousCoordinates> coordinates_;
  std::unique_ptr<const control::Controller> controller_;  // the law; per-run data in Run
  plant::MappedSignal q1_, q2_;
  std::unique_ptr<PolarClosedLoop> loop_;
  std::unique_ptr<PolarIntegrator> integrator_;  // the polar phase's (rotating_frame.hpp)
  std::unique_ptr<PhysicalClosedLoop> physical_loop_;
  std::unique_ptr<Integrator> physical_integrator_;
  std::unique_ptr<Integrator> stiff_integrator_;  // BDF for the fast regime under noise
  // The fast regime's held values of pt, ct and fxt (centred_polar_integrator.hpp; null where
  // the regime cannot occur).
  std::unique_ptr<Integrator> centred_integrator_;
  // The noise's hold is at most kOneStepMaxHold T (simulator.cpp): the one-step method in t,
  // unless a run's transients are shorter (Run::Run).
  bool short_hold_ = false;
  // The exact solution of a loop linear and time-invariant from linear_from_ on (lin, linear,
  // tv after its freeze; null for the other laws): A_cl = A + B K, and B K for the held forcing.
  std::unique_ptr<LinearSegmentPropagator> linear_;
  // The time-varying baseline before its freeze under held noise, exactly in the time
  // s = -ln(1 - t/T) and z = d(s) x_hat (simulator.cpp, "The time-varying baseline before its
  // freeze"; null elsewhere).
  std::unique_ptr<LinearSegmentPropagator> tv_dilated_;
  double linear_from_ = 0;
  Matrix linear_gain_, linear_BK_;
  // u_ct's linear region under held noise (simulator.cpp, kLinearRegionMargin): the exact
  // solution of x_hat' = (A + B K_lin) x_hat + q2 - A q1 where ||x_hat / c||_d >= 1, u = K_lin
  // x_hat (null for the other laws and inputs).
  std::unique_ptr<LinearSegmentPropagator> ct_linear_;
  Matrix ct_linear_gain_, ct_linear_BK_;
  std::vector<double> sample_times_;             // output sample times (empty: none kept)
  std::unique_ptr<math::HomogeneousNorm> norm_;  // ||.||_d in xi coordinates
  Matrix B_pinv_;                                // (B^T B)^{-1} B^T in xi
  // Some of q2 lies outside range(B), no noise (simulator.cpp, "Unmatched disturbances near the
  // origin").
  bool unmatched_ = false;
};

// One run of make_simulator(spec) from x0 (x0 = 0 gives the zero solution, status settled at
// t = 0). `seed` is the run's
// seed (seeds.hpp: run i of a scenario uses run_seed(master, i)); its random signals use
// stream_seed(seed, SeedStream::noise / disturbance).
// Throws math::InputError for a non-finite x0 or a wrong size; a CVODE failure is a status.
RunResult simulate_run(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed);

}  // namespace ptsim::simulation
