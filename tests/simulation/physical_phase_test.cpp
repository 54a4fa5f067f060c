// Tests of the physical-time phase of the delay-free simulator (simulator.hpp, "Phases"): the
// runs that the polar formulation could not finish, against independent ground truths.
#include <gtest/gtest.h>

#include <cmath>

#include <unsupported/Eigen/MatrixFunctions>

#include "design/paper_example.hpp"
#include "simulation/seeds.hpp"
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
  EXPECT_LT(res.steps, sim.spec().integrator.max_steps / 20);  // the default limit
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
  EXPECT_LT(res.steps, sim.spec().integrator.max_steps);  // the default limit
  EXPECT_LT(res.final_residual, 1e-30 * x0.norm());
  ASSERT_EQ(res.t.size(), 5);
  EXPECT_EQ(res.t[4], 2.0);
}

// Held noise of amplitude 1e-4 and period 1e-4 on the paper's oscillator: 11,000 held values up
// to the horizon 1.1. Once every restart of the polar phase cost ~21 steps and the run met the
// 200,000-step cap at t = 0.96; with CVODE's Adams method keeping the step size it completed
// at 20.9 steps per held value (229,651 for ct, 231,751 for fxt: each restart rebuilt the
// order). With the one-step method of held-noise runs (simulator.hpp, "Phases") it costs 12,478
// (ct) and 21,542 (fxt) steps. The bound is the budget of noisy runs, 2,000 + 20 per held value
// (bench/README.md, "Noisy runs against the step budget").
TEST(PhysicalPhase, NoiseHeldForShortPeriodsCompletesWithinItsStepBudget) {
  for (auto kind : {control::ControllerKind::ct, control::ControllerKind::fxt}) {
    auto spec = oscillator_spec(kind, 1.1);
    spec.noise.signal.kind = plant::SignalKind::random;
    spec.noise.signal.amplitude = Vector::Constant(2, 1e-4);
    spec.noise.signal.period = 1e-4;
    spec.integrator.max_steps = 400000;
    Simulator sim(spec);
    Vector x0(2);
    x0 << 0.2, 0.0;
    const RunResult res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
    const double held_values = spec.horizon / spec.noise.signal.period;
    EXPECT_LT(res.steps, 2000 + 20 * held_values) << control::to_string(kind);
  }
}

// The fast regime after T (physical_closed_loop.hpp, "The centre"): noise 1e-6 held 1e-2 and
// ||x0|| = 26.7, a run of the smoke robustness study (scenarios/robustness_study_smoke.yaml,
// rtol 1e-9, cap 50,000 steps) that hit its cap at t = 1.011 before: x_hat is held at rest
// points of homogeneous size ~5e-9, where coordinates centred on x = 0 collapsed the step to
// ~1e-12. Centred on x_hat = 0 it reaches the horizon (measured 27,825 steps for ct and for fxt,
// whose c = max{||x0||, 1} is ||x0|| here, with Adams through each transient and one step for
// each rest point, rest_point.hpp; 46,314 with the earlier switch to BDF). The residual over the final window stays at the size of the orbits around
// x_hat = 0 that the noise excites: far below ||x0||; the bound 0.01 ||x0|| is above the smoke study's largest such residual in
// these cells (0.07 for ||x0|| = 26.7, 0.003 ||x0||).
TEST(PhysicalPhase, FastRegimeAfterTUnderSmallNoiseReachesTheHorizon) {
  for (auto kind : {control::ControllerKind::ct, control::ControllerKind::fxt}) {
    auto spec = oscillator_spec(kind, 1.5);
    spec.integrator.rtol = 1e-9;
    spec.integrator.max_steps = 50000;
    spec.output.final_window = 0.25;
    spec.noise.signal.kind = plant::SignalKind::random;
    spec.noise.signal.amplitude = Vector::Constant(2, 1e-6);
    spec.noise.signal.period = 0.01;
    Simulator sim(spec);
    Vector x0(2);
    x0 << 3.22383649, 26.54270755;
    const RunResult res = sim.run(x0, 10190374291703683819ull);
    ASSERT_EQ(res.status, RunStatus::not_settled) << control::to_string(kind) << ": " << res.message;
    EXPECT_LT(res.final_residual, 0.01 * x0.norm()) << control::to_string(kind);
  }
}

// The robustness study's oscillator (scenarios/robustness_study.yaml, cell 5: u_ct, matched
// q2 = B sin 5t, noise 1e-4 held 1e-2, rtol 1e-9, horizon 1.5; its run 5907, ||x0|| = 65.6). The
// jump of the held noise at T took the hand-over test (after T also in the state's homogeneous
// scale, PolarClosedLoop::handover_function) from 0.37 to -0.38 at once; a root function that
// starts a segment below zero is never reported, so the polar phase, centred on x = 0, went on
// while the law is singular at x_hat = 0 and chattered at x_hat_1 ~ 0 (steps ~4e-8) up to the
// 200,000-step limit at t = 1.0049. The test at a jump now sees the value held from there on
// (Simulator::Run::polar_events): the run hands over at T and reaches the horizon in 13,907 steps
// (main, in the polar phase to the horizon: 14,129). The cap 50,000 is the smoke study's (the
// budget 2,000 + 20 per held value does not apply: the sinusoid leaves no rest point). The
// residual over the final window is that of the orbits about x_hat = 0 that the noise excites
// (the noiseless run settles): 0.142 = 2.2e-3 ||x0||, below 0.01 ||x0|| as in the test above;
// main's polar-only run, another formulation after T, gave 0.1420578 against 0.1420598 here.
TEST(PhysicalPhase, JumpOfTheHeldNoiseAtTheHandOverReachesTheHorizon) {
  auto spec = oscillator_spec(control::ControllerKind::ct, 1.5);
  spec.integrator.rtol = 1e-9;
  spec.integrator.max_steps = 50000;
  spec.output.final_window = 0.25;
  spec.output.epsilons = {1e-2, 1e-4, 1e-6};  // the study's: their crossings end polar steps
  spec.disturbance.matched = true;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(1, 1.0);
  spec.disturbance.signal.frequency = 5.0;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(2, 1e-4);
  spec.noise.signal.period = 0.01;
  Vector x0(2);
  x0 << 12.192018337656814, 64.42060496523538;
  const RunResult res = Simulator(spec).run(x0, 3606054370660791508ull);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LT(res.final_residual, 0.01 * x0.norm());
}

// Fidelity of a noisy run against an independent reference: u_lin = (K0 + K_T) x_hat is linear,
// so between the jumps of the held noise the loop x' = A_cl x + B K q1_k (A_cl = A + B K,
// K = K0 + K_T) has the exact solution of the zero-order-hold pair of [[A_cl, B K], [0, 0]] h.
// The reference rebuilds the run's noise sequence from its seed (seeds.hpp) and steps it hold
// by hold with that matrix exponential, no integrator involved. The run goes through the polar
// phase, the hand-over and the measurement-centred physical phase. Tolerance 1e-7 ||x0||: the
// error of the run is its integration error, ~rtol per step relative to the state over ~5,000
// steps (~5e-9 ||x0||; measured 1.6e-9 ||x0||), plus the exponential's own rounding over 200
// holds (~1e-13).
TEST(PhysicalPhase, NoisyLinearRunAgreesWithTheExactHeldNoiseReference) {
  auto spec = oscillator_spec(control::ControllerKind::lin, 2.0);
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(2, 1e-2);
  spec.noise.signal.period = 0.01;
  spec.output.sample_period = 0.01;
  Simulator sim(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  const std::uint64_t seed = 5;
  const RunResult res = sim.run(x0, seed);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), 2);
  q1.prepare(spec.horizon);
  const auto& d = spec.design;
  const Matrix K = d.K0 + d.KT;
  Matrix M = Matrix::Zero(4, 4);
  M.topLeftCorner(2, 2) = d.A + d.B * K;
  M.topRightCorner(2, 2) = d.B * K;
  const Eigen::Matrix4d E = (M * spec.noise.signal.period).exp();
  Eigen::Vector2d x = x0, q;
  Eigen::Vector4d z;
  double worst = 0.0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    ASSERT_NEAR(res.t[k], 0.01 * static_cast<double>(k), 1e-12);
    worst = std::max(worst, (res.x.col(k) - Vector(x)).norm());
    q1.value(res.t[k], q);  // the value held on [t_k, t_k + h)
    z << x, q;
    x = (E * z).head<2>();
  }
  EXPECT_LT(worst, 1e-7 * x0.norm());
}

}  // namespace
}  // namespace ptsim::simulation
