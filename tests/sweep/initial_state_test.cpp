// Initial-state sampling: directions on the unit sphere of the chosen norm (exactly unit up to
// rounding), uniformly distributed (mean near 0, second moments 1/n, angle KS test for n = 2),
// magnitudes log-uniform (KS test) or fixed, lists cycled, and every draw a function of the seed.
#include "sweep/initial_state.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "design/paper_example.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::sweep {
namespace {

constexpr int kSamples = 20000;
// Kolmogorov-Smirnov: P(sqrt(N) D_N > 1.95) ~ 0.001 for N this large (Kolmogorov's
// distribution); the draws are deterministic (fixed seeds), so the test passes or fails for good.
const double kKsBound = 1.95 / std::sqrt(static_cast<double>(kSamples));

double ks_uniform(std::vector<double> u) {  // sup |F_N - F| against U(0, 1)
  std::sort(u.begin(), u.end());
  double d = 0;
  const double N = static_cast<double>(u.size());
  for (std::size_t k = 0; k < u.size(); ++k)
    d = std::max({d, (k + 1) / N - u[k], u[k] - k / N});
  return d;
}

math::Matrix identity2() { return math::Matrix::Identity(2, 2); }

TEST(SplitMix64, UniformIsInTheUnitIntervalAndNormalHasUnitVariance) {
  SplitMix64 rng(7);
  double mean = 0, var = 0;
  for (int k = 0; k < kSamples; ++k) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    const double z = rng.normal();
    mean += z / kSamples;
    var += z * z / kSamples;
  }
  // Standard errors: 1/sqrt(N) = 0.007 (mean), sqrt(2/N) = 0.01 (variance); 5 sigma.
  EXPECT_NEAR(mean, 0.0, 0.035);
  EXPECT_NEAR(var, 1.0, 0.05);
}

TEST(InitialStateSampler, EuclideanSphereDirectionsAreUnitAndUniform) {
  InitialStateDistribution d;
  d.magnitude = MagnitudeKind::fixed;
  d.magnitude_min = d.magnitude_max = 1.0;
  const InitialStateSampler s(d, identity2());
  double m0 = 0, m1 = 0, s0 = 0;
  std::vector<double> angles;
  for (int i = 0; i < kSamples; ++i) {
    const math::Vector v = s.sample(simulation::run_seed(1, i), i);
    ASSERT_EQ(v.size(), 2);
    EXPECT_NEAR(v.norm(), 1.0, 4e-16);  // z / ||z||: unit up to rounding (a few ulps)
    m0 += v[0] / kSamples;
    m1 += v[1] / kSamples;
    s0 += v[0] * v[0] / kSamples;
    angles.push_back((std::atan2(v[1], v[0]) + math::kPi) / (2 * math::kPi));
  }
  // Uniform on the circle: E v = 0 (standard error sqrt(1/2 / N) = 0.005), E v_1^2 = 1/2
  // (standard error sqrt(1/8 / N) = 0.0025); 5 standard errors.
  EXPECT_NEAR(m0, 0.0, 0.025);
  EXPECT_NEAR(m1, 0.0, 0.025);
  EXPECT_NEAR(s0, 0.5, 0.0125);
  EXPECT_LT(ks_uniform(angles), kKsBound);
}

TEST(InitialStateSampler, MagnitudesAreLogUniformBetweenTheBounds) {
  InitialStateDistribution d;  // sphere, euclidean, log_uniform
  d.magnitude_min = 1e-2;
  d.magnitude_max = 1e2;
  const InitialStateSampler s(d, identity2());
  std::vector<double> u;
  for (int i = 0; i < kSamples; ++i) {
    const double m = s.sample(simulation::run_seed(3, i), i).norm();
    ASSERT_GE(m, 1e-2 * (1 - 1e-15));
    ASSERT_LE(m, 1e2 * (1 + 1e-15));
    u.push_back((std::log(m) - std::log(1e-2)) / (std::log(1e2) - std::log(1e-2)));
  }
  EXPECT_LT(ks_uniform(u), kKsBound);
}

TEST(InitialStateSampler, PTSphereDirectionsHaveUnitPTNorm) {
  const auto design = design::paper_oscillator_design(1.0);
  InitialStateDistribution d;
  d.norm = DirectionNorm::PT;
  d.magnitude = MagnitudeKind::fixed;
  d.magnitude_min = d.magnitude_max = 3.0;
  const InitialStateSampler s(d, design.PT);
  for (int i = 0; i < 1000; ++i) {
    const math::Vector x = s.sample(simulation::run_seed(5, i), i);
    EXPECT_NEAR(std::sqrt(x.dot(design.PT * x)), 3.0, 3.0 * 1e-15);
    EXPECT_NEAR(s.norm(x), 3.0, 3.0 * 1e-15);
  }
}

TEST(InitialStateSampler, ListDirectionsAreCycledAndNormalised) {
  InitialStateDistribution d;
  d.direction = DirectionKind::list;
  d.directions = {(math::Vector(2) << 2, 0).finished(), (math::Vector(2) << 0, -0.5).finished()};
  d.magnitude = MagnitudeKind::fixed;
  d.magnitude_min = d.magnitude_max = 0.7;
  const InitialStateSampler s(d, identity2());
  EXPECT_EQ(s.sample(123, 0), (math::Vector(2) << 0.7, 0).finished());
  EXPECT_EQ(s.sample(456, 1), (math::Vector(2) << 0, -0.7).finished());
  EXPECT_EQ(s.sample(789, 4), (math::Vector(2) << 0.7, 0).finished());
}

TEST(InitialStateSampler, ADrawDependsOnlyOnTheSeedAndTheIndexInTheCell) {
  InitialStateDistribution d;
  const InitialStateSampler s(d, identity2());
  const math::Vector a = s.sample(99, 3);
  for (int k = 0; k < 10; ++k) s.sample(1000 + k, k);  // other draws in between change nothing
  EXPECT_EQ(s.sample(99, 3), a);
  EXPECT_NE(s.sample(100, 3), a);
}

}  // namespace
}  // namespace ptsim::sweep
