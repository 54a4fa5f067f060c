#pragma once
// The closed-loop specification: what every simulator (make_simulator) runs, as plain structs with
// defaults. The settings are the YAML schema of a scenario file (scenarios/README.md documents each
// key with its unit and default); the scenario loader reads them, and the design comes from
// scenario::closed_loop_spec (engine/scenario/closed_loop_spec.hpp).
//
// Validation. Every rule on these fields is stated once, in validate_settings() below. A violated
// rule throws SpecError with the field's key path as written in a scenario file
// ("integrator.arrival_threshold", "delay.initial_control.times[2]") and what was expected and
// found; the scenario loader maps the path to the key's line and column, so a file gets
// "<file>:<line>:<column>: <key.path>: <message>", and a spec built in code gets
// "<key.path>: <message>".

#include <optional>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/sampled_feedback.hpp"
#include "design/prescribed_time_design.hpp"
#include "math/enum_names.hpp"
#include "math/linalg.hpp"
#include "plant/signal.hpp"

namespace ptsim::simulation {

using math::Matrix;
using math::Vector;

enum class IntegrationMethod { adams, bdf };
inline constexpr math::EnumNames<IntegrationMethod, 2> kIntegrationMethodNames{
    {{IntegrationMethod::adams, "adams"}, {IntegrationMethod::bdf, "bdf"}}};
inline const char* to_string(IntegrationMethod m) { return math::name_of(kIntegrationMethodNames, m); }

// The frame of the polar phase (rotating_frame.hpp): rotating with the nominal flow e^{s M_T}
// (CVODE integrates the deviation from it), or fixed (CVODE integrates (tau, rho, theta)).
// Rotating applies to the homogeneous laws (pt, ct, fxt) without noise and disturbance; the other
// runs use the fixed frame whatever is set.
enum class IntegrationFrame { rotating, fixed };
inline constexpr math::EnumNames<IntegrationFrame, 2> kIntegrationFrameNames{
    {{IntegrationFrame::rotating, "rotating"}, {IntegrationFrame::fixed, "fixed"}}};
inline const char* to_string(IntegrationFrame f) { return math::name_of(kIntegrationFrameNames, f); }

// The largest arrival threshold eps_a: arrival is the crossing of r = eps_a, and the settling time
// is extrapolated from it with the rate at the event (simulator.hpp, "Settling time"), an error of
// order eps_a T; above 1e-3 the loop is not yet in its final approach.
inline constexpr double kMaxArrivalThreshold = 1e-3;

struct IntegratorSettings {
  IntegrationMethod method = IntegrationMethod::adams;
  IntegrationFrame frame = IntegrationFrame::rotating;  // of the polar phase (see above)
  double rtol = 1e-12;              // CVODE relative tolerance in (0, 1) (settling error ~5e-12 T)
  double atol = 1e-13;              // absolute tolerance (> 0) of the O(1) polar coordinates
  long max_steps = 0;               // per run, >= 1; 0: the default (default_step_limit)
  double arrival_threshold = 1e-12; // eps_a in (0, kMaxArrivalThreshold): r below which the origin is reached
  int max_origin_events = 1000;     // arrivals + exits per run (>= 1) before status event_limit
  // Under a disturbance without noise: the polar phase's tolerances graded by the state, the
  // run's absolute accuracy (simulator.cpp, "The accuracy of disturbed runs"); false: rtol
  // relative to the polar state throughout (the method before it).
  bool graded_tolerances = true;
  // With graded tolerances under a matched disturbance: the turns after one recorded turn of the
  // tail in closed form (simulator.cpp, "The tail of matched-disturbance runs"); false: integrated
  // step by step (the method before it). Engine API only (tests, benchmarks).
  bool tail_closed_form = true;
  // The solvers' compact vector operations (integrator.cpp; bit for bit NVECTOR_SERIAL's results
  // in fewer calls); false: NVECTOR_SERIAL's own (the method before them). Engine API only
  // (benchmarks).
  bool compact_vector_operations = true;
  // The fast regime's held values in centred polar coordinates (centred_polar_integrator.hpp)
  // by DOP853's 8th-order method; false: Dormand-Prince 5(4) (the method before it). Engine API
  // only (tests, benchmarks).
  bool centred_polar_dop853 = true;
  // The noisy fixed-frame polar phase (before the hand-over) by DOP853's 8th-order method, its
  // samples from a second solve (simulator.cpp, kPolarLooseningDop853); false: Dormand-Prince
  // 5(4) (the method before it). Engine API only (tests, benchmarks).
  bool polar_dop853 = true;
  // Every held value of pt, ct and fxt under a long hold in those centred polar coordinates
  // (simulator.cpp, Run::restart_physical); false: only those after a held value that ended at
  // its rest point, the others by CVODE's Adams in t (the method before it; also with
  // centred_polar_dop853 false). Engine API only (tests, benchmarks).
  bool centred_every_held_value = true;
  // fxt under holds <= kOneStepMaxHold T in those centred polar coordinates where its transients
  // are short in the law's scale (simulator.cpp, kShortHoldTransients); false: the one-step
  // method in t for every such hold (the method before it). Engine API only (tests, benchmarks).
  bool centred_short_holds = true;
  // Under held noise with BDF configured, pt, ct and fxt on the one-step methods (their loop's
  // linear part A + B K0 is nilpotent: simulator.cpp, kExplicitPolarTolerance); false: BDF as
  // configured (the method before it). Engine API only (benchmarks).
  bool explicit_under_held_noise = true;
  // The time-varying baseline before its freeze under held noise exactly per held value in
  // s = -ln(1 - t/T) (simulator.cpp, Simulator::Simulator, "tv_dilated_"); false: step by step
  // in t (the method before it). Engine API only (benchmarks).
  bool tv_dilated = true;
  // RunResult::settling_time_error_estimate from a companion run (settling_error_estimate.hpp).
  // Absent: the command's default (on for `ptsim run` and ptsim.run, off for sweeps and for
  // make_simulator itself).
  std::optional<bool> error_estimate;
};

struct DisturbanceSettings {
  bool matched = true;            // q2 = B gamma(t) (gamma in R^m), or a general q2 in R^n
  plant::SignalSpec signal;       // kind zero: no disturbance
};

struct NoiseSettings {
  plant::SignalSpec signal;       // q1(t); kind zero: exact measurement
  Vector initial_offset;          // q0: x_hat_0 = x0 + q0 (empty: zero)
};

// Where the output samples lie (simulation/output_grid.hpp): uniform in t, or uniform up to
// log_start T and then geometric in T - t down to log_floor T.
enum class OutputSampling { uniform, log_to_T };
inline constexpr math::EnumNames<OutputSampling, 2> kOutputSamplingNames{
    {{OutputSampling::uniform, "uniform"}, {OutputSampling::log_to_T, "log_to_T"}}};
// The name of a sampling kind as written in a scenario file: "uniform", "log_to_T".
inline const char* to_string(OutputSampling s) { return math::name_of(kOutputSamplingNames, s); }

struct OutputSettings {
  double sample_period = 0.001;   // dense samples at min(k * sample_period, horizon),
                                  // k = 0..floor(horizon/period + 1e-6)
  OutputSampling sampling = OutputSampling::uniform;
  double log_start = 0.9;         // log_to_T: geometric in T - t from t = log_start T
  double log_floor = 1e-12;       // log_to_T: down to T - t = log_floor T
  int samples_per_decade = 20;    // log_to_T: samples per decade of T - t
  std::vector<double> epsilons{1e-3, 1e-6, 1e-9};  // each in (0, 1]
  double final_window = 0.1;      // final_residual = sup ||x|| over [horizon - window, horizon]
  bool keep_samples = true;       // false: statistics only (sweeps)
};

// Input delay: x' = A x + B u(t - tau) + q2 (eq. mainsystem), with the initial control
// u = phi on [-tau, 0) (eq. initial_condition) and the predictor feedback
// u(t) in u_ct(y(t) + q1, y0) (eq. predictor, PT_hom_control_y). tau = 0: delay-free.
enum class InitialControlKind { zero, constant, samples };
inline constexpr math::EnumNames<InitialControlKind, 3> kInitialControlKindNames{
    {{InitialControlKind::zero, "zero"},
     {InitialControlKind::constant, "constant"},
     {InitialControlKind::samples, "samples"}}};
inline const char* to_string(InitialControlKind k) { return math::name_of(kInitialControlKindNames, k); }

struct DelaySettings {
  double tau = 0;                  // >= 0, time units of A
  InitialControlKind initial_control = InitialControlKind::zero;
  Vector phi_value;                // constant: phi = phi_value (m)
  // samples: phi(t) = phi_values.col(j) on [phi_times[j], phi_times[j+1]) (zero-order hold),
  // phi_times strictly increasing, phi_times[0] = -tau, all < 0; the last value holds up to 0.
  std::vector<double> phi_times;
  Matrix phi_values;               // m x phi_times.size()
};

// Sampled-data control (zero-order hold with period h, samples at t_k = k h): `continuous` is the
// continuous-time feedback; `explicit_hold` holds u(x_k) over [t_k, t_k + h); `consistent` is the
// consistent discretization (control/sampled_feedback.hpp; the loop: sampled_simulator.hpp).
using control::SamplingScheme;  // continuous, explicit_hold, consistent (sampled_feedback.hpp)
using control::to_string;
struct SamplingSettings {
  SamplingScheme scheme = SamplingScheme::continuous;
  double period = 0;               // h > 0 (explicit_hold, consistent); h <= T
  // consistent: the samples L >= nn of the least-norm landing (sampled_feedback.hpp); 0: L = nn.
  int landing_samples = 0;
};

struct ClosedLoopSpec {
  design::PrescribedTimeDesign design;
  control::ControllerOptions controller;
  DisturbanceSettings disturbance;
  NoiseSettings noise;
  IntegratorSettings integrator;
  OutputSettings output;
  DelaySettings delay;
  SamplingSettings sampling;
  double horizon = 2.0;
};

// The supported input range of the prescribed time T, [1e-6, 1e6] time units of A. Outside it a
// spec is refused (exit 2 from the CLI) instead of a result that looks valid (a loop reported
// settled at t = 0, not_settled after nine steps, gains of NaN).
inline constexpr double kMinPrescribedTime = 1e-6, kMaxPrescribedTime = 1e6;
// The largest number of output samples (horizon / output.sample_period) and of held values of a
// sampled control or a random signal (horizon / period) a spec may ask for.
inline constexpr double kMaxSampleCount = 1e7;

// The step cap of a run whose integrator.max_steps is 0 (the default): kDefaultStepLimit, or
// under a held random measurement noise or disturbance (SignalKind::random) kStepLimitPerBudget
// times issue 12's cost budget 2,000 + 20 x the held values of both signals in the horizon,
// whichever is larger. The cap only stops a run that went astray; under short holds a fixed
// 200,000 lay below the budget itself (hold 1e-4 over a horizon 2: 402,000), so runs the engine
// serves within its documented cost stopped at it (spacecraft attitude, fxt, noise 1e-6 ||x0||
// held 1e-4 at T = 1: t = 1.38 of 2, ~290,000 steps needed). 10x leaves room for the cells known
// to cost more than the budget (bench/README.md, "Where the budget holds and where not": up to ~8x at
// holds 1e-3 and 1e-4 on the fast-mode plant) while a run astray still stops.
inline constexpr long kDefaultStepLimit = 200000;
inline constexpr long kStepLimitPerBudget = 10;
long default_step_limit(const ClosedLoopSpec& spec);
// `spec` with integrator.max_steps 0 replaced by default_step_limit(spec) (what the simulators
// run and report as their spec()).
ClosedLoopSpec with_step_limit(ClosedLoopSpec spec);

// A violated rule of validate_settings(): what() = "<path>: <message>".
class SpecError : public math::InputError {
 public:
  SpecError(std::string path, std::string message);
  // The key path as in a scenario file: keys joined by '.', list indices as [i] from 0.
  const std::string& path() const { return path_; }
  // "expected ..., got ...".
  const std::string& message() const { return message_; }

 private:
  std::string path_, message_;
};

// The text of a number in SpecError messages: the shortest %g that reads back as x ("0.1",
// "5e+08", "1.4142135623730951e+150").
std::string number_text(double x);

// What the settings are checked against: the prescribed time T (key path "T") and the sizes of
// the plant, A n x n and B n x m.
struct PlantShape {
  double T = 1;
  Eigen::Index n = 0, m = 0;
};

// Every rule on the settings of `spec` for a plant of shape `plant` (spec.design is not read):
// ranges (horizon > 0, rtol in (0, 1), arrival_threshold in (0, 1e-3), epsilons in (0, 1], T in
// [kMinPrescribedTime, kMaxPrescribedTime], tau >= 0, h in (0, T], ...), sizes (signal
// amplitudes, controller.gain, initial_offset, the initial control), sample counts (<=
// kMaxSampleCount), the output grid (output_grid.hpp) and the rules between fields (tau = N h for
// a sampled scheme, log_to_T for continuous delay-free runs only, ...). Throws SpecError for the
// first rule violated, in the order of the fields above.
void validate_settings(const ClosedLoopSpec& spec, const PlantShape& plant);

// validate_settings() for the plant of spec.design (T, A, B), after checking that the design
// has sizes (A n x n with n >= 1, B n x m).
void validate(const ClosedLoopSpec& spec);

}  // namespace ptsim::simulation
