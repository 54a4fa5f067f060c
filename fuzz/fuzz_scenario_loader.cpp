// Fuzz target: the scenario loader (engine/scenario/scenario_loader.hpp), YAML text to Scenario.
// The closed-loop spec (design by CSDP, milliseconds per call) is kept out of the loop.
//
// Expected outcome of bad input: ScenarioError, a math::InputError. Any other exception (e.g. a
// YAML::Exception or std::bad_alloc escaping the loader), a crash, a sanitizer report, a hang or an
// allocation beyond libFuzzer's limit is a finding, and so is a broken contract (FUZZ_CHECK):
//  * on error: the position is 1-based, what() = "<file>:<line>:<column>: <key path>: ..." (or
//    "<file>: ..." without a position) and is one printable line, as scenario_loader.hpp states;
//  * on success: the shapes and bounds the header promises (A n x n, B n x m with n, m <=
//    kMaxMatrixDimension, every number finite and |x| <= kMaxMagnitude, nonzero initial states of
//    size n, positive T and horizon, at most kMaxSampleCount output samples, final_window <=
//    horizon), and the settings pass simulation::validate_settings (the loader reported every
//    violated rule).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "scenario_error_check.hpp"

namespace {

using ptsim::math::Matrix;
using ptsim::scenario::kMaxMagnitude;


bool bounded(const Matrix& M) { return M.allFinite() && M.cwiseAbs().maxCoeff() <= kMaxMagnitude; }
bool bounded(double x) { return std::isfinite(x) && std::abs(x) <= kMaxMagnitude; }
bool shaped(const Matrix& M, Eigen::Index rows, Eigen::Index cols) {
  return M.rows() == rows && M.cols() == cols && bounded(M);
}

void check_scenario(const ptsim::scenario::Scenario& s, const std::string& text) {
  const Eigen::Index n = s.A.rows(), m = s.B.cols();
  FUZZ_CHECK(n >= 1 && m >= 1, "A and B are not empty");
  FUZZ_CHECK(n <= ptsim::scenario::kMaxMatrixDimension && m <= ptsim::scenario::kMaxMatrixDimension,
             "matrices of at most kMaxMatrixDimension rows and columns");
  FUZZ_CHECK(shaped(s.A, n, n) && shaped(s.B, n, m), "A is n x n and B n x m, entries bounded");
  FUZZ_CHECK(bounded(s.T) && s.T > 0 && bounded(s.horizon) && s.horizon > 0, "T, horizon > 0");
  if (s.gains)
    FUZZ_CHECK(shaped(s.gains->K0, m, n) && shaped(s.gains->Gd, n, n) && shaped(s.gains->X, n, n) &&
                   shaped(s.gains->K, m, n),
               "given gains have the shapes of Theorem 1");
  if (s.controller.kind == ptsim::control::ControllerKind::linear)
    FUZZ_CHECK(shaped(s.controller.linear_gain, m, n), "a linear controller has an m x n gain");
  FUZZ_CHECK(!s.initial_states.empty(), "at least one initial state");
  for (const auto& x0 : s.initial_states)
    FUZZ_CHECK(x0.size() == n && bounded(x0) && !x0.isZero(0), "initial states: nonzero, size n");
  FUZZ_CHECK(s.output.sample_period > 0 &&
                 s.horizon / s.output.sample_period <= ptsim::simulation::kMaxSampleCount,
             "at most kMaxSampleCount output samples");
  FUZZ_CHECK(s.output.final_window > 0 && s.output.final_window <= s.horizon,
             "final_window in (0, horizon]");
  FUZZ_CHECK(s.source_text == text && s.source_path == kPath, "the scenario keeps its source");
  bool valid = true;
  try {
    ptsim::simulation::validate_settings(ptsim::scenario::loop_settings(s), ptsim::scenario::plant_shape(s));
  } catch (const ptsim::simulation::SpecError&) {
    valid = false;
  }
  FUZZ_CHECK(valid, "a loaded scenario's settings pass simulation::validate_settings");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    check_scenario(ptsim::scenario::load_scenario_text(text, kPath), text);
  } catch (const ptsim::scenario::ScenarioError& e) {
    check_error(e);  // expected: bad input is rejected with a positioned message
  } catch (const ptsim::math::InputError&) {
    // expected as well (the header promises a ScenarioError; any InputError is a clean rejection)
  }
  return 0;
}
