// closed_loop_spec() on a design that ptsim certifies in its coordinates xi but whose pair
// (P_T, K_T) rounded in x misses the settling rate (settling_rate_error_x > 1e-9): every loop,
// continuous, delayed and sampled, integrates in xi, so none refuses it (the delayed and sampled
// loops did while they integrated in x). The pair is one of the seeded random family
// (tests/design/random_plant_family.hpp), written into the scenario at full precision.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "../design/random_plant_family.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"

namespace ptsim::scenario {
namespace {

// A YAML list of rows at 17 significant digits (exact round trip of each double).
std::string yaml_matrix(const math::Matrix& M) {
  std::string out = "[";
  char buf[40];
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    out += i ? ", [" : "[";
    for (Eigen::Index j = 0; j < M.cols(); ++j) {
      std::snprintf(buf, sizeof buf, "%s%.17g", j ? ", " : "", M(i, j));
      out += buf;
    }
    out += "]";
  }
  return out + "]";
}

std::string scenario_text(const testing::PlantCase& pc, const std::string& loop) {
  char T[40];
  std::snprintf(T, sizeof T, "%.17g", pc.T);
  std::string x0 = "[1";
  for (Eigen::Index i = 1; i < pc.A.rows(); ++i) x0 += ", 0";
  return "plant:\n  A: " + yaml_matrix(pc.A) + "\n  B: " + yaml_matrix(pc.B) + "\nT: " + T +
         "\ninitial_states:\n  - " + x0 + "]\n" + loop;
}

// Pair 7 (n = 7, m = 2, T = 0.41): settling-rate error 5.1e-8 rounded in x, 2.8e-14 in xi. The
// loops' periods are multiples of T / 100 (the delay an integer number of periods).
TEST(ClosedLoopSpec, DelayedAndSampledLoopsAcceptADesignWhosePairInXMissesTheRate) {
  const auto pc = testing::random_plant_family()[7];
  char h[40], tau[40];
  std::snprintf(h, sizeof h, "%.17g", pc.T / 100);
  std::snprintf(tau, sizeof tau, "%.17g", 25 * (pc.T / 100));
  const std::string sampled = std::string("sampling:\n  scheme: consistent\n  period: ") + h + "\n";
  const std::string delayed = std::string("delay:\n  tau: ") + tau + "\n";
  for (const std::string& loop : {delayed, sampled, delayed + sampled}) {
    SCOPED_TRACE(loop);
    const Scenario s = load_scenario_text(scenario_text(pc, loop), "pair7.yaml");
    simulation::ClosedLoopSpec spec;
    ASSERT_NO_THROW(spec = closed_loop_spec(s));
    EXPECT_TRUE(spec.design.certificate.valid());
    EXPECT_GT(spec.design.certificate.settling_rate_error_x.value_or(0.0),
              design::Certificate::kResidualTolerance);
    EXPECT_LE(spec.design.certificate.settling_rate_error_integrated.value_or(1.0),
              design::Certificate::kResidualTolerance);
    EXPECT_NO_THROW(simulation::make_simulator(spec));
  }
}

}  // namespace
}  // namespace ptsim::scenario
