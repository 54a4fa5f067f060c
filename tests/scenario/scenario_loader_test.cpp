// The scenario loader on valid input: the shipped scenarios, the defaults of absent keys, every
// key of the schema read into its field, the accepted alternative spellings, and the errors that
// are not about a file's content (missing file) or that need a constructed text.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "scenario/scenario_loader.hpp"

namespace ptsim::scenario {
namespace {

using control::ControllerKind;
using plant::RandomDistribution;
using plant::SignalKind;

std::string scenario_path(const std::string& name) {
  return std::string(PTSIM_SOURCE_DIR) + "/scenarios/" + name + ".yaml";
}

const char* const kOscillator =
    "plant:\n"
    "  A: [[0, 1], [-1, 0]]\n"
    "  B: [[0], [1]]\n"
    "initial_states:\n"
    "  - [0.2, 0]\n";

Matrix oscillator_A() { return (Matrix(2, 2) << 0, 1, -1, 0).finished(); }
Matrix oscillator_B() { return (Matrix(2, 1) << 0, 1).finished(); }

// The message of the ScenarioError thrown for `text` (empty if none is thrown).
std::string error_of(const std::string& text) {
  try {
    load_scenario_text(text, "inline.yaml");
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return "";
}

// ---- shipped scenarios ----------------------------------------------------------------------

TEST(ShippedScenarios, EveryFileLoadsAndIsNamedAfterItsFile) {
  const std::filesystem::path dir = std::string(PTSIM_SOURCE_DIR) + "/scenarios";
  std::size_t count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    ++count;
    SCOPED_TRACE(entry.path().string());
    Scenario s;
    ASSERT_NO_THROW(s = load_scenario_file(entry.path().string()));
    EXPECT_EQ(s.name, entry.path().stem().string());
    EXPECT_EQ(s.source_path, entry.path().string());
    if (s.name.rfind("plant_", 0) == 0) {
      // The plant library: a comment saying what it shows, the engine's own design, a run and a
      // small sweep in one file.
      EXPECT_EQ(s.source_text.rfind("# Plant library: ", 0), 0u)
          << "each plant of the library starts with a comment saying what it shows";
      EXPECT_FALSE(s.gains.has_value()) << "the plant library uses the engine's design";
      EXPECT_TRUE(s.sweep.has_value()) << "each plant of the library has a small sweep";
      EXPECT_GE(s.horizon, s.T + 0.4);
      continue;
    }
    if (s.name.rfind("accuracy_study_", 0) == 0) {
      // The accuracy study: rtol x sampling, with the estimate on and the default atol.
      EXPECT_EQ(s.source_text.rfind("# Settling-time accuracy study", 0), 0u);
      ASSERT_TRUE(s.sweep.has_value());
      EXPECT_EQ(s.sweep->grid.rtol.size(), 8u);
      EXPECT_TRUE(s.sweep->grid.atol.empty()) << "the study keeps the scenario's atol";
      EXPECT_EQ(s.integrator.error_estimate, std::optional<bool>(true));
      continue;
    }
    EXPECT_EQ(s.source_text.rfind("# Reproduces: Polyakov & Krstic", 0), 0u)
        << "each shipped scenario starts with a comment saying what it reproduces";
    // All reproduce the paper's harmonic oscillator with T = 1, on a horizon that shows the
    // settling (T + tau) and at least 0.4 time units after it.
    EXPECT_EQ(s.A, oscillator_A());
    EXPECT_EQ(s.B, oscillator_B());
    EXPECT_EQ(s.T, 1.0);
    EXPECT_GE(s.horizon, s.T + s.delay.tau + 0.4);
    EXPECT_FALSE(s.initial_states.empty());
  }
  EXPECT_GE(count, 9u);
}

TEST(ShippedScenarios, NominalUsesThePapersGains) {
  const Scenario s = load_scenario_file(scenario_path("oscillator_nominal"));
  ASSERT_TRUE(s.gains.has_value());
  EXPECT_EQ(s.gains->K0, (Matrix(1, 2) << 1, 0).finished());
  EXPECT_EQ(s.gains->Gd, (Matrix(2, 2) << 2, 0, 0, 1).finished());
  EXPECT_EQ(s.gains->X, (Matrix(2, 2) << 1, -2, -2, 5.5).finished());
  EXPECT_EQ(s.gains->K, (Matrix(1, 2) << -5.5, -3).finished());
  EXPECT_EQ(s.controller.kind, ControllerKind::ct);
  ASSERT_EQ(s.initial_states.size(), 1u);
  EXPECT_EQ(s.initial_states[0], (Vector(2) << 0.2, 0).finished());
  EXPECT_EQ(s.disturbance.signal.kind, SignalKind::zero);
  EXPECT_EQ(s.noise.signal.kind, SignalKind::zero);
}

TEST(ShippedScenarios, NominalX07UsesThePapersGains) {
  const Scenario s = load_scenario_file(scenario_path("oscillator_nominal_x0_0.7"));
  ASSERT_TRUE(s.gains.has_value());
  EXPECT_EQ(s.gains->K, (Matrix(1, 2) << -5.5, -3).finished());
  EXPECT_EQ(s.initial_states.at(0), (Vector(2) << 0.7, 0).finished());
}

TEST(ShippedScenarios, MatchedDisturbanceIsBSin5t) {
  for (const char* kind : {"ct", "fxt"})
    for (const char* x0 : {"0.2", "0.7"}) {
      const std::string name = std::string("oscillator_matched_") + kind + "_x0_" + x0;
      SCOPED_TRACE(name);
      const Scenario s = load_scenario_file(scenario_path(name));
      EXPECT_EQ(s.controller.kind, std::string(kind) == "ct" ? ControllerKind::ct : ControllerKind::fxt);
      EXPECT_EQ(s.initial_states.at(0), (Vector(2) << std::stod(x0), 0).finished());
      EXPECT_TRUE(s.disturbance.matched);
      EXPECT_EQ(s.disturbance.signal.kind, SignalKind::sinusoid);
      EXPECT_EQ(s.disturbance.signal.amplitude, Vector::Ones(1));
      EXPECT_EQ(s.disturbance.signal.frequency, 5.0);
      EXPECT_EQ(s.disturbance.signal.phase, 0.0);
      EXPECT_EQ(s.noise.signal.kind, SignalKind::zero);
    }
}

TEST(ShippedScenarios, NoiseIsUniformHundredthHeldForAHundredth) {
  for (const char* x0 : {"0.2", "0.7"}) {
    const Scenario s = load_scenario_file(scenario_path(std::string("oscillator_noise_x0_") + x0));
    EXPECT_EQ(s.controller.kind, ControllerKind::ct);
    EXPECT_EQ(s.noise.signal.kind, SignalKind::random);
    EXPECT_EQ(s.noise.signal.amplitude, Vector::Constant(2, 0.01));
    EXPECT_EQ(s.noise.signal.period, 0.01);
    EXPECT_EQ(s.noise.signal.distribution, RandomDistribution::uniform);
    EXPECT_EQ(s.noise.initial_offset.size(), 0);
    EXPECT_EQ(s.disturbance.signal.kind, SignalKind::zero);
  }
}

TEST(ShippedScenarios, ManyInitialStatesSpanTheMagnitudesOfThePaper) {
  const Scenario s = load_scenario_file(scenario_path("oscillator_nominal_many"));
  ASSERT_GE(s.initial_states.size(), 8u);
  double smallest = 1e300, largest = 0;
  for (const auto& x0 : s.initial_states) {
    smallest = std::min(smallest, x0.norm());
    largest = std::max(largest, x0.norm());
  }
  EXPECT_LE(smallest, 1e-3);
  EXPECT_GE(largest, 1e5);
  EXPECT_FALSE(s.output.keep_samples);
}

// The complete example of scenarios/README.md is valid (keeps the documentation honest).
TEST(ShippedScenarios, ReadmeExampleLoads) {
  const std::string readme = std::string(PTSIM_SOURCE_DIR) + "/scenarios/README.md";
  std::ifstream in(readme);
  ASSERT_TRUE(in) << readme;
  std::stringstream text;
  text << in.rdbuf();
  const std::string md = text.str();
  const std::string fence = "```yaml\n";
  const auto begin = md.find(fence);
  ASSERT_NE(begin, std::string::npos);
  const auto end = md.find("```", begin + fence.size());
  ASSERT_NE(end, std::string::npos);
  const Scenario s =
      load_scenario_text(md.substr(begin + fence.size(), end - begin - fence.size()), readme);
  EXPECT_EQ(s.name, "oscillator_example");
  EXPECT_EQ(s.initial_states.size(), 2u);
  EXPECT_EQ(s.noise.initial_offset, (Vector(2) << 0.001, 0).finished());
}

// ---- defaults and every key ----------------------------------------------------------------

// The defaults that are times follow T (scenarios/README.md): at T = 1e-3 and 1e3 the same run as
// at T = 1 rescaled, 2 T + tau with a delay, and the final window at most a given short horizon.
// Expected values are the documented rules (horizon 2 T + tau, sample_period T / 1000,
// final_window min(T / 10, horizon), random period T / 100), compared exactly: each is one
// multiplication of T by a power of ten, as the loader computes it.
TEST(ScenarioLoader, TimeDefaultsFollowThePrescribedTime) {
  const std::string noise = "noise: {kind: random, amplitude: 1.0e-3}\n"
                            "disturbance: {kind: random, amplitude: 1.0e-3}\n";
  const std::vector<std::pair<double, std::string>> times{{1e-3, "0.001"}, {1.0, "1"}, {1e3, "1000"}};
  for (const auto& [T, text] : times) {
    const Scenario s =
        load_scenario_text(std::string(kOscillator) + "T: " + text + "\n" + noise, "inline.yaml");
    EXPECT_EQ(s.horizon, 2 * T) << T;
    EXPECT_EQ(s.output.sample_period, 1e-3 * T) << T;
    EXPECT_EQ(s.output.final_window, 0.1 * T) << T;
    EXPECT_EQ(s.noise.signal.period, 1e-2 * T) << T;
    EXPECT_EQ(s.disturbance.signal.period, 1e-2 * T) << T;
  }
  const Scenario at_one = load_scenario_text(std::string(kOscillator) + noise, "inline.yaml");
  const Scenario d;
  EXPECT_EQ(at_one.horizon, d.horizon);  // T = 1: the struct's numbers, bitwise
  EXPECT_EQ(at_one.output.sample_period, d.output.sample_period);
  EXPECT_EQ(at_one.output.final_window, d.output.final_window);
  EXPECT_EQ(at_one.noise.signal.period, plant::SignalSpec{}.period);
  const Scenario delayed = load_scenario_text(std::string(kOscillator) + "delay: {tau: 0.5}\n", "inline.yaml");
  EXPECT_EQ(delayed.horizon, 2.5);
  const Scenario short_run = load_scenario_text(std::string(kOscillator) + "horizon: 0.05\n", "inline.yaml");
  EXPECT_EQ(short_run.output.final_window, 0.05);
  // Given values are kept as written.
  const Scenario given = load_scenario_text(
      std::string(kOscillator) + "T: 1000\nhorizon: 3\noutput: {sample_period: 0.5, final_window: 1}\n",
      "inline.yaml");
  EXPECT_EQ(given.horizon, 3.0);
  EXPECT_EQ(given.output.sample_period, 0.5);
  EXPECT_EQ(given.output.final_window, 1.0);
}

TEST(ScenarioLoader, AbsentKeysKeepTheStructDefaults) {
  const Scenario s = load_scenario_text(kOscillator, "some/dir/my_case.yaml");
  const Scenario d;  // the defaults
  EXPECT_EQ(s.name, "my_case");
  EXPECT_EQ(s.source_path, "some/dir/my_case.yaml");
  EXPECT_EQ(s.source_text, kOscillator);
  EXPECT_EQ(s.T, d.T);
  EXPECT_FALSE(s.gains.has_value());
  EXPECT_EQ(s.controller.kind, d.controller.kind);
  EXPECT_EQ(s.controller.linear_gain.size(), 0);
  EXPECT_EQ(s.controller.tv_freeze_fraction, d.controller.tv_freeze_fraction);
  EXPECT_EQ(s.disturbance.matched, d.disturbance.matched);
  EXPECT_EQ(s.disturbance.signal.kind, SignalKind::zero);
  EXPECT_EQ(s.noise.signal.kind, SignalKind::zero);
  EXPECT_EQ(s.noise.initial_offset.size(), 0);
  EXPECT_EQ(s.integrator.method, d.integrator.method);
  EXPECT_EQ(s.integrator.rtol, d.integrator.rtol);
  EXPECT_EQ(s.integrator.atol, d.integrator.atol);
  EXPECT_EQ(s.integrator.max_steps, d.integrator.max_steps);
  EXPECT_EQ(s.integrator.arrival_threshold, d.integrator.arrival_threshold);
  EXPECT_EQ(s.integrator.max_origin_events, d.integrator.max_origin_events);
  EXPECT_EQ(s.horizon, d.horizon);
  EXPECT_EQ(s.output.sample_period, d.output.sample_period);
  EXPECT_EQ(s.output.epsilons, d.output.epsilons);
  EXPECT_EQ(s.output.final_window, d.output.final_window);
  EXPECT_EQ(s.output.keep_samples, d.output.keep_samples);
  EXPECT_EQ(s.seed, d.seed);
  // The documented default values themselves (scenarios/README.md).
  EXPECT_EQ(d.T, 1.0);
  EXPECT_EQ(d.controller.kind, ControllerKind::ct);
  EXPECT_EQ(d.integrator.rtol, 1e-12);
  EXPECT_EQ(d.integrator.atol, 1e-13);
  EXPECT_EQ(d.integrator.max_steps, 0);  // the default step limit (default_step_limit)
  EXPECT_EQ(d.output.epsilons, (std::vector<double>{1e-3, 1e-6, 1e-9}));
}

TEST(ScenarioLoader, EveryKeyIsRead) {
  const std::string text =
      "name: full-case.1\n"
      "plant:\n"
      "  A: [[0, 1, 0], [0, 0, 1], [-1, -2, -3]]\n"
      "  B: [[0, 0], [1, 0], [0, 1]]\n"
      "T: 0.5\n"
      "controller:\n"
      "  kind: tv\n"
      "  tv_freeze_fraction: 1.0e-4\n"
      "initial_states:\n"
      "  - [1, 2, 3]\n"
      "  - [[-1], [0], [0.5]]\n"  // a column is also a vector
      "disturbance:\n"
      "  kind: random\n"
      "  matched: false\n"
      "  amplitude: [0.1, 0.2, 0.3]\n"
      "  period: 0.02\n"
      "  distribution: gaussian\n"
      "noise:\n"
      "  kind: sinusoid\n"
      "  amplitude: 0.01\n"  // a number is broadcast to every component
      "  frequency: 50\n"
      "  phase: -1.5\n"
      "  initial_offset: [0.001, 0, -0.001]\n"
      "integrator:\n"
      "  method: bdf\n"
      "  rtol: 1.0e-8\n"
      "  atol: 1.0e-10\n"
      "  max_steps: 5000\n"
      "  arrival_threshold: 1.0e-10\n"
      "  max_origin_events: 7\n"
      "horizon: 3\n"
      "output:\n"
      "  sample_period: 0.01\n"
      "  epsilons: [0.5, 1]\n"
      "  final_window: 3\n"
      "  keep_samples: false\n"
      "seed: 18446744073709551615\n";
  const Scenario s = load_scenario_text(text, "x.yaml");
  EXPECT_EQ(s.name, "full-case.1");
  EXPECT_EQ(s.A.rows(), 3);
  EXPECT_EQ(s.B, (Matrix(3, 2) << 0, 0, 1, 0, 0, 1).finished());
  EXPECT_EQ(s.T, 0.5);
  EXPECT_EQ(s.controller.kind, ControllerKind::tv);
  EXPECT_EQ(s.controller.tv_freeze_fraction, 1e-4);
  ASSERT_EQ(s.initial_states.size(), 2u);
  EXPECT_EQ(s.initial_states[0], (Vector(3) << 1, 2, 3).finished());
  EXPECT_EQ(s.initial_states[1], (Vector(3) << -1, 0, 0.5).finished());
  EXPECT_FALSE(s.disturbance.matched);
  EXPECT_EQ(s.disturbance.signal.kind, SignalKind::random);
  EXPECT_EQ(s.disturbance.signal.amplitude, (Vector(3) << 0.1, 0.2, 0.3).finished());
  EXPECT_EQ(s.disturbance.signal.period, 0.02);
  EXPECT_EQ(s.disturbance.signal.distribution, RandomDistribution::gaussian);
  EXPECT_EQ(s.noise.signal.kind, SignalKind::sinusoid);
  EXPECT_EQ(s.noise.signal.amplitude, Vector::Constant(3, 0.01));
  EXPECT_EQ(s.noise.signal.frequency, 50.0);
  EXPECT_EQ(s.noise.signal.phase, -1.5);
  EXPECT_EQ(s.noise.initial_offset, (Vector(3) << 0.001, 0, -0.001).finished());
  EXPECT_EQ(s.integrator.method, simulation::IntegrationMethod::bdf);
  EXPECT_EQ(s.integrator.rtol, 1e-8);
  EXPECT_EQ(s.integrator.atol, 1e-10);
  EXPECT_EQ(s.integrator.max_steps, 5000);
  EXPECT_EQ(s.integrator.arrival_threshold, 1e-10);
  EXPECT_EQ(s.integrator.max_origin_events, 7);
  EXPECT_EQ(s.horizon, 3.0);
  EXPECT_EQ(s.output.sample_period, 0.01);
  EXPECT_EQ(s.output.epsilons, (std::vector<double>{0.5, 1.0}));
  EXPECT_EQ(s.output.final_window, 3.0);
  EXPECT_FALSE(s.output.keep_samples);
  EXPECT_EQ(s.seed, 18446744073709551615ull);
}

TEST(ScenarioLoader, LinearControllerTakesItsGain) {
  const Scenario s = load_scenario_text(
      std::string(kOscillator) + "controller:\n  kind: linear\n  gain: [[-1, -2]]\n", "x.yaml");
  EXPECT_EQ(s.controller.kind, ControllerKind::linear);
  EXPECT_EQ(s.controller.linear_gain, (Matrix(1, 2) << -1, -2).finished());
}

TEST(ScenarioLoader, LandingSamplesAreRead) {
  const Scenario s = load_scenario_text(
      std::string(kOscillator) +
          "sampling:\n  scheme: consistent\n  period: 0.01\n  landing_samples: 8\n", "x.yaml");
  EXPECT_EQ(s.sampling.landing_samples, 8);
  EXPECT_EQ(load_scenario_text(std::string(kOscillator) +
                                   "sampling: {scheme: consistent, period: 0.01}\n", "x.yaml")
                .sampling.landing_samples,
            0);  // the default: nn
}

TEST(ScenarioLoader, EveryControllerNameIsAccepted) {
  const std::vector<std::pair<std::string, ControllerKind>> kinds{
      {"pt", ControllerKind::pt}, {"ct", ControllerKind::ct}, {"fxt", ControllerKind::fxt},
      {"lin", ControllerKind::lin}, {"tv", ControllerKind::tv}};
  for (const auto& [name, kind] : kinds)
    EXPECT_EQ(load_scenario_text(std::string(kOscillator) + "controller: {kind: " + name + "}\n", "x")
                  .controller.kind,
              kind);
}

TEST(ScenarioLoader, AFlatListIsOneRowSoAFlatK0Works) {
  const Scenario s = load_scenario_text(std::string(kOscillator) +
                                            "design:\n  K0: [1, 0]\n  Gd: [[2, 0], [0, 1]]\n"
                                            "  X: [[1, -2], [-2, 5.5]]\n  K: [-5.5, -3]\n",
                                        "x.yaml");
  ASSERT_TRUE(s.gains.has_value());
  EXPECT_EQ(s.gains->K0, (Matrix(1, 2) << 1, 0).finished());
  EXPECT_EQ(s.gains->K, (Matrix(1, 2) << -5.5, -3).finished());
}

TEST(ScenarioLoader, BlockStyleQuotedNamesAndExplicitTagsAreFine) {
  const Scenario s = load_scenario_text(
      "plant:\n"
      "  A:\n"
      "    - [0, 1]\n"
      "    - [-1, 0]\n"
      "  B:\n"
      "    - - 0\n"
      "    - - 1\n"
      "T: !!float 2\n"
      "controller:\n"
      "  kind: \"fxt\"\n"
      "initial_states:\n"
      "  - - 1.5e-1\n"
      "    - +0.\n"
      "seed: 0\n",
      "x.yaml");
  EXPECT_EQ(s.A, oscillator_A());
  EXPECT_EQ(s.B, oscillator_B());
  EXPECT_EQ(s.T, 2.0);
  EXPECT_EQ(s.controller.kind, ControllerKind::fxt);
  EXPECT_EQ(s.initial_states.at(0), (Vector(2) << 0.15, 0).finished());
  EXPECT_EQ(s.seed, 0u);
}

TEST(ScenarioLoader, DefaultNameWithoutAPath) {
  EXPECT_EQ(load_scenario_text(kOscillator, "").name, "scenario");
  EXPECT_EQ(load_scenario_text(kOscillator, "a/b.c/run.v2.yaml").name, "run.v2");
}

// ---- errors not covered by tests/data/bad/ ---------------------------------------------------

TEST(ScenarioLoader, MissingFileCannotBeOpened) {
  const std::string path = std::string(PTSIM_SOURCE_DIR) + "/tests/data/no_such_scenario.yaml";
  try {
    load_scenario_file(path);
    FAIL() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": cannot open");
    EXPECT_EQ(e.line(), 0);
  }
  EXPECT_THROW(load_scenario_file(std::string(PTSIM_SOURCE_DIR) + "/scenarios"), ScenarioError);
}

TEST(ScenarioLoader, ScenarioErrorIsAnInputError) {
  EXPECT_THROW(load_scenario_text("T: 1\n", "x.yaml"), math::InputError);
}

// The oscillator with `extra` (indented keys) added to its plant block, on line 4.
std::string plant_with(const std::string& extra) {
  return "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\n" + extra + "initial_states: [[1, 0]]\n";
}

TEST(ScenarioLoader, PlantLabelsAreReadWhenGiven) {
  const Scenario none = load_scenario_text(kOscillator, "x");
  EXPECT_TRUE(none.labels.state_names.empty() && none.labels.state_units.empty() &&
              none.labels.input_names.empty() && none.labels.input_units.empty());
  const Scenario s = load_scenario_text(
      plant_with("  state_names: [position q, \"velocity v\"]\n  state_units: [m, \"\"]\n"
                 "  input_names: [force F]\n  input_units: [1]\n"),
      "x");
  EXPECT_EQ(s.labels.state_names, (std::vector<std::string>{"position q", "velocity v"}));
  EXPECT_EQ(s.labels.state_units, (std::vector<std::string>{"m", ""}));  // "": dimensionless
  EXPECT_EQ(s.labels.input_names, (std::vector<std::string>{"force F"}));
  EXPECT_EQ(s.labels.input_units, (std::vector<std::string>{"1"}));  // a plain scalar is text
}

TEST(ShippedScenarios, PlantLibraryLabelsHaveOneEntryPerComponent) {
  const Scenario motor = load_scenario_file(scenario_path("plant_dc_motor"));
  EXPECT_EQ(motor.labels.state_units, (std::vector<std::string>{"rad", "rad/s", "A"}));
  EXPECT_EQ(motor.labels.input_units, (std::vector<std::string>{"V"}));
  const Scenario craft = load_scenario_file(scenario_path("plant_spacecraft_attitude"));
  EXPECT_EQ(craft.labels.state_names.size(), 6u);
  EXPECT_EQ(craft.labels.input_names.size(), 3u);
}

TEST(ScenarioLoader, ErrorsInConstructedTexts) {
  const std::string osc = kOscillator;
  struct Case {
    std::string text, expected;
  };
  const std::vector<Case> cases{
      {osc + "output:\n  final_window: 0.1\nhorizon: 2.0e4\n",
       // A default that breaks a rule is reported at its parent (output), as a missing key.
       "inline.yaml:7:3: output.sample_period: expected horizon/sample_period <= 1e7 samples, got "
       "2e+07 (horizon 20000, sample_period 0.001) (the default value: output.sample_period is not "
       "in the file)"},
      {osc + "output:\n  epsilons: []\n", "inline.yaml:7:13: output.epsilons: expected a non-empty list"},
      {osc + "integrator:\n  max_steps: 0\n",
       "inline.yaml:7:14: integrator.max_steps: expected an integer in [1, "},
      {osc + "integrator:\n  max_origin_events: 99999999999\n",
       "inline.yaml:7:22: integrator.max_origin_events: expected an integer in [1, 2147483647], got 99999999999"},
      {osc + "integrator:\n  method: rk4\n",
       "inline.yaml:7:11: integrator.method: expected one of adams, bdf, got 'rk4'"},
      {osc + "noise:\n  kind: white\n",
       "inline.yaml:7:9: noise.kind: expected one of none, constant, sinusoid, random, got 'white'"},
      {osc + "noise:\n  kind: none\n  amplitude: 0.1\n",
       "inline.yaml:8:14: noise.amplitude: not used by kind none"},
      {osc + "disturbance:\n  matched: false\n",
       "inline.yaml:7:12: disturbance.matched: not used by kind none"},
      {osc + "disturbance:\n  kind: sinusoid\n  amplitude: 1\n",
       "inline.yaml:7:3: disturbance.frequency: required key missing: kind sinusoid needs a frequency"},
      {osc + "disturbance:\n  kind: random\n  amplitude: -1\n",
       "inline.yaml:8:14: disturbance.amplitude: expected amplitudes >= 0"},
      {osc + "noise:\n  kind: random\n  amplitude: 0.1\n  period: 1.0e-8\n",
       "inline.yaml:9:11: noise.period: expected horizon/period <= 1e7 held values, got 2e+08"},
      {osc + "noise:\n  initial_offset: [1]\n",
       "inline.yaml:7:19: noise.initial_offset: expected 2 entries (n = 2, the size of plant.A), got 1"},
      {osc + "name: has space\n",
       "inline.yaml:6:7: name: expected a name of letters, digits, '_', '-' and '.', got 'has space'"},
      {osc + "controller: ct\n",
       "inline.yaml:6:13: controller: expected a mapping with keys kind, gain, tv_freeze_fraction, got 'ct'"},
      {osc + "controller:\n  kind: ct\n  tv_freeze_fraction: 0.1\n",
       "inline.yaml:8:23: controller.tv_freeze_fraction: only used by kind tv (kind is ct)"},
      {osc + "controller:\n  kind: linear\n  gain: [[1, 2], [3, 4]]\n",
       "inline.yaml:8:9: controller.gain: expected 1x2 (m x n, m = 1 from plant.B, n = 2 from plant.A), got 2x2"},
      {osc + "output:\n  keep_samples: yes\n",
       "inline.yaml:7:17: output.keep_samples: expected true or false, got 'yes'"},
      {osc + "seed: 1.5\n", "inline.yaml:6:7: seed: expected a non-negative integer, got '1.5'"},
      {osc + "seed: 18446744073709551616\n",
       "inline.yaml:6:7: seed: expected a non-negative integer < 2^64, got 18446744073709551616"},
      {osc + "T: 1e400\n", "inline.yaml:6:4: T: expected |value| <= 1e150"},
      {osc + "T: -.inf\n", "inline.yaml:6:4: T: expected a finite number, got -.inf"},
      {osc + "T: 0x10\n", "inline.yaml:6:4: T: expected a number, got '0x10'"},
      {osc + "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-1, 5.5]]\n"
             "  K: [[-5.5, -3]]\n",
       "inline.yaml:9:6: design.X: expected a symmetric matrix"},
      {"plant:\n  A: []\n  B: [[0]]\ninitial_states: [[1]]\n",
       "inline.yaml:2:6: plant.A: expected a non-empty list of rows, got an empty sequence"},
      {"plant:\n  A: [[0, 1], 5]\n  B: [[0], [1]]\ninitial_states: [[1, 0]]\n",
       "inline.yaml:2:15: plant.A[1]: expected a row (a list of numbers) like row 0, got '5'"},
      {"plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\ninitial_states: [0.2, 0]\n",
       "inline.yaml:4:17: initial_states: expected a list of initial states (each a list of 2 numbers), "
       "got a list of numbers: write one state as [[0.2, 0]]"},
      {"plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\ninitial_states: [[[0.2, 1], [0]]]\n",
       "inline.yaml:4:19: initial_states[0][0]: expected a one-entry row [value]"},
      {"plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\n  C: [[1, 0]]\ninitial_states: [[1, 0]]\n",
       "inline.yaml:4:3: plant.C: unknown key; allowed keys of plant: A, B, state_names, state_units, "
       "input_names, input_units"},
      // plant labels: one string per component, names non-empty, one line each
      {plant_with("  state_names: [q]\n"),
       "inline.yaml:4:16: plant.state_names: expected a list of 2 strings (n = 2, the size of "
       "plant.A), got 1 entry"},
      {plant_with("  input_units: [N, N m]\n"),
       "inline.yaml:4:16: plant.input_units: expected a list of 1 strings (m = 1, the columns of "
       "plant.B), got 2 entries"},
      {plant_with("  state_units: m\n"),
       "inline.yaml:4:16: plant.state_units: expected a list of 2 strings (n = 2, the size of "
       "plant.A), got 'm'"},
      {plant_with("  state_names: [q, \"\"]\n"),
       "inline.yaml:4:20: plant.state_names[1]: expected a non-empty string, got the quoted string \"\""},
      {plant_with("  input_names: [[F]]\n"),
       "inline.yaml:4:17: plant.input_names[0]: expected a non-empty string, got a sequence"},
      {plant_with("  state_names: [q, \"v\\tx\"]\n"),
       "inline.yaml:4:20: plant.state_names[1]: expected one line of text (a figure label), got a "
       "control character"},
      {plant_with("  state_names: [q, v]\n  state_names: [a, b]\n"),
       "inline.yaml:5:3: plant.state_names: duplicate key (first given at line 4)"},
      {"plant: {A: [[0, 1], [-1, 0]], B: [[0], [1]]}\ninitial_states: [[1, 0]]\n? [1]\n: 2\n",
       "inline.yaml:3:3: (document): expected a key name, got a sequence as a key"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.text);
    const std::string message = error_of(c.text);
    EXPECT_EQ(message.rfind(c.expected, 0), 0u) << "got:      " << message << "\nexpected: " << c.expected;
  }
}

}  // namespace
}  // namespace ptsim::scenario
