// Every rule of simulation::validate_settings (engine/simulation/closed_loop_spec.hpp), violated
// from a scenario file, is reported by the loader as "<file>:<line>:<column>: <key.path>: ..."
// at the key the rule names: the rule is stated once (in the spec), the position comes from the
// loader's record of where each value lies. Each case's text marks the expected position with
// '@' (removed before loading), so that the table states positions without counting columns.

#include <gtest/gtest.h>

#include <ostream>
#include <string>
#include <vector>

#include "scenario/scenario_loader.hpp"
#include "simulation/closed_loop_spec.hpp"

namespace ptsim::scenario {
namespace {

const char* const kPlant =
    "plant:\n"
    "  A: [[0, 1], [-1, 0]]\n"
    "  B: [[0], [1]]\n"
    "initial_states: [[0.2, 0]]\n";

struct RuleCase {
  const char* text;      // appended to kPlant; '@' marks the expected position
  const char* key_path;  // the path validate_settings names
  const char* message;   // a part of its message
};

// gtest prints a failing case's parameter with this (otherwise "24-byte object <...>").
void PrintTo(const RuleCase& c, std::ostream* os) { *os << c.key_path << ": " << c.message; }

// clang-format off
const std::vector<RuleCase> kRuleCases = {
  {"T: @2.0e6\n", "T", "expected a prescribed time in [1e-06, 1e+06] (the supported range of T), got 2e+06"},
  {"horizon: @0\n", "horizon", "expected a value > 0, got 0"},
  {"controller: {kind: tv, tv_freeze_fraction: @1.0}\n", "controller.tv_freeze_fraction", "expected a value in (0, 1), got 1"},
  {"controller: {kind: linear, gain: @[[1, 2, 3]]}\n", "controller.gain", "expected 1x2 (m x n, m = 1 from plant.B, n = 2 from plant.A), got 1x3"},
  {"disturbance: {kind: constant, amplitude: @[1, 2]}\n", "disturbance.amplitude", "expected 1 entry (m = 1, matched: q2 = B gamma), got 2"},
  {"disturbance: {kind: constant, matched: false, amplitude: @[1]}\n", "disturbance.amplitude", "expected 2 entries (n = 2, unmatched: q2 in R^n), got 1"},
  {"disturbance: {kind: random, amplitude: @-0.1}\n", "disturbance.amplitude", "expected amplitudes >= 0"},
  {"disturbance: {kind: random, amplitude: 0.1, period: @-1}\n", "disturbance.period", "expected a value > 0, got -1"},
  {"disturbance: {kind: random, amplitude: 0.1, period: @1.0e-8}\n", "disturbance.period", "expected horizon/period <= 1e7 held values, got 2e+08 (horizon 2, period 1e-08)"},
  {"noise: {kind: sinusoid, amplitude: @[1, 2, 3], frequency: 1}\n", "noise.amplitude", "expected 2 entries (n = 2, the size of plant.A), got 3"},
  {"noise: {kind: constant, amplitude: 0.1, initial_offset: @[1]}\n", "noise.initial_offset", "expected 2 entries (n = 2, the size of plant.A), got 1"},
  {"integrator: {rtol: @1.5}\n", "integrator.rtol", "expected a value in (0, 1), got 1.5"},
  {"integrator: {atol: @0}\n", "integrator.atol", "expected a value > 0, got 0"},
  // The rule the loader used to state as (0, 1) while the simulator required < 1e-3.
  {"integrator: {arrival_threshold: @0.5}\n", "integrator.arrival_threshold", "expected a value in (0, 0.001), got 0.5"},
  {"output: {sample_period: @-0.1}\n", "output.sample_period", "expected a value > 0, got -0.1"},
  {"output: {sample_period: @1.0e-8}\n", "output.sample_period", "expected horizon/sample_period <= 1e7 samples, got 2e+08"},
  {"output: {sampling: log_to_T, log_start: @1.5}\n", "output.log_start", "expected a fraction of T in (0, 1), got 1.5"},
  {"output: {sampling: log_to_T, log_floor: @1.0e-16}\n", "output.log_floor", "expected a fraction of T in [1e-14, 1 - log_start) = [1e-14, 0.1), got 1e-16"},
  {"output: {sampling: log_to_T, samples_per_decade: @2000}\n", "output.samples_per_decade", "expected an integer in [1, 1000], got 2000"},
  {"output: {epsilons: @[]}\n", "output.epsilons", "expected a non-empty list of numbers in (0, 1]"},
  {"output: {epsilons: [0.1, @0]}\n", "output.epsilons[1]", "expected a value in (0, 1], got 0"},
  {"output: {final_window: @2.5}\n", "output.final_window", "expected a value in (0, horizon] = (0, 2], got 2.5"},
  {"output: {sampling: @log_to_T}\ndelay: {tau: 0.1}\n", "output.sampling", "log_to_T is available for continuous delay-free runs only"},
  // A default that breaks a rule: at its parent block, as a missing key.
  {"output: @{final_window: 0.1}\nhorizon: 2.0e4\n", "output.sample_period", "got 2e+07 (horizon 20000, sample_period 0.001) (the default value: output.sample_period is not in the file)"},
  {"delay: {tau: @-0.5}\n", "delay.tau", "expected a delay tau >= 0, got -0.5"},
  {"delay: {tau: 0, initial_control: {kind: @constant, value: [1]}}\n", "delay.initial_control.kind", "an initial control on (-tau, 0) needs delay.tau > 0, got tau = 0"},
  {"delay: {tau: 0.5, initial_control: {kind: constant, value: @[1, 2]}}\n", "delay.initial_control.value", "expected 1 entry (m = 1, the columns of plant.B), got 2"},
  {"delay: {tau: 0.5, initial_control: {kind: samples, times: [@-0.4], values: [[1]]}}\n", "delay.initial_control.times[0]", "expected the first time to be -tau = -0.5 (phi must cover [-tau, 0)), got -0.4"},
  {"delay: {tau: 0.5, initial_control: {kind: samples, times: [-0.5, @0.1], values: [[1], [2]]}}\n", "delay.initial_control.times[1]", "expected a time in [-tau, 0), got 0.1"},
  {"delay: {tau: 0.5, initial_control: {kind: samples, times: [-0.5, -0.2, @-0.3], values: [[1], [2], [3]]}}\n", "delay.initial_control.times[2]", "expected strictly increasing times, got -0.3 after -0.2"},
  {"delay: {tau: 0.5, initial_control: {kind: samples, times: [-0.5, -0.2], values: @[[1]]}}\n", "delay.initial_control.values", "expected a list of 2 entries (one control value per time), got 1"},
  {"delay: {tau: 0.5, initial_control: {kind: samples, times: [-0.5], values: @[[1, 2]]}}\n", "delay.initial_control.values", "expected control values of 1 entry (m = 1, the columns of plant.B), got 2"},
  {"sampling: {scheme: explicit, period: 0.01, landing_samples: @3}\n", "sampling.landing_samples", "only used by the consistent scheme (scheme is explicit)"},
  {"sampling: {scheme: explicit, period: @1.5}\n", "sampling.period", "expected a sampling period h in (0, T] = (0, 1], got 1.5"},
  {"horizon: 200\nsampling: {scheme: explicit, period: @1.0e-5}\n", "sampling.period", "expected horizon/period <= 1e7 samples, got 2e+07"},
  {"controller: {kind: lin}\nsampling: {scheme: @consistent, period: 0.01}\n", "sampling.scheme", "consistent needs a homogeneous law (controller kind pt, ct or fxt), got kind lin"},
  {"delay: {tau: @0.505}\nsampling: {scheme: explicit, period: 0.01}\n", "delay.tau", "expected an integer multiple of sampling.period h = 0.01 (the sampled predictor holds tau/h whole samples), got tau/h = 50.5"},
  // Sweep axes: each value under the rule of the field it sets.
  {"sweep: {runs_per_cell: 1, grid: {arrival_threshold: [1.0e-12, @0.01]}}\n", "sweep.grid.arrival_threshold[1]", "expected a value in (0, 0.001), got 0.01"},
  {"sweep: {runs_per_cell: 1, grid: {rtol: [@0]}}\n", "sweep.grid.rtol[0]", "expected a value in (0, 1), got 0"},
  {"sweep: {runs_per_cell: 1, grid: {tau: [@-1]}}\n", "sweep.grid.tau[0]", "expected a delay tau >= 0, got -1"},
  {"sweep: {runs_per_cell: 1, grid: {controller: [ct, {kind: linear, gain: @[[1]]}]}}\n", "sweep.grid.controller[1].gain", "expected 1x2"},
  {"sampling: {scheme: explicit, period: 0.5}\nsweep: {runs_per_cell: 1, grid: {T: [1, @0.25]}}\n", "sweep.grid.T[1]", "with this value, sampling.period: expected a sampling period h in (0, T] = (0, 0.25], got 0.5"},
  {"sweep: {runs_per_cell: 1, grid: {sampling_scheme: [explicit], sampling_period: [@2]}}\n", "sweep.grid.sampling_period[0]", "expected a sampling period h in (0, T] = (0, 1], got 2"},
  {"disturbance: {kind: random, amplitude: 0.1}\nsweep: {runs_per_cell: 1, grid: {disturbance_amplitude: [@-0.1]}}\n", "sweep.grid.disturbance_amplitude[0]", "expected amplitudes >= 0"},
};
// clang-format on

// The 1-based line and column of the first '@' of `text`, and the text without it.
struct Marked {
  std::string text;
  int line = 1, column = 1;
};
Marked unmark(const std::string& text) {
  Marked m;
  bool found = false;
  for (char c : text) {
    if (c == '@' && !found) {
      found = true;
      continue;
    }
    m.text += c;
    if (found) continue;
    if (c == '\n') {
      ++m.line;
      m.column = 1;
    } else {
      ++m.column;
    }
  }
  EXPECT_TRUE(found) << "no '@' in " << text;
  return m;
}

class SpecRule : public ::testing::TestWithParam<RuleCase> {};

TEST_P(SpecRule, IsReportedAtTheKeyItNames) {
  const RuleCase& c = GetParam();
  const Marked m = unmark(std::string(kPlant) + c.text);
  const int plant_lines = 4;  // kPlant
  try {
    load_scenario_text(m.text, "rules.yaml");
    FAIL() << "accepted:\n" << m.text;
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "rules.yaml");
    EXPECT_EQ(e.line(), m.line) << e.what();
    EXPECT_EQ(e.column(), m.column) << e.what();
    EXPECT_GT(e.line(), plant_lines) << "reported inside the plant block: " << e.what();
    EXPECT_EQ(e.key_path(), c.key_path) << e.what();
    EXPECT_NE(e.message().find(c.message), std::string::npos)
        << "message: " << e.message() << "\nexpected to contain: " << c.message;
  }
}

INSTANTIATE_TEST_SUITE_P(EveryRule, SpecRule, ::testing::ValuesIn(kRuleCases),
                         [](const ::testing::TestParamInfo<RuleCase>& info) {
                           std::string name = std::to_string(info.index) + "_" + info.param.key_path;
                           for (char& ch : name)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return name;
                         });

// The same rules on a spec built in code: SpecError with the same key path, no file position.
TEST(SpecRule, CodeBuiltSpecGetsTheKeyPath) {
  simulation::ClosedLoopSpec spec;
  spec.integrator.arrival_threshold = 0.5;
  try {
    simulation::validate_settings(spec, simulation::PlantShape{1.0, 2, 1});
    FAIL() << "accepted arrival_threshold 0.5";
  } catch (const simulation::SpecError& e) {
    EXPECT_EQ(e.path(), "integrator.arrival_threshold");
    EXPECT_EQ(std::string(e.what()),
              "integrator.arrival_threshold: expected a value in (0, 0.001), got 0.5");
  }
}

}  // namespace
}  // namespace ptsim::scenario
