// Regressions of the broad audit of 2026-12-24 (tools/plant_audit.py: the plant library x pt, ct,
// fxt, lin, tv x nominal, delay with predictor, noise, matched and unmatched disturbance x T in
// {1e-2, 1, 100}): each test is one failure it found, fixed.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "design/prescribed_time_design.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

// The cart-pole (scenarios/plant_cart_pole.yaml) under the delayed predictor loop with T = 100,
// tau = T / 4 = 25, tv: the pole's unstable mode lambda = sqrt(21.582) = 4.6457 / s grows by
// e^{lambda tau} = 2e50 before the first control arrives, so the predictor's u (max|u| 3.8e51)
// cancels terms of that size in x' = A x + B u(t - tau); their rounding, ~eps 1e51 ~ 1e35, grows
// again at e^{lambda t} and passes DBL_MAX after ln(1.8e308 / 1e35) / lambda ~ 135 s, i.e. at
// t ~ 150 (from the arrival of the predictor at t ~ 100 + tau). Before, the run ended
// `not_settled` with inf in x from t = 153 on (721 samples; lin: CV_CONV_FAILURE at t = 154 after
// 14 such samples). Now the plant stops where x leaves double precision, with a failure that
// says so, and every sample written is finite.
TEST(AuditRegression, DelayedUnstablePlantBeyondDoublePrecisionFailsClearly) {
  Matrix A(4, 4), B(4, 1);
  A << 0, 1, 0, 0, 0, 0, -0.981, 0, 0, 0, 0, 1, 0, 0, 21.582, 0;
  B << 0, 1, 0, -2;
  for (auto kind : {control::ControllerKind::tv, control::ControllerKind::lin}) {
    SCOPED_TRACE(kind == control::ControllerKind::tv ? "tv" : "lin");
    ClosedLoopSpec spec;
    spec.design = design::design_prescribed_time(A, B, 100.0);
    spec.controller.kind = kind;
    spec.delay.tau = 25.0;
    spec.horizon = 225.0;
    spec.output.sample_period = 0.1;
    spec.integrator.error_estimate = false;
    Vector x0(4);
    x0 << 0.1, 0, 0.2, 0;
    const RunResult res = make_simulator(spec)->run(x0, 1);
    EXPECT_EQ(res.status, RunStatus::solver_failure);
    EXPECT_NE(res.message.find("left double precision"), std::string::npos) << res.message;
    EXPECT_TRUE(res.x.allFinite());
    // Where: the estimate above, ~150 (measured 152.95 for both laws).
    ASSERT_GT(res.t.size(), 0);
    EXPECT_GT(res.t[res.t.size() - 1], 140.0);
    EXPECT_LT(res.t[res.t.size() - 1], 170.0);
  }
}

}  // namespace
}  // namespace ptsim::simulation
