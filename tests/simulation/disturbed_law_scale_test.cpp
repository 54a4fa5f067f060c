// fxt under a disturbance without noise in the fixed frame of the law's scale c = max(||x0||, 1)
// when c / ||x0|| is large (simulator.cpp, kMatchedLawScaleRatio / kUnmatchedLawScaleRatio,
// Run::frame_scale_ratio). The audit's cells integrator_chain_10 / fxt / matched and unmatched at
// T = 100 (tools/plant_audit.py: x0 = e_1, q2 = B 0.1 ||x0|| / T sin(5 t / T), resp.
// 1e-2 ||x0|| / T sin(5 t / T) on every component, horizon 2 T), c / ||x0|| = 1.7e10: in the run's
// scale both stopped at the step limit (200,000 steps at t = 6.45 / 5.28, h_sigma ~1e-15); in the
// law's scale the matched run settles in 49,171 steps and the unmatched one reaches the horizon in
// 44,528 (2026-12-25; 36,240 since this frame keeps Adams at the rest point, below).
// Reference (matched): scipy's DOP853 in physical time on the plant's coordinates with the law
// evaluated in Python (tools/disturbed_reference.py's Law, no engine code), rtol 1e-13, atol
// 1e-60 (rtol 1e-12 agrees to 8.6e-10 absolute, 2e-12 of the scale); the values below are its x at
// t = 3, 6, 9 (t_s = 9.49). Tolerance: 1e-9 of the trajectory's scale max(||x0||, sup ||x||) =
// 407 (the requirement of disturbed_reference_test.cpp); measured 6.4e-9 / 3.4e-9 / 1.3e-9
// absolute, <= 1.6e-11 of it (over all samples up to 0.99 t_s 7.4e-11). The same switch on the
// audit's other matched cells with c / ||x0|| >= 1e3 (DC motor, attitude, oscillator at T = 100)
// lowered their error against that reference from 1.7e-7 / 8.0e-10 / 2.6e-9 to 3.8e-11 /
// 3.9e-11 / 2.6e-11 of the scale. The unmatched run against the same reference: below.
#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "design/prescribed_time_design.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

ClosedLoopSpec chain_disturbed(bool matched) {
  const int n = 10;
  const double T = 100.0;
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1.0;
  B(n - 1, 0) = 1.0;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, T);
  spec.controller.kind = control::ControllerKind::fxt;
  spec.horizon = 2 * T;
  spec.output.sample_period = T / 1000;
  spec.integrator.error_estimate = false;
  spec.disturbance.matched = matched;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(matched ? 1 : n, (matched ? 0.1 : 1e-2) / T);
  spec.disturbance.signal.frequency = 5.0 / T;
  spec.disturbance.signal.phase = 0.0;
  return spec;
}

Vector e1(int n) {
  Vector x = Vector::Zero(n);
  x[0] = 1.0;
  return x;
}

TEST(DisturbedLawScale, TenIntegratorChainFxtUnderMatchedQ2SettlesAndFollowsTheReference) {
  const auto spec = chain_disturbed(true);
  ASSERT_TRUE(spec.design.certificate.valid());
  Simulator sim(spec);
  const auto res = sim.run(e1(10), 1);
  ASSERT_EQ(res.status, RunStatus::settled) << res.message;
  EXPECT_LE(res.steps, 60000);  // measured 49,171 (the step limit 200,000 before)
  struct Sample {
    double t;
    std::vector<double> x;
  };
  const std::vector<Sample> ref = {
      {3.0, {0.6348094021095807, -0.4898100984665182, -0.18877941235680296, 0.7125046541074703,
             0.7199050395891187, -2.975320058793685, -4.402679045093875, 20.419937405656842,
             51.349543960072225, -288.59646228568704}},
      {6.0, {-0.000237253053059439, 0.0007004544899500621, -0.0007862956755745467,
             -0.011035455204929606, 0.10606231633158071, -0.4749005161695653, 0.6844672834409724,
             3.6574601865982013, -15.572129230458946, -1.7600762305924285}},
      {9.0, {4.964508415126371e-12, -9.317613289097801e-11, 9.939435765843407e-10,
             -5.203573746465216e-11, -5.017427096105551e-08, -3.495032129942627e-06,
             2.4588092371684475e-05, 0.0017196113724836026, 0.13945990016262336,
             -16.741637119041894}}};
  double sup = 1.0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) sup = std::max(sup, res.x.col(k).norm());
  EXPECT_GT(sup, 400.0);  // the scale the tolerance is relative to (407)
  for (const Sample& s : ref) {
    const auto k = static_cast<Eigen::Index>(std::lround(s.t / spec.output.sample_period));
    ASSERT_LT(k, res.t.size());
    ASSERT_NEAR(res.t[k], s.t, 1e-9);
    const Vector expected = Eigen::Map<const Vector>(s.x.data(), 10);
    EXPECT_LE((res.x.col(k) - expected).norm(), 1e-9 * sup) << "t = " << s.t;
  }
}

TEST(DisturbedLawScale, TenIntegratorChainFxtUnderUnmatchedQ2ReachesTheHorizon) {
  const auto spec = chain_disturbed(false);
  Simulator sim(spec);
  const auto res = sim.run(e1(10), 1);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;  // q2 outside range(B)
  // Measured 36,240 on Adams throughout (the step limit at t = 5.28 in the run's scale; 44,528
  // while the rest point's switch went to the idle run-scale integrator but restarted this one,
  // 60,188 with BDF from the rest point on: simulator.cpp "Unmatched disturbances near the
  // origin"). The bound 40,000 (10 % over) fails on either of those.
  EXPECT_LE(res.steps, 40000);
  ASSERT_GT(res.t.size(), 0);
  EXPECT_EQ(res.t[res.t.size() - 1], spec.horizon);
  EXPECT_TRUE(res.x.allFinite());
  // Against the same DOP853 reference with q2 = 1e-2 / T sin(5 t / T) on every component (rtol
  // 1e-13, no zero of q2 in (0, 5.2]): measured 2.8e-11 of the scale 407 up to t = 5.2. In the
  // run's scale the engine was 100 % of the scale off there (at t = 3.1) before its step limit.
  const std::vector<std::pair<double, std::vector<double>>> ref = {
      {3.0, {0.6348766570636477, -0.48976694029623535, -0.18878585273855608, 0.7124328034233612,
             0.7198289880972681, -2.975219142408702, -4.402458384286267, 20.419080074865274,
             51.349877808798006, -288.5620083570076}},
      {5.0, {0.009130990869281453, -0.04138653551246724, 0.136574396107663, -0.3028144842025573,
             0.2942123226913197, 0.5834588512243314, -2.503630267344885, 2.9001034655745577,
             14.48952621763051, -54.47070159938275}}};
  double sup = 1.0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) sup = std::max(sup, res.x.col(k).norm());
  EXPECT_GT(sup, 400.0);
  for (const auto& [t, x] : ref) {
    const auto k = static_cast<Eigen::Index>(std::lround(t / spec.output.sample_period));
    ASSERT_NEAR(res.t[k], t, 1e-9);
    EXPECT_LE((res.x.col(k) - Eigen::Map<const Vector>(x.data(), 10)).norm(), 1e-9 * sup) << "t = " << t;
  }
}

}  // namespace
}  // namespace ptsim::simulation
