// The output sample times (simulation/output_grid.hpp): the uniform grid against the index rule
// k h, the log_to_T grid against its closed-form description (its count, its parts, the ratio of
// consecutive T - t), the rules of validate_output_grid, and the scenario loader's reading of
// output.sampling with positioned errors.

#include "simulation/output_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "math/linalg.hpp"
#include "scenario/scenario_loader.hpp"

namespace ptsim::simulation {
namespace {

OutputSettings log_to_T() {
  OutputSettings o;
  o.sampling = OutputSampling::log_to_T;
  return o;
}

void expect_strictly_increasing_from_0_to(const std::vector<double>& t, double horizon) {
  ASSERT_FALSE(t.empty());
  EXPECT_EQ(t.front(), 0.0);
  EXPECT_EQ(t.back(), horizon);
  for (std::size_t k = 1; k < t.size(); ++k) ASSERT_LT(t[k - 1], t[k]) << "at k = " << k;
}

// The message of the math::InputError of output_sample_times (empty if none is thrown).
std::string error_of(const OutputSettings& o, double T, double horizon) {
  try {
    output_sample_times(o, T, horizon);
  } catch (const math::InputError& e) {
    return e.what();
  }
  return "";
}

// ---- uniform ---------------------------------------------------------------------------------

// Ground truth: the index rule t_k = min(k h, horizon), k = 0..floor(horizon/h + 1e-6), that the
// simulators used before the grid was a function; equality is exact (same arithmetic).
TEST(OutputGrid, UniformIsTheIndexRule) {
  OutputSettings o;  // uniform, h = 0.001
  const std::vector<double> t = output_sample_times(o, 1.0, 2.0);
  ASSERT_EQ(t.size(), 2001u);
  for (std::size_t k = 0; k < t.size(); ++k)
    EXPECT_EQ(t[k], std::min(static_cast<double>(k) * 0.001, 2.0)) << "k = " << k;
  expect_strictly_increasing_from_0_to(t, 2.0);
}

TEST(OutputGrid, UniformEndsAtAHorizonOffTheGrid) {
  OutputSettings o;
  const std::vector<double> t = output_sample_times(o, 1.0, 2.0005);
  ASSERT_EQ(t.size(), 2002u);  // 0, 0.001, ..., 2.0 and the horizon
  EXPECT_EQ(t[2000], 2000 * 0.001);
  expect_strictly_increasing_from_0_to(t, 2.0005);
}

TEST(OutputGrid, UniformIgnoresTheLogParameters) {
  OutputSettings o;
  o.log_floor = 0;  // invalid for log_to_T, unused by uniform
  EXPECT_EQ(output_sample_times(o, 1.0, 2.0).size(), 2001u);
}

// ---- log_to_T ----------------------------------------------------------------------------------

// The header's count with the defaults (f = 0.9, phi = 1e-12, N = 20), T = 1, horizon = 2,
// h = 0.001: 900 uniform samples k h < 0.9, J + 1 = 20 * 11 + 1 = 221 geometric ones, T, and the
// 1000 uniform samples in (1, 2].
TEST(OutputGrid, LogToTHasTheDocumentedParts) {
  const OutputSettings o = log_to_T();
  const std::vector<double> t = output_sample_times(o, 1.0, 2.0);
  expect_strictly_increasing_from_0_to(t, 2.0);
  ASSERT_EQ(t.size(), 900u + 221u + 1u + 1000u);
  for (std::size_t k = 0; k < 900; ++k) EXPECT_EQ(t[k], static_cast<double>(k) * 0.001);
  EXPECT_EQ(t[900 + 220 + 1], 1.0);  // T itself
  for (std::size_t k = 1; k <= 1000; ++k)
    EXPECT_EQ(t[900 + 221 + k], static_cast<double>(1000 + k) * 0.001);
}

// The geometric part: T - t falls by 10^{-1/N} per sample, from (1 - f) T to the floor. T - t is
// computed from the stored t, whose rounding (<= ulp(T)/2 = 1.1e-16 T) is a relative error of at
// most 1.1e-4 at the floor 1e-12 T, so the ratio of two consecutive values is exact to 2.2e-4:
// tolerance 3e-4. Checked with T = 3 and h = 0.01 so that T enters the description.
TEST(OutputGrid, LogToTIsGeometricInTheRemainingTime) {
  OutputSettings o = log_to_T();
  o.sample_period = 0.01;
  o.samples_per_decade = 7;
  const double T = 3.0, f = o.log_start;
  const std::vector<double> t = output_sample_times(o, T, 5.0);
  expect_strictly_increasing_from_0_to(t, 5.0);
  std::vector<double> remaining;  // T - t over the geometric part, decreasing
  for (double s : t)
    if (s >= f * T * (1 - 1e-15) && s < T) remaining.push_back(T - s);
  ASSERT_GE(remaining.size(), 2u);
  const double ratio = std::pow(10.0, -1.0 / 7);
  for (std::size_t j = 1; j < remaining.size(); ++j)
    EXPECT_NEAR(remaining[j] / remaining[j - 1], ratio, 3e-4) << "j = " << j;
  EXPECT_NEAR(remaining.front(), (1 - f) * T, 1e-15 * T);  // starts at (1 - f) T
  // ends at the floor, not below it, within one step: phi T <= T - t < phi T 10^{1/N}
  EXPECT_GE(remaining.back(), o.log_floor * T * (1 - 3e-4));
  EXPECT_LT(remaining.back(), o.log_floor * T / ratio);
  // J + 1 = floor(7 * log10(0.1 / 1e-12)) + 1 = 78 samples
  EXPECT_EQ(remaining.size(), 78u);
}

TEST(OutputGrid, LogToTWithAHorizonBeforeT) {
  const OutputSettings o = log_to_T();
  const std::vector<double> t = output_sample_times(o, 1.0, 0.95);
  expect_strictly_increasing_from_0_to(t, 0.95);
  // 900 uniform samples, the geometric ones with T - t >= 0.05 (0.1 10^{-j/20} >= 0.05: j <= 6),
  // then the horizon.
  EXPECT_EQ(t.size(), 900u + 7u + 1u);
}

// ---- rules -----------------------------------------------------------------------------------

TEST(OutputGrid, RejectsSettingsOutsideTheRulesNamingTheField) {
  struct Case {
    const char* field;
    void (*edit)(OutputSettings&);
    double T, horizon;
  };
  const Case cases[] = {
      {"output.sample_period", [](OutputSettings& o) { o.sample_period = 0; }, 1, 2},
      {"output.log_start", [](OutputSettings& o) { o.log_start = 0; }, 1, 2},
      {"output.log_start", [](OutputSettings& o) { o.log_start = 1; }, 1, 2},
      {"output.log_floor", [](OutputSettings& o) { o.log_floor = 1e-15; }, 1, 2},
      {"output.log_floor", [](OutputSettings& o) { o.log_floor = 0.1; }, 1, 2},  // = 1 - f
      {"output.samples_per_decade", [](OutputSettings& o) { o.samples_per_decade = 0; }, 1, 2},
      {"output.samples_per_decade", [](OutputSettings& o) { o.samples_per_decade = 1001; }, 1, 2},
      {"T", [](OutputSettings&) {}, 0, 2},
      {"horizon", [](OutputSettings&) {}, 1, -1},
  };
  for (const Case& c : cases) {
    OutputSettings o = log_to_T();
    c.edit(o);
    const std::string message = error_of(o, c.T, c.horizon);
    EXPECT_EQ(message.rfind(std::string(c.field) + ": expected", 0), 0u) << c.field << ": " << message;
  }
  // The smallest accepted floor is accepted.
  OutputSettings o = log_to_T();
  o.log_floor = kMinLogFloor;
  EXPECT_EQ(error_of(o, 1, 2), "");
}

// ---- the scenario loader ---------------------------------------------------------------------

const std::string kOscillator =
    "plant:\n"
    "  A: [[0, 1], [-1, 0]]\n"
    "  B: [[0], [1]]\n"
    "initial_states:\n"
    "  - [0.2, 0]\n";

std::string loader_error(const std::string& output_block) {
  try {
    scenario::load_scenario_text(kOscillator + "output:\n" + output_block, "inline.yaml");
  } catch (const scenario::ScenarioError& e) {
    return e.what();
  }
  return "";
}

TEST(OutputGridScenario, ReadsSamplingAndItsParameters) {
  const scenario::Scenario plain = scenario::load_scenario_text(kOscillator, "inline.yaml");
  EXPECT_EQ(plain.output.sampling, OutputSampling::uniform);
  const scenario::Scenario s = scenario::load_scenario_text(
      kOscillator + "output:\n  sampling: log_to_T\n  log_start: 0.8\n  log_floor: 1.0e-10\n"
                    "  samples_per_decade: 5\n",
      "inline.yaml");
  EXPECT_EQ(s.output.sampling, OutputSampling::log_to_T);
  EXPECT_EQ(s.output.log_start, 0.8);
  EXPECT_EQ(s.output.log_floor, 1e-10);
  EXPECT_EQ(s.output.samples_per_decade, 5);
  EXPECT_STREQ(to_string(s.output.sampling), "log_to_T");
}

TEST(OutputGridScenario, PositionedErrors) {
  // line 7 is the first key of the output block (5 lines of kOscillator, then "output:")
  EXPECT_EQ(loader_error("  sampling: dense\n"),
            "inline.yaml:7:13: output.sampling: expected one of uniform, log_to_T, got 'dense'");
  EXPECT_NE(loader_error("  log_floor: 1.0e-10\n").find(
                "inline.yaml:7:14: output.log_floor: only used by sampling log_to_T"),
            std::string::npos);
  EXPECT_NE(loader_error("  sampling: log_to_T\n  log_floor: 1.0e-15\n")
                .find("inline.yaml:8:14: output.log_floor: expected a fraction of T in [1e-14"),
            std::string::npos);
  // log_start leaves no room for the default floor: the floor's rule, at the output block (the
  // position of a default value), naming the default.
  const std::string no_room = loader_error("  sampling: log_to_T\n  log_start: 0.99999999999999\n");
  EXPECT_EQ(no_room.rfind("inline.yaml:7:3: output.log_floor: expected a fraction of T in [1e-14, 1 - "
                          "log_start)", 0), 0u) << no_room;
  EXPECT_NE(no_room.find("(the default value: output.log_floor is not in the file)"),
            std::string::npos) << no_room;
  EXPECT_NE(loader_error("  sampling: log_to_T\n  samples_per_decade: 1001\n")
                .find("output.samples_per_decade: expected an integer in [1, 1000]"),
            std::string::npos);
}

}  // namespace
}  // namespace ptsim::simulation
