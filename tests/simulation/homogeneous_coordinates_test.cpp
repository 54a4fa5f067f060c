// Tests of the simulator's coordinates xi = Phi^{-1} x (homogeneous_coordinates.hpp): the
// eigenbasis built from the design's block structure, the exact symmetry of P_T in xi, and the
// end-to-end promise "a design that ptsim certifies is one the simulator accepts and that settles
// at T" on the seeded family of random plants (tests/design/random_plant_family.hpp).
#include <gtest/gtest.h>

#include <algorithm>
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

// The design exported in the simulator's coordinates (design::HomogeneousRepresentation) is the
// same design as the pair in x: on a well-conditioned pair (pair 0, cond P_T 16) Phi^T P_T Phi and
// K_T Phi agree with the xi matrices to 1e-12 relative (both are one rounding of the same
// long-double design, transformed by a Phi with cond ~10: a few hundred eps), Phi Phi_inv = I to
// the same level, and the structure of eq. hom_A0 is exact in xi (entries off it are exactly 0).
TEST(HomogeneousCoordinates, ExportedRepresentationInXiIsTheDesignInX) {
  const auto c0 = testing::random_plant_family()[0];
  const design::PrescribedTimeDesign d = design::design_prescribed_time(c0.A, c0.B, c0.T);
  ASSERT_FALSE(d.xi.empty());
  const auto& h = d.xi;
  const Eigen::Index n = h.lambda.size();
  constexpr double kTolerance = 1e-12;
  EXPECT_LE((h.Phi * h.Phi_inv - Matrix::Identity(n, n)).norm(), kTolerance);
  const Matrix P = h.Phi.transpose() * d.PT * h.Phi;
  EXPECT_LE((P - h.PT).norm(), kTolerance * h.PT.norm());
  EXPECT_LE((d.KT * h.Phi - h.KT).norm(), kTolerance * h.KT.norm());
  EXPECT_LE((h.Phi_inv * d.A0 * h.Phi - h.A0).norm(), kTolerance * h.A0.norm());
  for (Eigen::Index i = 0; i < n; ++i) {
    EXPECT_EQ(h.PT(i, i), 1.0) << "unit diagonal, to the last bit? " << h.PT(i, i) - 1.0;
    for (Eigen::Index j = 0; j < n; ++j)
      if (h.lambda(i) != h.lambda(j) + 1.0) {
        EXPECT_EQ(h.A0(i, j), 0.0);
      }
    if (h.lambda(i) != 1.0) {
      EXPECT_EQ(h.B.row(i).cwiseAbs().maxCoeff(), 0.0);
    }
  }
  // What the simulator integrates is this representation itself.
  const auto c = HomogeneousCoordinates::from_design(d);
  EXPECT_EQ(c.gains.PT, h.PT);
  EXPECT_EQ(c.gains.KT, h.KT);
  EXPECT_EQ(c.settling_rate_error, d.certificate.settling_rate_error);
}

// Pair 5 of the family (n = 6, m = 1, T = 0.58, designed at c = 32 T): its P_T in x has
// cond 3.6e17 and, rounded to double, is not positive definite (Phi^T P_T Phi had a diagonal
// entry -1.9). The simulator used to scale Phi's columns by the square roots of that diagonal:
// NaN columns, whose entries std::max then skipped, so the design was rejected with a spurious
// "A0 Gd = (Gd - I) A0 violated by 0.13" (the relations hold to 2e-15 in the unscaled
// eigenbasis). Now (a) the design is certified in its own coordinates xi (rate error 2e-13) and
// the simulator accepts it, and (b) the pair in x, given to the simulator alone, is rejected for
// what it is: P_T not positive definite.
TEST(HomogeneousCoordinates, IndefiniteRoundedPTIsNamedNotMistakenForBrokenHomogeneity) {
  const auto pc = testing::random_plant_family()[5];
  design::PrescribedTimeDesign d = design::design_prescribed_time(pc.A, pc.B, pc.T);
  std::string rejection;
  HomogeneousCoordinates::certify_integrated(d, rejection);
  EXPECT_TRUE(d.certificate.valid()) << design::failure_summary(d.certificate);
  EXPECT_TRUE(rejection.empty()) << rejection;
  d.xi = {};  // the simulator must now transform (P_T, K_T) from x itself
  try {
    HomogeneousCoordinates::from_design(d);
    FAIL() << "an indefinite P_T was accepted";
  } catch (const math::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("P_T is not positive definite"), std::string::npos)
        << e.what();
  }
}

// Rotation rate (rad per T) up to which the family test computes the settling time's error
// estimate: its companion run (100x tighter tolerances, settling_error_estimate.hpp) takes ~12x
// the run's steps (measured: chain n = 8, 19,454 and 228,736), and the run ~540 steps per radian
// (pair 13, 580 rad per T: 3.2e5 steps), so a companion beyond 64 rad would cost 1e6 - 4e6 steps
// per design, too long for ctest. Designs turning faster are judged on kRateToleranceOnly below.
constexpr double kEstimatedUpToRotation = 64.0;

// Nominal u_ct run from a random x0. Step cap: 1000 steps per radian that the loop turns (about
// twice the measured need), x12 when the companion runs, never below the simulator's default.
RunResult nominal_run(const design::PrescribedTimeDesign& d, unsigned seed) {
  ClosedLoopSpec spec;
  spec.design = d;
  spec.controller.kind = control::ControllerKind::ct;
  spec.horizon = 1.5 * d.T;
  spec.output.sample_period = d.T / 20.0;
  spec.output.final_window = 0.1 * d.T;
  spec.output.keep_samples = false;
  const bool estimate = d.rotation_rate <= kEstimatedUpToRotation;
  spec.integrator.error_estimate = estimate;
  spec.integrator.max_steps =
      std::max(kDefaultStepLimit,
               static_cast<long>((estimate ? 12000.0 : 1000.0) * d.rotation_rate));
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Vector x0(d.A.rows());
  for (Eigen::Index i = 0; i < x0.size(); ++i) x0(i) = g(rng);
  return simulate_run(spec, x0, seed);
}

struct FamilyOutcome {
  int certified = 0, settled_at_T = 0, known_run_failures = 0;
  double worst_settling_error = 0;  // max |t_s - T| / T over the certified designs
  double worst_estimate = 0;        // max settling_time_error_estimate / T where computed
};

// design -> certificate (incl. the simulator's coordinates) -> run. Every certified design must
// be accepted by the simulator and settle at T; a design that is not certified must say so by
// naming a failing check.
// Settling-time tolerance of a certified design, per design and run: the run's
// settling_time_error_estimate, i.e. settling_rate_error_integrated x T (the exact solution of
// the integrated matrices settles within T (1 +- rate error), certificate.hpp) + the integration
// error of t_s measured against the companion run + the arrival extrapolation
// (settling_error_estimate.hpp). A fixed tolerance would be either loose for the well-conditioned
// designs (rate errors ~1e-14) or wrong for those near the certificate's 1e-9.
// Without the estimate (rotation above kEstimatedUpToRotation): the certificate's own bound, rate
// error <= 1e-9 so |t_s - T| <= 1e-9 T for the exact solution, which leaves ~10x the integration
// errors measured with the estimate on the other designs (<= 9e-11 T, pair 10 at 93 rad per T).
constexpr double kRateToleranceOnly = 1e-9;
// Certified designs whose nominal run the simulator cannot finish yet: none (pair 13, rate 580 rad
// per T, needed 3.2e5 steps; the fast-mode plant, 3.4e4 rad per T at c = T, is now designed at a
// smaller time scale, see PrescribedTimeDesign::rotation_rate). Listed by name if any reappear,
// and the test requires that they still fail, so that the list can only shrink.
bool known_run_failure(const std::string&) { return false; }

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
    const double err = std::abs(r.settling_time - d.T);
    out.worst_settling_error = std::max(out.worst_settling_error, err / d.T);
    std::printf("    rotation %.1f rad per T, steps %ld: |t_s - T| = %.2e T, estimate %.2e T\n",
                d.rotation_rate, r.steps, err / d.T, r.settling_time_error_estimate / d.T);
    double bound = kRateToleranceOnly * d.T;
    if (d.rotation_rate <= kEstimatedUpToRotation) {
      // An infinite estimate (companion run not settled) would make the bound vacuous.
      EXPECT_TRUE(std::isfinite(r.settling_time_error_estimate));
      bound = r.settling_time_error_estimate;
      out.worst_estimate = std::max(out.worst_estimate, bound / d.T);
    }
    EXPECT_LE(err, bound) << "t_s = " << r.settling_time << ", T = " << d.T;
    if (std::isfinite(bound) && err <= bound) ++out.settled_at_T;
  }
  return out;
}

// How many of the 24 pairs ptsim certifies (measured; see README, "ptsim design"): all, since the
// design is refined and exported in the simulator's coordinates xi. The nine pairs that failed
// with the pair exported in x (cond P_T 3e8..4e17 there, 1e2..6e6 in xi), rate error in xi now /
// before (in x): pair 1 1.4e-12 / 18, 5 2.2e-13 / inf, 6 1.6e-13 / 2.7e-4, 7 2.8e-14 / 4.6e-8,
// 8 3.1e-12 / 5.8e2, 9 2.5e-15 / 2.0e-6, 12 2.8e-10 / 1.7e5, 18 1.1e-14 / 2.0e-6,
// 20 2.5e-14 / 3.6e-4.
constexpr int kFamilyCertifiedAtLeast = 24;

TEST(CertifiedDesigns, RandomFamilySettlesAtT) {
  const auto out = check_cases(testing::random_plant_family());
  std::printf("random family: %d of %d certified, worst |t_s - T| %.2e T, worst estimate %.2e T\n",
              out.certified, testing::kFamilySize, out.worst_settling_error, out.worst_estimate);
  EXPECT_EQ(out.settled_at_T + out.known_run_failures, out.certified);
  EXPECT_GE(out.certified, kFamilyCertifiedAtLeast);
}

constexpr int kChainsAndFastModeCertifiedAtLeast = 10;

TEST(CertifiedDesigns, IntegratorChainsAndFastModeSettleAtT) {
  std::vector<testing::PlantCase> cases;
  for (int n = 2; n <= 10; ++n) cases.push_back(testing::integrator_chain(n, 1.0));
  cases.push_back(testing::fast_mode_plant());
  const auto out = check_cases(cases);
  std::printf("chains n = 2..10 and fast mode: %d of %zu certified, worst |t_s - T| %.2e T, "
              "worst estimate %.2e T\n",
              out.certified, cases.size(), out.worst_settling_error, out.worst_estimate);
  EXPECT_EQ(out.settled_at_T + out.known_run_failures, out.certified);
  // Measured: all ten are certified; n = 10 (designed at c = 8 T, cond P_T 1.2e8 in xi, 340 rad
  // per T, ~5e4 steps) has a rate error of 2.9e-11 with P_T rounded for the settling rate
  // (design/lyapunov_rounding.hpp; 3.1e-9 with P_T rounded to nearest) and settles within
  // 5.5e-12 T.
  EXPECT_GE(out.certified, kChainsAndFastModeCertifiedAtLeast);
}

}  // namespace
}  // namespace ptsim::simulation
