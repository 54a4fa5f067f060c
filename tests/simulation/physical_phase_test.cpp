// Tests of the physical-time phase of the delay-free simulator (simulator.hpp, "Phases"): the
// runs that the polar formulation could not finish, against independent ground truths.
#include <gtest/gtest.h>

#include <cmath>

#include <unsupported/Eigen/MatrixFunctions>

#include "design/paper_example.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

ClosedLoopSpec oscillator_spec(control::ControllerKind kind, double horizon) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.controller.kind = kind;
  spec.horizon = horizon;
  spec.output.sample_period = 0.5;
  spec.output.final_window = 0.5;
  spec.output.epsilons = {1e-3, 1e-6, 1e-9, 1e-12};
  return spec;
}

// u_lin = (K0 + K_T) x is linear: x(t) = exp((A + B (K0 + K_T)) t) x0 is the ground truth. The
// loop decays like e^{-1.5 t} (eigenvalues -1.5 +- 1.8i): by t = 40 the state is ~1e-27 ||x0||,
// far beyond r = 1e-3 where the run hands over to physical time. Before, the polar phase needed
// unboundedly many steps for this decay. Tolerance: the relative error of the state grows like
// (number of steps) x rtol, each step contributing a local error ~rtol relative to the state:
// ~3,700 steps x 1e-12 = 4e-9 (measured 5.5e-9 at t = 40); the bound 2e-8 leaves a factor ~4.
// It is relative to ||x(t)||, so it checks the tiny late states too, which the rescaled physical
// coordinates keep to relative accuracy down to 1e-30 ||x0||.
TEST(PhysicalPhase, LinearLawDecaysExponentiallyWithoutAStepCap) {
  auto spec = oscillator_spec(control::ControllerKind::lin, 40.0);
  Simulator sim(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  const RunResult res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LT(res.steps, spec.integrator.max_steps / 20);
  const auto& d = spec.design;
  const Matrix closed = d.A + d.B * (d.K0 + d.KT);
  double worst = 0.0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    const Vector exact = (closed * res.t[k]).exp() * x0;
    worst = std::max(worst, (res.x.col(k) - exact).norm() / exact.norm());
  }
  EXPECT_LT(worst, 2e-8);
  EXPECT_LE(res.final_residual, 1e-12 * x0.norm());
  for (double ts : res.epsilon_settling_times) EXPECT_TRUE(std::isfinite(ts));
  // The epsilon-settling times are increasing in 1/eps, as r decays monotonically late in the run.
  for (std::size_t j = 1; j < res.epsilon_settling_times.size(); ++j)
    EXPECT_GT(res.epsilon_settling_times[j], res.epsilon_settling_times[j - 1]);
}

// The time-varying baseline at its default freeze (1e-6 T before T): its gain grows like
// 1/(T - t) and is frozen at ~1e6 times its initial value, after which the loop decays at a rate
// ~1e6/T. The run reaches the horizon (before, it stopped at the step limit), with a residual at
// rounding level: the frozen loop contracts by e^{-1e6 (t - T)}, so by the final window
// [1.5, 2] nothing of the state is left (ground truth: the decay rate of the frozen loop).
TEST(PhysicalPhase, TimeVaryingBaselineAtTheDefaultFreezeReachesTheHorizon) {
  auto spec = oscillator_spec(control::ControllerKind::tv, 2.0);
  ASSERT_EQ(spec.controller.tv_freeze_fraction, 1e-6);
  Simulator sim(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  const RunResult res = sim.run(x0, 1);
  EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LT(res.steps, spec.integrator.max_steps);
  EXPECT_LT(res.final_residual, 1e-30 * x0.norm());
  ASSERT_EQ(res.t.size(), 5);
  EXPECT_EQ(res.t[4], 2.0);
}

}  // namespace
}  // namespace ptsim::simulation
