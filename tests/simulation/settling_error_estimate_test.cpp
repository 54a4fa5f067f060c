// Tests of the settling time's error estimate (simulation/settling_error_estimate.hpp).
// Ground truth: the closed form of the nominal loop, t_s = T exactly for every x0 (Theorem
// thm:PT_hom_control), for the matrices the simulator integrates up to their settling-rate error
// (certificate.hpp), which the test records and which is below 1e-13 T for every plant here.
#include "simulation/settling_error_estimate.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "../design/random_plant_family.hpp"
#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;
using testing::PlantCase;

// Plants of n = 2..6, m = 1..3, T = 0.5..10.
std::vector<PlantCase> plants() {
  std::vector<PlantCase> out;
  out.push_back(testing::integrator_chain(3, 2.0));  // triple integrator
  {
    PlantCase c;  // three double integrators (rigid-body attitude, small angles)
    c.A = Matrix::Zero(6, 6);
    c.B = Matrix::Zero(6, 3);
    for (int i = 0; i < 3; ++i) {
      c.A(2 * i, 2 * i + 1) = 1.0;
      c.B(2 * i + 1, i) = 1.0;
    }
    c.T = 10.0;
    c.name = "attitude n = 6, m = 3";
    out.push_back(c);
  }
  {
    PlantCase c;  // two double integrators coupled by a spring
    c.A = (Matrix(4, 4) << 0, 1, 0, 0, -1, 0, 1, 0, 0, 0, 0, 1, 1, 0, -1, 0).finished();
    c.B = (Matrix(4, 2) << 0, 0, 1, 0, 0, 0, 0, 1).finished();
    c.T = 5.0;
    c.name = "coupled double integrators n = 4, m = 2";
    out.push_back(c);
  }
  {
    PlantCase c;  // cart-pole linearised about the upright position
    c.A = (Matrix(4, 4) << 0, 1, 0, 0, 0, 0, -0.98, 0, 0, 0, 0, 1, 0, 0, 21.56, 0).finished();
    c.B = (Matrix(4, 1) << 0, 1, 0, -2).finished();
    c.T = 3.0;
    c.name = "cart-pole n = 4";
    out.push_back(c);
  }
  // The first two random pairs of the family with n <= 6 and T in [0.5, 10].
  int taken = 0;
  for (const auto& c : testing::random_plant_family())
    if (c.A.rows() <= 6 && c.T >= 0.5 && taken < 2) {
      out.push_back(c);
      ++taken;
    }
  return out;
}

// The statement of settling_error_estimate.hpp on nominal runs: over the plants above and the
// paper's oscillator, x0 of norm 1e-3 and 1e3 and rtol 1e-6, 1e-10, 1e-13 (atol = rtol / 10),
// the estimate bounds |t_s - T| in >= 95 % of the runs, and is at most max(100 |t_s - T|,
// |t_s - T| + 1e-13 T) in >= 90 % of them (1e-13 T: the resolution of t near T is a few ulp of
// T, and the arrival extrapolation alone is T eps_a = 1e-12 T; an estimate cannot be sharper
// than what it adds).
TEST(SettlingErrorEstimate, BoundsTheTrueErrorOnNominalRunsAndIsNotFarAboveIt) {
  std::vector<PlantCase> cases = plants();
  std::vector<design::PrescribedTimeDesign> designs;
  for (const auto& c : cases) designs.push_back(design::design_prescribed_time(c.A, c.B, c.T));
  designs.push_back(design::paper_oscillator_design(1.0));
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  int runs = 0, bounded = 0, tight = 0;
  for (const auto& d : designs) {
    const double rate_error = integrated_settling_rate_error(d);
    EXPECT_LE(rate_error, 1e-13) << "design residual of T = " << d.T;
    for (double rtol : {1e-6, 1e-10, 1e-13}) {
      ClosedLoopSpec spec;
      spec.design = d;
      spec.controller.kind = control::ControllerKind::ct;
      spec.horizon = 1.5 * d.T;
      spec.output.final_window = 0.1 * d.T;
      spec.output.keep_samples = false;
      spec.integrator.rtol = rtol;
      spec.integrator.atol = rtol / 10;
      spec.integrator.error_estimate = true;
      // The fixed frame: the integration error whose estimate this measures. In the rotating
      // frame (rotating_frame.hpp) a nominal run's integration error is ~1e-16 T and the estimate
      // is the arrival extrapolation's bound T eps_a = 1e-12 T: it bounds, but is not within 100x.
      spec.integrator.frame = IntegrationFrame::fixed;
      const auto sim = make_simulator(spec);
      for (double magnitude : {1e-3, 1e3}) {
        Vector x0(d.A.rows());
        for (Eigen::Index i = 0; i < x0.size(); ++i) x0[i] = g(rng);
        x0 *= magnitude / x0.norm();
        const RunResult r = sim->run(x0, 1);
        ASSERT_EQ(r.status, RunStatus::settled) << r.message;
        const double error = std::abs(r.settling_time - d.T);
        const double estimate = r.settling_time_error_estimate;
        ASSERT_TRUE(std::isfinite(estimate));
        ++runs;
        if (estimate >= error) ++bounded;
        if (estimate <= std::max(100 * error, error + 1e-13 * d.T)) ++tight;
        std::printf("n = %ld  T = %-5g rtol = %.0e  |x0| = %.0e  |t_s - T|/T = %.2e  estimate/T = %.2e\n",
                    static_cast<long>(d.A.rows()), d.T, rtol, magnitude, error / d.T,
                    estimate / d.T);
      }
    }
  }
  EXPECT_GE(bounded, 0.95 * runs) << bounded << " of " << runs << " bounded";
  EXPECT_GE(tight, 0.90 * runs) << tight << " of " << runs << " within 100x (or 1e-13 T)";
}

// Its parts: the estimate is at least the arrival extrapolation plus the design term, and the
// companion's tolerances are the run's / 100 (floored at 1e-15).
TEST(SettlingErrorEstimate, CompanionTolerancesAndParts) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.integrator.rtol = 1e-10;
  spec.integrator.atol = 1e-11;
  spec.integrator.error_estimate = true;
  const ClosedLoopSpec c = companion_spec(spec);
  EXPECT_DOUBLE_EQ(c.integrator.rtol, 1e-12);
  EXPECT_DOUBLE_EQ(c.integrator.atol, 1e-13);
  EXPECT_FALSE(c.output.keep_samples);
  EXPECT_FALSE(c.integrator.error_estimate.value_or(true));
  spec.integrator.rtol = 1e-14;
  EXPECT_DOUBLE_EQ(companion_spec(spec).integrator.rtol, kMinCompanionRtol);

  RunResult run, companion;
  run.status = companion.status = RunStatus::settled;
  run.settling_time = 1.0 + 3e-10;
  companion.settling_time = 1.0 + 1e-10;
  run.settling_time_error_bound = 1e-12;
  const double delta = run.settling_time - companion.settling_time;  // 2e-10 up to rounding
  EXPECT_DOUBLE_EQ(settling_time_error_estimate(run, companion, 5e-14),
                   kCompanionSafety * delta + 1e-12 + 5e-14);
  companion.status = RunStatus::not_settled;  // nothing to compare with: unknown
  EXPECT_EQ(settling_time_error_estimate(run, companion, 0), std::numeric_limits<double>::infinity());
  run.status = RunStatus::not_settled;
  EXPECT_TRUE(std::isnan(settling_time_error_estimate(run, companion, 0)));
}

// Not settled by the horizon: NaN; off: NaN, and the run itself is bitwise the same.
TEST(SettlingErrorEstimate, NaNWhenNotSettledOrOffAndTheRunIsUnchanged) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.output.keep_samples = false;
  Vector x0(2);
  x0 << 0.2, 0;
  spec.integrator.error_estimate = false;
  const RunResult off = make_simulator(spec)->run(x0, 1);
  spec.integrator.error_estimate = true;
  const RunResult on = make_simulator(spec)->run(x0, 1);
  EXPECT_TRUE(std::isnan(off.settling_time_error_estimate));
  EXPECT_TRUE(std::isfinite(on.settling_time_error_estimate));
  EXPECT_EQ(on.settling_time, off.settling_time);
  EXPECT_EQ(on.steps, off.steps);
  spec.horizon = 0.5;
  spec.output.final_window = 0.1;
  const RunResult early = make_simulator(spec)->run(x0, 1);
  EXPECT_EQ(early.status, RunStatus::not_settled);
  EXPECT_TRUE(std::isnan(early.settling_time_error_estimate));
}

}  // namespace
}  // namespace ptsim::simulation
