// Fuzz target: what `ptsim run` does with a scenario before simulating, loader -> closed-loop spec
// (engine/scenario/closed_loop_spec.hpp): the design computed by Theorem 1 (staircase, CSDP) or
// completed from the gains given in the file, then its certificate. About 2 ms per computed
// design in the fuzz build; scenarios with more than kMaxDimension states or inputs are skipped,
// since the SDP's cost grows steeply with n (the loader allows n up to kMaxMatrixDimension = 200).
//
// Expected outcomes: math::InputError from the loader or the design (bad sizes, uncontrollable
// pair, gains failing their certificate), and the one documented std::runtime_error, CSDP finding
// no solution on an admissible plant (see below). Any other exception, a crash, a sanitizer
// report, a hang or a broken contract (FUZZ_CHECK) is a finding. Contract checked on success:
// "a simulation is never run on a design that is not certified" (closed_loop_spec.hpp), so the
// returned design's certificate is valid, and its gains have the shapes of Theorem 1.

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include "fuzz_check.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"

namespace {

constexpr Eigen::Index kMaxDimension = 4;  // the paper's examples have n = 2, m = 1
const char* const kSdpFailure = "design_prescribed_time: the SDP for eq. LMI_Rn failed";

bool shaped(const ptsim::math::Matrix& M, Eigen::Index rows, Eigen::Index cols) {
  return M.rows() == rows && M.cols() == cols && M.allFinite();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ptsim::scenario::Scenario scenario;
  try {
    scenario = ptsim::scenario::load_scenario_text(text, "fuzz.yaml");
  } catch (const ptsim::math::InputError&) {
    return 0;  // expected; the loader's own target checks these errors
  }
  const Eigen::Index n = scenario.A.rows(), m = scenario.B.cols();
  if (n > kMaxDimension || m > kMaxDimension) return 0;
  try {
    const ptsim::simulation::ClosedLoopSpec spec = ptsim::scenario::closed_loop_spec(scenario);
    const auto& d = spec.design;
    FUZZ_CHECK(d.certificate.valid(), "closed_loop_spec returns certified designs only");
    FUZZ_CHECK(shaped(d.Gd, n, n) && shaped(d.X, n, n) && shaped(d.K, m, n) && shaped(d.KT, m, n) &&
                   shaped(d.PT, n, n),
               "the design's gains have the shapes of Theorem 1 and are finite");
  } catch (const ptsim::math::InputError&) {
    // expected: no design, or a design that fails its certificate, is rejected with a message
  } catch (const std::runtime_error& e) {
    // Finding 5 (fuzz/README.md): for some controllable plants, e.g. A = [[7000, 1], [-1, 6]],
    // B = [[0], [1]], the SDP of eq. LMI_Rn fails at every time scale. closed_loop_spec.hpp now
    // documents this solver failure as a std::runtime_error (exit code 1 in the CLI), so exactly
    // that error is an expected outcome (its message now begins with the file and "design:");
    // any other runtime_error is still a finding.
    const std::string what = e.what();
    if (what.find(kSdpFailure) == std::string::npos) throw;
  }
  return 0;
}
