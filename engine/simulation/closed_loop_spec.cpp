#include "simulation/closed_loop_spec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "simulation/output_grid.hpp"

namespace ptsim::simulation {
namespace {

// A quantity derived from the fields (a ratio, a bound), to 6 digits: the fields themselves are
// shown exactly (number_text).
std::string derived_text(double x) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", x);
  return buffer;
}

std::string shape_text(Eigen::Index rows, Eigen::Index cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}
std::string entries_text(Eigen::Index k) {
  return std::to_string(k) + (k == 1 ? " entry" : " entries");
}

[[noreturn]] void fail(const std::string& path, const std::string& message) {
  throw SpecError(path, message);
}

void require_positive(double x, const std::string& path) {
  if (!(std::isfinite(x) && x > 0)) fail(path, "expected a value > 0, got " + number_text(x));
}

void require_finite(const Eigen::Ref<const Matrix>& M, const std::string& path) {
  if (!M.allFinite()) fail(path, "expected finite numbers, got a non-finite entry");
}

// A vector of `dim` entries (`note` says where dim comes from).
void require_size(const Vector& v, Eigen::Index dim, const std::string& note, const std::string& path) {
  if (v.size() != dim)
    fail(path, "expected " + entries_text(dim) + " (" + note + "), got " + std::to_string(v.size()));
  require_finite(v, path);
}

// horizon / period held values at most kMaxSampleCount.
void require_sample_count(double horizon, double period, const std::string& what,
                          const std::string& period_key, const std::string& path) {
  if (horizon / period > kMaxSampleCount)
    fail(path, "expected horizon/" + period_key + " <= 1e7 " + what + ", got " +
                   derived_text(horizon / period) + " (horizon " + number_text(horizon) + ", " +
                   period_key + " " + number_text(period) + ")");
}

// A disturbance or noise signal of dimension dim under key `key` (note: where dim comes from).
void validate_signal(const plant::SignalSpec& s, Eigen::Index dim, const std::string& note,
                     double horizon, const std::string& key) {
  using K = plant::SignalKind;
  if (s.kind == K::zero && s.amplitude.size() == 0) return;
  require_size(s.amplitude, dim, note, key + ".amplitude");
  // uniform(-a, a) needs a >= 0, and a standard deviation is >= 0.
  if (s.kind == K::random && (s.amplitude.array() < 0).any())
    fail(key + ".amplitude", "expected amplitudes >= 0 (random: the half-width of the uniform "
                             "distribution or the standard deviation), got a negative value");
  if (!std::isfinite(s.frequency)) fail(key + ".frequency", "expected a finite number");
  if (!std::isfinite(s.phase)) fail(key + ".phase", "expected a finite number");
  require_positive(s.period, key + ".period");
  if (s.kind == K::random) require_sample_count(horizon, s.period, "held values", "period", key + ".period");
}

void validate_controller(const control::ControllerOptions& c, const PlantShape& p) {
  using K = control::ControllerKind;
  if (c.kind == K::tv && !(c.tv_freeze_fraction > 0 && c.tv_freeze_fraction < 1))
    fail("controller.tv_freeze_fraction",
         "expected a value in (0, 1), got " + number_text(c.tv_freeze_fraction));
  if (c.kind != K::linear) return;
  const Matrix& K_lin = c.linear_gain;
  if (K_lin.rows() != p.m || K_lin.cols() != p.n)
    fail("controller.gain", "expected " + shape_text(p.m, p.n) + " (m x n, m = " + std::to_string(p.m) +
                                " from plant.B, n = " + std::to_string(p.n) + " from plant.A), got " +
                                shape_text(K_lin.rows(), K_lin.cols()));
  require_finite(K_lin, "controller.gain");
}

void validate_integrator(const IntegratorSettings& s) {
  if (!(s.rtol > 0 && s.rtol < 1))
    fail("integrator.rtol", "expected a value in (0, 1), got " + number_text(s.rtol));
  require_positive(s.atol, "integrator.atol");
  if (s.max_steps < 0)
    fail("integrator.max_steps",
         "expected an integer >= 1 (0: the default), got " + std::to_string(s.max_steps));
  if (!(s.arrival_threshold > 0 && s.arrival_threshold < kMaxArrivalThreshold))
    fail("integrator.arrival_threshold", "expected a value in (0, " + number_text(kMaxArrivalThreshold) +
                                             "), got " + number_text(s.arrival_threshold));
  if (s.max_origin_events < 1)
    fail("integrator.max_origin_events",
         "expected an integer >= 1, got " + std::to_string(s.max_origin_events));
}

void validate_output(const ClosedLoopSpec& spec, double T) {
  const OutputSettings& o = spec.output;
  validate_output_grid(o, T, spec.horizon);
  require_sample_count(spec.horizon, o.sample_period, "samples", "sample_period", "output.sample_period");
  if (o.epsilons.empty()) fail("output.epsilons", "expected a non-empty list of numbers in (0, 1]");
  for (std::size_t i = 0; i < o.epsilons.size(); ++i)
    if (!(o.epsilons[i] > 0 && o.epsilons[i] <= 1))
      fail("output.epsilons[" + std::to_string(i) + "]",
           "expected a value in (0, 1], got " + number_text(o.epsilons[i]));
  if (!(o.final_window > 0 && o.final_window <= spec.horizon))
    fail("output.final_window", "expected a value in (0, horizon] = (0, " + number_text(spec.horizon) +
                                    "], got " + number_text(o.final_window));
  if (o.sampling != OutputSampling::uniform &&
      (spec.delay.tau != 0 || spec.sampling.scheme != SamplingScheme::continuous))
    fail("output.sampling", "log_to_T is available for continuous delay-free runs only; expected "
                            "uniform with delay.tau > 0 or a sampled scheme");
}

void validate_initial_control(const DelaySettings& d, Eigen::Index m) {
  using K = InitialControlKind;
  const std::string key = "delay.initial_control";
  if (d.initial_control != K::zero && d.tau == 0)
    fail(key + ".kind", "an initial control on (-tau, 0) needs delay.tau > 0, got tau = 0");
  const std::string m_note = "m = " + std::to_string(m) + ", the columns of plant.B";
  if (d.initial_control == K::constant) require_size(d.phi_value, m, m_note, key + ".value");
  if (d.initial_control != K::samples) return;
  const std::vector<double>& t = d.phi_times;
  if (t.empty()) fail(key + ".times", "expected a non-empty list of times in [-tau, 0)");
  for (std::size_t j = 0; j < t.size(); ++j) {
    const std::string path = key + ".times[" + std::to_string(j) + "]";
    if (j == 0 && t[j] != -d.tau)
      fail(path, "expected the first time to be -tau = " + number_text(-d.tau) +
                     " (phi must cover [-tau, 0)), got " + number_text(t[j]));
    if (!(t[j] < 0)) fail(path, "expected a time in [-tau, 0), got " + number_text(t[j]));
    if (j > 0 && !(t[j] > t[j - 1]))
      fail(path, "expected strictly increasing times, got " + number_text(t[j]) + " after " +
                     number_text(t[j - 1]));
  }
  const auto k = static_cast<Eigen::Index>(t.size());
  if (d.phi_values.cols() != k)
    fail(key + ".values", "expected a list of " + entries_text(k) + " (one control value per time), got " +
                              std::to_string(d.phi_values.cols()));
  if (d.phi_values.rows() != m)
    fail(key + ".values", "expected control values of " + entries_text(m) + " (" + m_note + "), got " +
                              std::to_string(d.phi_values.rows()));
  require_finite(d.phi_values, key + ".values");
}

void validate_delay_and_sampling(const ClosedLoopSpec& spec, const PlantShape& p) {
  const DelaySettings& d = spec.delay;
  if (!(std::isfinite(d.tau) && d.tau >= 0))
    fail("delay.tau", "expected a delay tau >= 0, got " + number_text(d.tau));
  validate_initial_control(d, p.m);
  const SamplingSettings& h = spec.sampling;
  if (h.landing_samples != 0 && h.scheme != SamplingScheme::consistent)
    fail("sampling.landing_samples", std::string("only used by the consistent scheme (scheme is ") +
                                         to_string(h.scheme) + ")");
  if (h.landing_samples < 0 || h.landing_samples > control::kMaxLandingSamples)
    fail("sampling.landing_samples", "expected an integer in [1, " +
                                         std::to_string(control::kMaxLandingSamples) + "], got " +
                                         std::to_string(h.landing_samples));
  if (h.scheme == SamplingScheme::continuous) return;
  if (!(std::isfinite(h.period) && h.period > 0 && h.period <= p.T))
    fail("sampling.period", "expected a sampling period h in (0, T] = (0, " + number_text(p.T) +
                                "], got " + number_text(h.period));
  require_sample_count(spec.horizon, h.period, "samples", "period", "sampling.period");
  using K = control::ControllerKind;
  const K kind = spec.controller.kind;
  if (h.scheme == SamplingScheme::consistent && kind != K::pt && kind != K::ct && kind != K::fxt)
    fail("sampling.scheme", "consistent needs a homogeneous law (controller kind pt, ct or fxt), got kind " +
                                control::to_string(kind));
  // The sampled predictor sums whole held samples (sampled_simulator.hpp): tau = N h.
  const double N = d.tau / h.period;
  if (std::abs(N - std::round(N)) > 1e-9 * std::max(1.0, N))
    fail("delay.tau", "expected an integer multiple of sampling.period h = " + number_text(h.period) +
                          " (the sampled predictor holds tau/h whole samples), got tau/h = " +
                          derived_text(N));
}

}  // namespace

std::string number_text(double x) {
  char buffer[32];
  for (int precision = 6; precision <= 17; ++precision) {
    std::snprintf(buffer, sizeof buffer, "%.*g", precision, x);
    if (std::strtod(buffer, nullptr) == x) break;
  }
  return buffer;
}

SpecError::SpecError(std::string path, std::string message)
    : math::InputError(path + ": " + message), path_(std::move(path)), message_(std::move(message)) {}

void validate_settings(const ClosedLoopSpec& spec, const PlantShape& p) {
  if (!(p.T >= kMinPrescribedTime && p.T <= kMaxPrescribedTime))
    fail("T", "expected a prescribed time in [" + number_text(kMinPrescribedTime) + ", " +
                  number_text(kMaxPrescribedTime) + "] (the supported range of T), got " +
                  number_text(p.T));
  require_positive(spec.horizon, "horizon");
  validate_controller(spec.controller, p);
  const bool matched = spec.disturbance.matched;
  validate_signal(spec.disturbance.signal, matched ? p.m : p.n,
                  matched ? "m = " + std::to_string(p.m) + ", matched: q2 = B gamma"
                          : "n = " + std::to_string(p.n) + ", unmatched: q2 in R^n",
                  spec.horizon, "disturbance");
  const std::string n_note = "n = " + std::to_string(p.n) + ", the size of plant.A";
  validate_signal(spec.noise.signal, p.n, n_note, spec.horizon, "noise");
  if (spec.noise.initial_offset.size() != 0)
    require_size(spec.noise.initial_offset, p.n, n_note, "noise.initial_offset");
  validate_integrator(spec.integrator);
  validate_output(spec, p.T);
  validate_delay_and_sampling(spec, p);
}

void validate(const ClosedLoopSpec& spec) {
  const Matrix& A = spec.design.A;
  const Matrix& B = spec.design.B;
  if (A.rows() == 0 || A.rows() != A.cols() || B.rows() != A.rows())
    fail("design", "expected A n x n (n >= 1) and B n x m, got A " + shape_text(A.rows(), A.cols()) +
                       " and B " + shape_text(B.rows(), B.cols()));
  validate_settings(spec, PlantShape{spec.design.T, A.rows(), B.cols()});
}

long default_step_limit(const ClosedLoopSpec& spec) {
  double held_values = 0;
  for (const plant::SignalSpec* q : {&spec.noise.signal, &spec.disturbance.signal})
    if (q->kind == plant::SignalKind::random && q->period > 0)
      held_values += std::ceil(spec.horizon / q->period);
  // At most 2 kMaxSampleCount for a valid spec (validate_settings); the simulators call this
  // before validating, so a spec with a zero or non-finite period or horizon is bounded here
  // (and refused there), which keeps the product far inside a long.
  if (!(held_values <= 2 * kMaxSampleCount)) held_values = 2 * kMaxSampleCount;
  const double budget = 2000.0 + 20.0 * held_values;
  return std::max(kDefaultStepLimit, static_cast<long>(kStepLimitPerBudget * budget));
}

ClosedLoopSpec with_step_limit(ClosedLoopSpec spec) {
  if (spec.integrator.max_steps == 0) spec.integrator.max_steps = default_step_limit(spec);
  return spec;
}

}  // namespace ptsim::simulation
