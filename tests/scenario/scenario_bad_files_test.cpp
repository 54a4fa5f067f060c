// Every malformed scenario of tests/data/bad/ is rejected with a ScenarioError whose message is
// "<file>:<line>:<column>: <key.path>: <message>": the table gives the exact position, the exact
// key path and a part of the message that states the expectation.

#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "scenario/scenario_loader.hpp"

namespace ptsim::scenario {
namespace {

struct BadCase {
  const char* file;
  int line, column;
  const char* key_path;
  const char* message;  // a substring of the message
};

// clang-format off
const std::vector<BadCase> kBadCases = {
  {"syntax_error.yaml", 4, 3, "(syntax)", "YAML syntax error: "},
  {"unknown_key.yaml", 7, 1, "horizn", "unknown key; allowed keys at the top level: name, plant, T, design, controller, initial_states, disturbance, noise, integrator, horizon, output, seed, delay, sampling, sweep"},
  {"unknown_nested_key.yaml", 9, 3, "integrator.rtoll", "unknown key; allowed keys of integrator: method, frame, rtol, atol, max_steps, arrival_threshold, max_origin_events, error_estimate, graded_tolerances"},
  {"wrong_type_sequence.yaml", 5, 4, "T", "expected a number, got a sequence"},
  {"wrong_type_string.yaml", 7, 10, "horizon", "expected a number, got 'abc'"},
  {"quoted_number.yaml", 5, 4, "T", "expected a number, got the quoted string \"1.0\""},
  {"empty_value.yaml", 5, 1, "T", "expected a number, got an empty value"},
  {"ragged_matrix.yaml", 3, 15, "plant.A[1]", "expected 2 entries like row 0, got 3"},
  {"A_not_square.yaml", 3, 6, "plant.A", "expected a square matrix (n x n), got 2x3"},
  {"B_flat_row.yaml", 4, 6, "plant.B", "expected 2xm (n = 2 rows like plant.A), got 1x2; a flat list is one row: write a column as [[0], [1]]"},
  {"design_K_wrong_shape.yaml", 9, 6, "design.K", "expected 1x2 (m x n, m = 1 from plant.B, n = 2 from plant.A), got 1x3"},
  {"design_incomplete.yaml", 6, 3, "design.X", "required key missing: a design block gives all four gains K0, Gd, X, K of Theorem 1"},
  {"design_X_not_positive_definite.yaml", 8, 6, "design.X", "expected a positive definite matrix (X = X^T > 0, Theorem 1), got smallest eigenvalue -1"},
  {"nan_in_matrix.yaml", 3, 11, "plant.A[0][1]", "expected a finite number, got .nan"},
  {"plant_state_names_too_few.yaml", 5, 16, "plant.state_names", "expected a list of 2 strings (n = 2, the size of plant.A), got 1 entry"},
  {"absurd_magnitude.yaml", 3, 11, "plant.A[0][1]", "expected |value| <= 1e150 (sanity bound on every number), got 1.0e200"},
  {"T_zero.yaml", 5, 4, "T", "expected a prescribed time in [1e-06, 1e+06] (the supported range of T), got 0"},
  {"horizon_negative.yaml", 7, 10, "horizon", "expected a value > 0, got -2"},
  {"rtol_zero.yaml", 8, 9, "integrator.rtol", "expected a value in (0, 1), got 0"},
  {"noise_period_zero.yaml", 10, 11, "noise.period", "expected a value > 0, got 0"},
  {"noise_frequency_for_random.yaml", 10, 14, "noise.frequency", "not used by kind random (used by kind sinusoid)"},
  {"disturbance_amplitude_wrong_size.yaml", 10, 14, "disturbance.amplitude", "expected 1 entry (m = 1, matched: q2 = B gamma), got 2"},
  {"disturbance_missing_amplitude.yaml", 8, 3, "disturbance.amplitude", "required key missing: kind sinusoid needs an amplitude: a number or a list of 1 number (m = 1, matched: q2 = B gamma)"},
  {"distribution_unknown.yaml", 10, 17, "noise.distribution", "expected one of uniform, gaussian, got 'normal'"},
  {"initial_states_empty.yaml", 5, 17, "initial_states", "expected a non-empty list of initial states, e.g. [[0.2, 0]], got an empty sequence"},
  {"initial_states_missing.yaml", 2, 1, "initial_states", "required key missing: a non-empty list of initial states, e.g. [[0.2, 0]]"},
  {"x0_wrong_size.yaml", 6, 5, "initial_states[0]", "expected 2 entries (n = 2, the size of plant.A), got 3"},
  {"x0_zero.yaml", 7, 5, "initial_states[1]", "expected a nonzero state: the feedback is defined for x0 != 0"},
  {"controller_kind_unknown.yaml", 6, 9, "controller.kind", "expected one of pt, ct, fxt, lin, tv, linear, got 'sliding'"},
  {"linear_without_gain.yaml", 6, 3, "controller.gain", "required key missing: kind linear needs the m x n gain K_lin of u = K_lin x"},
  {"gain_without_linear.yaml", 7, 9, "controller.gain", "only allowed with kind linear (kind is ct)"},
  {"tv_fraction_out_of_range.yaml", 7, 23, "controller.tv_freeze_fraction", "expected a value in (0, 1), got 1.5"},
  {"epsilon_above_one.yaml", 8, 22, "output.epsilons[1]", "expected a value in (0, 1], got 2"},
  {"sample_count_absurd.yaml", 9, 18, "output.sample_period", "expected horizon/sample_period <= 1e7 samples, got 2e+09 (horizon 2, sample_period 1e-09)"},
  {"final_window_too_long.yaml", 9, 17, "output.final_window", "expected a value in (0, horizon] = (0, 2], got 3"},
  {"max_steps_float.yaml", 8, 14, "integrator.max_steps", "expected an integer, got '2.0e5'"},
  {"keep_samples_string.yaml", 8, 17, "output.keep_samples", "expected true or false, got the quoted string \"yes\""},
  {"seed_negative.yaml", 7, 7, "seed", "expected a non-negative integer, got '-1'"},
  {"plant_missing.yaml", 2, 1, "plant", "required key missing: the plant x' = A x + B u, a mapping with keys A and B"},
  {"duplicate_key.yaml", 8, 1, "T", "duplicate key (first given at line 5)"},
  {"not_a_mapping.yaml", 2, 1, "(document)", "expected a mapping with keys name, plant, T,"},
  {"empty.yaml", 1, 1, "(document)", "got an empty document"},
  {"two_documents.yaml", 7, 1, "(document)", "expected one YAML document, got 2"},
  // Fuzzing findings (fuzz/regressions/scenario_loader/): an endless document stream, a NUL byte
  // in a key (escaped, so the message is one complete line), an alias bomb.
  {"stray_comma_document.yaml", 1, 1, "(document)", "got an empty document"},
  {"key_with_nul_byte.yaml", 3, 3, "plant.A\\x00B", "unknown key; allowed keys of plant: A, B"},
  {"alias_huge_matrix.yaml", 3, 6, "plant.A", "expected at most 200 rows (absurd size), got 3000"},
  {"delay_tau_negative.yaml", 9, 8, "delay.tau", "expected a delay tau >= 0, got -0.5"},
  {"sampling_period_zero.yaml", 10, 11, "sampling.period", "expected a sampling period h in (0, T] = (0, 1], got 0"},
  {"sampling_period_above_T.yaml", 10, 11, "sampling.period", "expected a sampling period h in (0, T] = (0, 1], got 1.5"},
  {"delay_not_multiple_of_period.yaml", 9, 8, "delay.tau", "expected an integer multiple of sampling.period h = 0.01 (the sampled predictor holds tau/h whole samples), got tau/h = 50.5"},
  {"sampling_period_for_continuous.yaml", 10, 11, "sampling.period", "only used by the sampled schemes explicit and consistent (scheme is continuous)"},
  {"sampling_scheme_unknown.yaml", 9, 11, "sampling.scheme", "expected one of continuous, explicit, consistent, got 'consistant'"},
  {"landing_samples_with_explicit.yaml", 11, 20, "sampling.landing_samples", "only used by the consistent scheme (scheme is explicit)"},
  {"landing_samples_zero.yaml", 11, 20, "sampling.landing_samples", "expected an integer in [1, 1000], got 0"},
  {"initial_control_times_not_from_minus_tau.yaml", 12, 13, "delay.initial_control.times[0]", "expected the first time to be -tau = -0.5 (phi must cover [-tau, 0)), got -0.4"},
  {"initial_control_values_count.yaml", 13, 13, "delay.initial_control.values", "expected a list of 2 entries (one control value per time), got 1"},
  {"initial_control_without_delay.yaml", 11, 11, "delay.initial_control.kind", "an initial control on (-tau, 0) needs delay.tau > 0, got tau = 0"},
  {"sweep_runs_negative.yaml", 8, 18, "sweep.runs_per_cell", "expected an integer in [1, 1000000000], got -5"},
  {"sweep_magnitude_reversed.yaml", 13, 12, "sweep.initial_state.magnitude.max", "expected max >= min = 100, got 0.01"},
  {"sweep_controller_unknown.yaml", 10, 22, "sweep.grid.controller[1]", "expected one of pt, ct, fxt, lin, tv, linear, got 'sliding'"},
  {"sweep_axis_empty.yaml", 10, 8, "sweep.grid.T", "expected a non-empty list of values (a grid axis; leave the key out to keep the scenario's value), got an empty sequence"},
  {"sweep_noise_axis_without_noise.yaml", 10, 22, "sweep.grid.noise_amplitude", "needs a noise block of kind constant, sinusoid or random (the axis sets its amplitude), got no noise"},
  {"sweep_unknown_key.yaml", 8, 3, "sweep.run_per_cell", "unknown key; allowed keys of sweep: runs_per_cell, seed, initial_state, grid, histogram_bins"},
  {"T_below_supported_range.yaml", 5, 4, "T", "expected a prescribed time in [1e-06, 1e+06] (the supported range of T), got 1e-77"},
  {"T_above_supported_range.yaml", 5, 4, "T", "expected a prescribed time in [1e-06, 1e+06] (the supported range of T), got 5e+08"},
  {"x0_norm_below_supported_range.yaml", 7, 5, "initial_states[1]", "expected ||x0|| in [1e-150, 1e+150] (the supported range of initial states), got 1e-162"},
  {"x0_norm_above_supported_range.yaml", 6, 5, "initial_states[0]", "expected ||x0|| in [1e-150, 1e+150] (the supported range of initial states), got 1.41421e+150"},
  {"sweep_T_axis_below_supported_range.yaml", 10, 12, "sweep.grid.T[1]", "expected a prescribed time in [1e-06, 1e+06] (the supported range of T), got 1e-100"},
  {"sweep_magnitude_below_supported_range.yaml", 12, 12, "sweep.initial_state.magnitude.min", "expected ||x0|| in [1e-150, 1e+150] (the supported range of initial states), got 1e-170"},
  {"nesting_too_deep.yaml", 4, 1, "(syntax)", "nesting too deep: more than 499 levels of nested lists or mappings"},
};
// clang-format on

std::string bad_path(const std::string& file) {
  return std::string(PTSIM_SOURCE_DIR) + "/tests/data/bad/" + file;
}

class BadScenarioFile : public ::testing::TestWithParam<BadCase> {};

TEST_P(BadScenarioFile, IsRejectedWithPositionKeyPathAndExpectation) {
  const BadCase& c = GetParam();
  const std::string path = bad_path(c.file);
  try {
    load_scenario_file(path);
    FAIL() << c.file << " was accepted";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), c.line) << e.what();
    EXPECT_EQ(e.column(), c.column) << e.what();
    EXPECT_EQ(e.key_path(), c.key_path) << e.what();
    EXPECT_NE(e.message().find(c.message), std::string::npos)
        << "message: " << e.message() << "\nexpected to contain: " << c.message;
    // The full text, as the CLI prints it.
    const std::string prefix = path + ":" + std::to_string(c.line) + ":" + std::to_string(c.column) +
                               ": " + c.key_path + ": ";
    EXPECT_EQ(std::string(e.what()).rfind(prefix, 0), 0u) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(AllBadFiles, BadScenarioFile, ::testing::ValuesIn(kBadCases),
                         [](const ::testing::TestParamInfo<BadCase>& info) {
                           std::string name = info.param.file;
                           name = name.substr(0, name.find('.'));
                           for (char& ch : name)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return name;
                         });

// Every file in tests/data/bad/ is in the table (a new file without an expectation is a mistake).
TEST(BadScenarioFiles, EveryFileHasAnExpectation) {
  std::set<std::string> listed;
  for (const auto& c : kBadCases) listed.insert(c.file);
  std::size_t count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(bad_path(""))) {
    ++count;
    EXPECT_TRUE(listed.count(entry.path().filename().string()))
        << entry.path() << " has no entry in kBadCases";
  }
  EXPECT_EQ(count, kBadCases.size());
}

}  // namespace
}  // namespace ptsim::scenario
