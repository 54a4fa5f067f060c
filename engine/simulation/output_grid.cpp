#include "simulation/output_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>

#include "math/linalg.hpp"

namespace ptsim::simulation {
namespace {

// The slack of floor(horizon/h + kIndexSlack): a horizon that is a multiple of h up to rounding
// (2.0 / 0.001 = 1999.9999999999998) still gets its last sample; the value is the one the
// simulators have always used, so `uniform` reproduces their grid.
constexpr double kIndexSlack = 1e-6;
// The slack of J = floor(N log10((1 - f)/phi) + kDecadeSlack): log10(0.1/1e-12) = 10.999999999999998
// in double precision must still count 11 decades.
constexpr double kDecadeSlack = 1e-9;

// A bound derived from the settings, to 6 digits (1 - 0.9 is shown as 0.1).
std::string bound_text(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

[[noreturn]] void reject(const std::string& field, const std::string& expected, double got) {
  throw SpecError(field, "expected " + expected + ", got " + number_text(got));
}

long last_uniform_index(double h, double horizon) {
  return static_cast<long>(std::floor(horizon / h + kIndexSlack));
}

// J: the index of the last geometric sample, (1 - f) T 10^{-J/N} >= phi T.
long last_geometric_index(const OutputSettings& o) {
  return static_cast<long>(
      std::floor(o.samples_per_decade * std::log10((1.0 - o.log_start) / o.log_floor) + kDecadeSlack));
}

}  // namespace

void validate_output_grid(const OutputSettings& o, double T, double horizon) {
  if (!(o.sample_period > 0)) reject("output.sample_period", "a value > 0", o.sample_period);
  if (!(T > 0)) reject("T", "a value > 0", T);
  if (!(horizon > 0)) reject("horizon", "a value > 0", horizon);
  if (o.sampling != OutputSampling::log_to_T) return;
  if (!(o.log_start > 0 && o.log_start < 1))
    reject("output.log_start", "a fraction of T in (0, 1)", o.log_start);
  if (!(o.log_floor >= kMinLogFloor && o.log_floor < 1 - o.log_start))
    reject("output.log_floor",
           "a fraction of T in [1e-14, 1 - log_start) = [1e-14, " + bound_text(1 - o.log_start) + ")",
           o.log_floor);
  if (!(o.samples_per_decade >= 1 && o.samples_per_decade <= kMaxSamplesPerDecade))
    reject("output.samples_per_decade", "an integer in [1, " + std::to_string(kMaxSamplesPerDecade) + "]",
           o.samples_per_decade);
}

std::vector<double> output_sample_times(const OutputSettings& o, double T, double horizon) {
  validate_output_grid(o, T, horizon);
  const double h = o.sample_period;
  const long k_last = last_uniform_index(h, horizon);
  const bool log = o.sampling == OutputSampling::log_to_T;
  const long j_last = log ? last_geometric_index(o) : -1;

  std::vector<double> t;
  t.reserve(static_cast<std::size_t>(k_last + 1) + static_cast<std::size_t>(j_last + 1) + 2);
  // Appends s if it lies in (last, horizon]: the parts below are each increasing, and rounding
  // at their junctions (T - (1 - f) T next to the last k h below f T) must not repeat an instant.
  auto add = [&](double s) {
    if (s <= horizon && (t.empty() || s > t.back())) t.push_back(s);
  };
  if (!log) {
    for (long k = 0; k <= k_last; ++k) add(std::min(static_cast<double>(k) * h, horizon));
  } else {
    const double start = o.log_start * T;
    for (long k = 0; k <= k_last && static_cast<double>(k) * h < start; ++k)
      add(static_cast<double>(k) * h);
    const double span = (1.0 - o.log_start) * T;
    for (long j = 0; j <= j_last; ++j)
      add(T - span * std::pow(10.0, -static_cast<double>(j) / o.samples_per_decade));
    add(T);
    for (long k = std::max(0L, static_cast<long>(std::floor(T / h))); k <= k_last; ++k)
      if (static_cast<double>(k) * h > T) add(std::min(static_cast<double>(k) * h, horizon));
  }
  add(horizon);
  return t;
}

}  // namespace ptsim::simulation
