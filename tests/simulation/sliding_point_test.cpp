// A fully actuated plant (m = n) under held measurement noise: x_hat = 0 is a Filippov sliding
// point of every held value (simulator.cpp, Run::slides_until). Found by tools/plant_audit.py
// --random-plants 20 --seed 1 (rand08_stiff_mimo, n = m = 3: pt / ct / fxt under noise 1e-6
// ||x0|| held 1e-2 T stopped at the step limit at t = 1.00213); here the smallest such plant.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <vector>

#include "design/prescribed_time_design.hpp"
#include "noise_reference.hpp"
#include "simulation/seeds.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

// The oscillator x' = A x + u with u in R^2 (B = I), T = 1, x0 = (0.6, 0.8), noise 1e-6 ||x0||
// held 1e-2 T, horizon 1.2 T. With m = n, G_d = I and A0 = A + B K0 = 0 (eq. hom_A0), so between
// jumps x_hat = x + q1_k obeys x_hat' = B u_h(x_hat) + p_k, p_k = -A q1_k, where u_h is the
// homogeneous part of the law (degree 0: bounded, discontinuous at 0) and the nominal loop has
// d||x_hat||_P / dt = -c / T exactly (Theorem 1, c = ||x0||_P). Closed form after the arrival:
// d||x_hat||_P / dt <= -c / T + ||p_k||_P (Cauchy-Schwarz in the P_T metric), so x_hat reaches 0
// within t_a = ||x_hat(t_k)||_P / (c / T - ||p_k||_P) of the jump t_k and, u_eq = -B^{-1} p_k
// lying inside U0 (||p_k|| ~ 1e-6 against c ~ 1), stays there: x = -q1_k until the next jump.
// Before: 200,000 steps, stopped at t = 0.999999 (the integrator chattered across x_hat = 0; the
// physical-time reference of noise_reference.hpp does the same: its step cap at t = 0.999999).
TEST(SlidingPoint, FullyActuatedPlantUnderNoiseHoldsTheMeasurementAtZero) {
  const Matrix A = (Matrix(2, 2) << 0, 1, -1, 0).finished();
  const Matrix B = Matrix::Identity(2, 2);
  const Vector x0 = (Vector(2) << 0.6, 0.8).finished();
  for (auto kind : {control::ControllerKind::ct, control::ControllerKind::fxt}) {
    SCOPED_TRACE(kind == control::ControllerKind::ct ? "ct" : "fxt");
    ClosedLoopSpec spec;
    spec.design = design::design_prescribed_time(A, B, 1.0);
    spec.controller.kind = kind;
    spec.horizon = 1.2;
    spec.noise.signal.kind = plant::SignalKind::random;
    spec.noise.signal.amplitude = Vector::Constant(2, 1e-6 * x0.norm());
    spec.noise.signal.period = 1e-2;
    spec.output.sampling = OutputSampling::uniform;
    spec.output.sample_period = 1e-3;
    spec.integrator.error_estimate = false;
    const std::uint64_t seed = 1;
    const RunResult res = make_simulator(spec)->run(x0, seed);
    ASSERT_NE(res.status, RunStatus::solver_failure) << res.message;
    // Issue 12 item 2's budget over this horizon: 2,000 + 20 per held value (120).
    EXPECT_LE(res.steps, 2000 + 20 * 120);

    plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), 2);
    q1.prepare(spec.horizon);
    const Matrix& P = spec.design.PT;
    auto norm_P = [&](const Vector& v) { return std::sqrt(v.dot(P * v)); };
    const double c = std::max(norm_P(x0), kind == control::ControllerKind::fxt ? 1.0 : 0.0);
    const auto& t = res.t;
    const Matrix& x = res.x;  // n x samples
    // Before the first arrival (t <= 0.99 T) against the physical-time reference (BDF in t in
    // the plant's coordinates, a restart at every jump; issue 12 item 3's bound 1e-7 ||x0||).
    std::vector<double> early;
    for (Eigen::Index k = 0; k < t.size() && t[k] <= 0.99; ++k) early.push_back(t[k]);
    const Eigen::VectorXd times = Eigen::Map<const Eigen::VectorXd>(early.data(),
                                                                   static_cast<Eigen::Index>(early.size()));
    const testing::Reference ref = testing::reference_run(
        spec, x0, seed, times, 1e-2 * spec.integrator.rtol, 1e-4 * spec.integrator.atol,
        std::numeric_limits<double>::quiet_NaN());
    ASSERT_TRUE(ref.ok) << ref.failure;
    double worst_early = 0;
    for (Eigen::Index k = 0; k < times.size(); ++k)
      worst_early = std::max(worst_early, (x.col(k) - ref.x.col(k)).norm());
    EXPECT_LE(worst_early, 1e-7 * x0.norm());
    // After T: in every held value from t_k >= 1.01 T, x = -q1_k at the samples later than the
    // arrival bound t_a (rounding: |Phi Phi^-1 q1| ~ 1e-22; the transient before t_a is not
    // checked here).
    const double h = spec.noise.signal.period;
    Vector q(2), q_before(2), x_at_jump(2);
    int checked = 0;
    double worst_late = 0;
    for (int j = 101; (j + 1) * h <= spec.horizon + 1e-12; ++j) {
      const double tk = j * h;
      q1.value(tk + 0.5 * h, q);
      Eigen::Index k0 = 0;
      while (k0 < t.size() && t[k0] < tk - 1e-12) ++k0;
      ASSERT_LT(k0, t.size());
      x_at_jump = x.col(k0);
      if (j > 101) {  // x is continuous across the jump: the last held value's -q1
        q1.value(tk - 0.5 * h, q_before);
        worst_late = std::max(worst_late, (x_at_jump + q_before).norm());
        ++checked;
      }
      const double bound = norm_P(x_at_jump + q) / (c - norm_P(A * q));
      for (Eigen::Index k = k0; k < t.size() && t[k] < tk + h - 1e-12; ++k) {
        if (t[k] < tk + bound) continue;
        worst_late = std::max(worst_late, (x.col(k) + q).norm());
        ++checked;
      }
    }
    std::printf("[ sliding  ] steps %ld, before 0.99 T: %.2e ||x0|| (reference %ld steps); after: "
                "%.2e ||x0|| at %d samples\n",
                res.steps, worst_early / x0.norm(), ref.steps, worst_late / x0.norm(), checked);
    EXPECT_GE(checked, 180);  // 20 held values x 10 samples, less those before t_a (measured 189)
    EXPECT_LE(worst_late, 1e-12 * x0.norm());
  }
}

}  // namespace
}  // namespace ptsim::simulation
