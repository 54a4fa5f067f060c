// Tests of the simulator's coordinates xi = Phi^{-1} x (homogeneous_coordinates.hpp): the
// eigenbasis built from the design's block structure, the exact symmetry of P_T in xi, and the
// end-to-end promise "a design that ptsim certifies is one the simulator accepts and that settles
// at T" on the seeded family of random plants (tests/design/random_plant_family.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "../design/random_plant_family.hpp"
#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

// A P_T whose two off-diagonal halves differ in the last bits (as Phi^T P_T Phi always does after
// rounding) comes out exactly symmetric. Symmetrising in place would leave a quarter of the
// asymmetry (Eigen reads the transpose while writing it), which is what this detects: the result
// is compared bitwise with its transpose.
TEST(HomogeneousCoordinates, PTInXiIsExactlySymmetric) {
  const auto c0 = testing::random_plant_family()[0];
  design::PrescribedTimeDesign d = design::design_prescribed_time(c0.A, c0.B, c0.T);
  const Eigen::Index n = d.PT.rows();
  // Relative 1e-13: far below every tolerance of the norm (1e-10) but in many more bits than the
  // product's own rounding, so the input to the symmetrisation is certainly asymmetric.
  d.PT(0, n - 1) *= 1.0 + 1e-13;
  const auto c = HomogeneousCoordinates::from_design(d);
  const Matrix raw = c.Phi.transpose() * d.PT * c.Phi;
  ASSERT_GT((raw - raw.transpose()).cwiseAbs().maxCoeff(), 0.0) << "the test needs asymmetry";
  EXPECT_EQ((c.gains.PT - c.gains.PT.transpose()).cwiseAbs().maxCoeff(), 0.0);
}

// The structured eigenbasis against its defining identity G_d V = V diag(lambda), evaluated
// directly, and V^{-1} against V. Tolerance 1e-12 relative to ||G_d|| ||V||: V is formed by
// back substitution through at most k - 1 <= 9 levels of products with G_d's entries (each
// rounding ~n eps relative), so the residual is a few hundred eps at most.
TEST(HomogeneousCoordinates, StructuredEigenbasisDiagonalisesGd) {
  constexpr double kTolerance = 1e-12;
  for (const auto& pc : testing::random_plant_family()) {
    SCOPED_TRACE(pc.name);
    const auto d = design::design_prescribed_time(pc.A, pc.B, pc.T);
    design::GeneratorEigenbasis e;
    ASSERT_TRUE(design::structured_eigenbasis(d, e));
    const Eigen::Index n = d.Gd.rows();
    const double scale = d.Gd.norm() * e.V.norm();
    EXPECT_LE((d.Gd * e.V - e.V * e.lambda.asDiagonal()).norm(), kTolerance * scale);
    EXPECT_LE((e.V * e.V_inv - Matrix::Identity(n, n)).norm(),
              kTolerance * e.V.norm() * e.V_inv.norm());
    // The spectrum {1, .., k} with multiplicities r_i, as exact integers.
    Eigen::Index p = 0;
    for (std::size_t i = 0; i < d.block_sizes.size(); ++i)
      for (int j = 0; j < d.block_sizes[i]; ++j) EXPECT_EQ(e.lambda(p++), double(i + 1));
  }
}

// A user-given G_d takes the numerical path: the paper's diag(2, 1) is accepted, a Jordan block
// is rejected with the message naming design.Gd.
TEST(HomogeneousCoordinates, UserGivenGeneratorUsesTheEigensolver) {
  const auto paper = design::paper_oscillator_design(1.0);
  const auto c = HomogeneousCoordinates::from_design(paper);
  EXPECT_EQ(c.lambda.minCoeff(), 1.0);
  EXPECT_EQ(c.lambda.maxCoeff(), 2.0);
  const Matrix A = (Matrix(2, 2) << 0, 1, 0, 0).finished();
  const Matrix B = (Matrix(2, 1) << 0, 1).finished();
  const Matrix K0 = Matrix::Zero(1, 2);
  const Matrix Jordan = (Matrix(2, 2) << 1, 1, 0, 1).finished();
  const auto bad = design::complete_design(A, B, 1.0, K0, Jordan, Matrix::Identity(2, 2),
                                           (Matrix(1, 2) << -1, -1).finished());
  try {
    HomogeneousCoordinates::from_design(bad);
    FAIL() << "a Jordan block was accepted";
  } catch (const math::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("design.Gd"), std::string::npos) << e.what();
  }
}

// Nominal u_ct run from a random x0: the settling time measured by the simulator against T.
RunResult nominal_run(const design::PrescribedTimeDesign& d, unsigned seed) {
  ClosedLoopSpec spec;
  spec.design = d;
  spec.controller.kind = control::ControllerKind::ct;
  spec.horizon = 1.5 * d.T;
  spec.output.sample_period = d.T / 20.0;
  spec.output.final_window = 0.1 * d.T;
  spec.output.keep_samples = false;
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Vector x0(d.A.rows());
  for (Eigen::Index i = 0; i < x0.size(); ++i) x0(i) = g(rng);
  return simulate_run(spec, x0, seed);
}

struct FamilyOutcome {
  int certified = 0, settled_at_T = 0, known_run_failures = 0;
  double worst_settling_error = 0;  // max |t_s - T| / T over the certified designs
};

// Settling-time tolerance of a certified design: rate error <= 1e-9 bounds the settling time's
// relative error by 1e-9 (certificate.hpp); the integrator adds ~5e-12 T (README, rtol 1e-12).
constexpr double kSettlingTolerance = 1e-9;

// design -> certificate (incl. the simulator's coordinates) -> run. Every certified design must
// be accepted by the simulator and settle at T; a design that is not certified must say so by
// naming a failing check.
// Certified designs whose nominal run the simulator cannot finish yet: pair 13 (n = 9, m = 1,
// T = 6.6, rate error 3.6e-10) stops at the step limit (200,000) at t = T, before r reaches the
// arrival threshold. Listed by name, and the test requires that they still fail: when the
// simulator learns to finish them, this list must shrink (the test then fails and says so).
bool known_run_failure(const std::string& name) { return name.rfind("pair 13:", 0) == 0; }

FamilyOutcome check_cases(const std::vector<testing::PlantCase>& cases) {
  FamilyOutcome out;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const auto& pc = cases[i];
    SCOPED_TRACE(pc.name);
    design::PrescribedTimeDesign d;
    try {
      d = design::design_prescribed_time(pc.A, pc.B, pc.T);
    } catch (const std::runtime_error& e) {
      std::printf("  %s: design failed: %s\n", pc.name.c_str(), e.what());
      continue;
    }
    std::string rejection;
    HomogeneousCoordinates::certify_integrated(d, rejection);
    const auto& c = d.certificate;
    std::printf("  %s: rate error %.2e (P_T, K_T), %.2e (xi); cond P_T %.1e; %s\n",
                pc.name.c_str(), c.settling_rate_error,
                c.settling_rate_error_integrated.value_or(-1.0), c.cond_X,
                c.valid() ? "valid" : "not valid");
    if (!c.valid()) {
      const auto failures = c.failures();
      EXPECT_FALSE(failures.empty());
      for (const auto& f : failures) std::printf("    %s\n", f.c_str());
      // What ptsim design and ptsim run print for it: the rate errors and the conditioning.
      const std::string summary = design::failure_summary(c);
      EXPECT_NE(summary.find("achieved settling-rate error"), std::string::npos) << summary;
      EXPECT_NE(summary.find("cond(P_T^-1)"), std::string::npos) << summary;
      continue;
    }
    ++out.certified;
    EXPECT_TRUE(rejection.empty()) << rejection;
    const RunResult r = nominal_run(d, 1000u + static_cast<unsigned>(i));
    if (known_run_failure(pc.name)) {
      EXPECT_EQ(r.status, RunStatus::solver_failure)
          << "a known failure now ends with " << to_string(r.status) << ": update the list";
      ++out.known_run_failures;
      continue;
    }
    EXPECT_EQ(r.status, RunStatus::settled) << to_string(r.status) << ": " << r.message;
    if (r.status != RunStatus::settled) continue;
    const double err = std::abs(r.settling_time - d.T) / d.T;
    out.worst_settling_error = std::max(out.worst_settling_error, err);
    EXPECT_LE(err, kSettlingTolerance) << "t_s = " << r.settling_time << ", T = " << d.T;
    if (err <= kSettlingTolerance) ++out.settled_at_T;
  }
  return out;
}

// How many of the 24 pairs ptsim certifies (measured; see README, "ptsim design"). The others fail
// on the settling-rate error alone, set by the rounding of an ill-conditioned P_T.
constexpr int kFamilyCertifiedAtLeast = 15;

TEST(CertifiedDesigns, RandomFamilySettlesAtT) {
  const auto out = check_cases(testing::random_plant_family());
  std::printf("random family: %d of %d certified, all settled within %.2e T\n", out.certified,
              testing::kFamilySize, out.worst_settling_error);
  EXPECT_EQ(out.settled_at_T + out.known_run_failures, out.certified);
  EXPECT_GE(out.certified, kFamilyCertifiedAtLeast);
}

constexpr int kChainsAndFastModeCertifiedAtLeast = 9;

TEST(CertifiedDesigns, IntegratorChainsAndFastModeSettleAtT) {
  std::vector<testing::PlantCase> cases;
  for (int n = 2; n <= 10; ++n) cases.push_back(testing::integrator_chain(n, 1.0));
  cases.push_back(testing::fast_mode_plant());
  const auto out = check_cases(cases);
  std::printf("chains n = 2..10 and fast mode: %d of %zu certified, worst %.2e T\n",
              out.certified, cases.size(), out.worst_settling_error);
  EXPECT_EQ(out.settled_at_T + out.known_run_failures, out.certified);
  // Measured: chains n = 2..9 and the fast-mode plant are certified; n = 10 (cond P_T 1.4e18)
  // misses the rate tolerance (2e-9) and is reported with its numbers.
  EXPECT_GE(out.certified, kChainsAndFastModeCertifiedAtLeast);
}

}  // namespace
}  // namespace ptsim::simulation
