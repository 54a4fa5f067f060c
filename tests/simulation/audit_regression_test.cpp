// Regressions of the broad audit of 2026-12-24 (tools/plant_audit.py: the plant library x pt, ct,
// fxt, lin, tv x nominal, delay with predictor, noise, matched and unmatched disturbance x T in
// {1e-2, 1, 100}): each test is one failure it found, fixed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include <unsupported/Eigen/MatrixFunctions>

#include "design/prescribed_time_design.hpp"
#include "math/dilation.hpp"
#include "math/homogeneous_norm.hpp"
#include "simulation/seeds.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

// The library's fast-mode plant (scenarios/plant_fast_mode.yaml) and its shipped x0.
struct FastModePlant {
  Matrix A{(Matrix(2, 2) << 7000, 1, -1, 6).finished()};
  Matrix B{(Matrix(2, 1) << 0, 1).finished()};
  Vector x0{(Vector(2) << 1e-3, 1).finished()};
};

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
    // ... and why: the plant's open-loop integration, not the closed loop (delayed_simulator.cpp).
    EXPECT_NE(res.message.find("open-loop"), std::string::npos) << res.message;
    EXPECT_TRUE(res.x.allFinite());
    ASSERT_GT(res.t.size(), 0);
    if (kind == control::ControllerKind::tv) {
      // Since tv's numerical zero (just after T) is the plant's arrival (x = 0 at t_z + tau by the
      // identity, DelayExtremes.TimeVaryingNumericalZeroIsTheDelayedPlantsArrival), x reaches
      // t_z + tau in double precision and the snap's check reports the departure there
      // (||x(t_z + tau-)|| = 3e239 against max ||y|| = 9e52), as for pt / ct / fxt.
      EXPECT_NE(res.message.find("left the identity"), std::string::npos) << res.message;
      continue;
    }
    EXPECT_NE(res.message.find("left double precision"), std::string::npos) << res.message;
    // Where: the estimate above, ~150 (measured 157.5 for both laws; 152.95 while the plant's
    // scale started at ||y0|| = 1.3e50 instead of ||x0||, which left x(tau) wrong).
    EXPECT_GT(res.t[res.t.size() - 1], 140.0);
    EXPECT_LT(res.t[res.t.size() - 1], 170.0);
  }
}

// A known time the polar phase stops at is t_k exactly: the library's stiff plant
// (scenarios/plant_stiff.yaml, method bdf) under u_ct and measurement noise 1e-3 held T / 100 at
// T = 100 (the audit's run: seed 1). At the jump t = 29 the state's tau = 29 / 100 gives tau T = 28.999999999999996, from
// which the next known time was 29 again: a stop root already at zero, never reported, so the
// polar phase ran on past the horizon 200 to the step limit at t = 19,512 (pt: 35,784). The run
// must end at its horizon. The check of its trajectory: where ||x/||x0|| ||_d >= 1 u_ct is
// u_lin = (K0 + K_T) x (eq. PT_hom_control_robust's min{1, .}), and this run stays there after
// its start (the noise, amplified through the actuator's cancelled mode, keeps ||x|| at 2-50);
// u_lin's run is solved exactly by the linear phase (linear_segment_propagator.hpp), a second
// method. Measured: 44,010 steps; ||x_ct - x_lin|| <= 3.1e-6 sup ||x|| at every sample (1e-5
// relative from the first samples on, where r dips below 1 for a moment: the laws differ there),
// so 1e-4 of sup ||x|| separates agreement from a wrong held value (a jump of 1e-3 in the
// measurement moves x by ~1 through the actuator's gain 1000).
TEST(AuditRegression, PolarPhaseStopsAtKnownTimesThatTauTRoundsBelow) {
  Matrix A(3, 3), B(3, 1);
  A << 0, 1, 0, 0, -1, 1, 0, 0, -1000;
  B << 0, 0, 1000;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, 100.0);
  spec.integrator.method = IntegrationMethod::bdf;
  spec.integrator.error_estimate = false;
  spec.horizon = 200.0;
  spec.output.sample_period = 0.1;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(3, 1e-3);
  spec.noise.signal.period = 1.0;
  const Vector x0 = Vector::Unit(3, 0);
  spec.controller.kind = control::ControllerKind::ct;
  const RunResult ct = make_simulator(spec)->run(x0, run_seed(1, 0));
  spec.controller.kind = control::ControllerKind::lin;
  const RunResult lin = make_simulator(spec)->run(x0, run_seed(1, 0));
  ASSERT_EQ(ct.status, RunStatus::not_settled) << ct.message;
  ASSERT_EQ(lin.status, RunStatus::not_settled) << lin.message;
  EXPECT_LT(ct.steps, 100000);
  ASSERT_EQ(ct.t.size(), 2001);
  ASSERT_EQ(lin.t.size(), 2001);
  EXPECT_EQ(ct.t[2000], 200.0);
  double sup = 0.0, error = 0.0;
  for (Eigen::Index k = 0; k < ct.x.cols(); ++k) {
    sup = std::max(sup, lin.x.col(k).norm());
    error = std::max(error, (ct.x.col(k) - lin.x.col(k)).norm());
  }
  EXPECT_LE(error, 1e-4 * sup);
  std::printf("[ stiff plant, T = 100 ] steps %ld, sup ||x|| %.3g, ||x_ct - x_lin|| / sup %.2g\n",
              ct.steps, sup, error / sup);
}

// The switch of an unmatched run's polar phase to BDF (simulator.cpp, stiff_rest_point) waits
// for |d rho/d sigma| < 0.1 under pt, ct and fxt only: tv's polar phase is stiff from its growing
// gain wherever rho does not fall, and needs the switch there. The audit's fast-mode plant
// (scenarios/plant_fast_mode.yaml, x0 = (1e-3, 1)) under tv and q2 = 1e-2 ||x0|| / T sin(5 t / T)
// on every component at T = 0.01 reached the step limit at t = 0.0103 with the rest-point test
// applied to every law, and reaches its horizon with this one (6,380 steps, as before).
TEST(AuditRegression, TimeVaryingBaselineUnderAnUnmatchedQ2KeepsItsBdfSwitch) {
  const FastModePlant plant;
  const Matrix& A = plant.A;
  const Matrix& B = plant.B;
  const Vector& x0 = plant.x0;
  const double T = 0.01;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, T);
  spec.controller.kind = control::ControllerKind::tv;
  spec.horizon = 2 * T;
  spec.output.sample_period = T / 1000;
  spec.output.final_window = T / 10;
  spec.integrator.error_estimate = false;
  spec.disturbance.matched = false;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(2, 1e-2 * x0.norm() / T);
  spec.disturbance.signal.frequency = 5.0 / T;
  const RunResult res = make_simulator(spec)->run(x0, run_seed(1, 0));
  EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LT(res.steps, 20000);
  EXPECT_TRUE(res.x.allFinite());
}

// A right-hand side that fails recoverably inside a Runge-Kutta stage is retried with a smaller
// step (ErkIntegrator::advance, as CVODE retries): ARKODE 6.4's ERKStep ends the step with
// ARK_UNREC_RHSFUNC_ERR instead. The audit's fast-mode plant (scenarios/plant_fast_mode.yaml,
// x0 = (1e-3, 1)) under fxt and measurement noise 1e-3 ||x0|| held T / 100 at T = 1 failed so at
// t = 0.03 (and 25 of the robustness study's 32,000 runs, fxt under noise 1e-4, in the fast
// regime's DOP853 steps). Now the run reaches its horizon. Its trajectory is checked against the
// same run with the fast regime's held values by Dormand-Prince 5(4) (centred_polar_dop853 =
// false), a second method with its own steps and stages. Measured: 60,533 / 82,039 steps,
// sup ||x|| = 116 ||x0|| (the fast mode amplifies the noise), difference 1.1e-9 of it at every
// sample; 1e-8 of sup ||x|| is that with a 10x margin and far below what one wrong held value
// would do (a held value of 1e-3 ||x0|| moves x by more than 1e-3 ||x0|| here). Without the
// retry both runs end as solver failures.
TEST(AuditRegression, RecoverableRhsFailureInARungeKuttaStageIsRetried) {
  const FastModePlant plant;
  const Matrix& A = plant.A;
  const Matrix& B = plant.B;
  const Vector& x0 = plant.x0;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, 1.0);
  spec.controller.kind = control::ControllerKind::fxt;
  spec.horizon = 2.0;
  spec.output.sample_period = 1e-3;
  spec.integrator.error_estimate = false;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(2, 1e-3 * x0.norm());
  spec.noise.signal.period = 0.01;
  const RunResult dop853 = make_simulator(spec)->run(x0, run_seed(1, 0));
  spec.integrator.centred_polar_dop853 = false;
  const RunResult dp5 = make_simulator(spec)->run(x0, run_seed(1, 0));
  ASSERT_EQ(dop853.status, RunStatus::not_settled) << dop853.message;
  ASSERT_EQ(dp5.status, RunStatus::not_settled) << dp5.message;
  ASSERT_EQ(dop853.t.size(), 2001);
  ASSERT_EQ(dp5.t.size(), 2001);
  EXPECT_TRUE(dop853.x.allFinite());
  double sup = 0.0, error = 0.0;
  for (Eigen::Index k = 0; k < dop853.x.cols(); ++k) {
    sup = std::max(sup, dp5.x.col(k).norm());
    error = std::max(error, (dop853.x.col(k) - dp5.x.col(k)).norm());
  }
  std::printf("[ fast-mode fxt, noise ] steps %ld / %ld, sup ||x|| %.3g, difference / sup %.2g\n",
              dop853.steps, dp5.steps, sup, error / sup);
  EXPECT_LE(error, 1e-8 * sup);
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// The DC motor (scenarios/plant_dc_motor.yaml, x0 = (1, 0, 0)) under u_fxt with the input delay
// tau = T/4 at T = 100: the predictor's initial state y0 = e^{A tau} x0 has ||y0|| = 6.3e-5 in
// P_T, far below the law's c = max(||y0||, 1) = 1, and fxt is homogeneous in y / c, not in
// y / ||y0||. The predictor loop is observed (fixed frame); its polar coordinates were those of
// ||y0||, where the fixed-time law is not the nominal rotation, and the run settled 3.0e-9 T late
// (154,913 steps). Now the fixed frame works in the law's scale (rotating_frame.hpp,
// PolarIntegrator's `scaled`). Ground truth: Theorem thm:FxT_hom_control's settling time
// T min(1, ||y0 / c||_d) after the delay, from the design and math::HomogeneousNorm (independent
// of the simulator), as tools/plant_audit.py checks it. Required: 1e-10 T (issue 12; measured
// 1.4e-13 T, 97,462 steps).
TEST(AuditRegression, DelayedFxtBelowTheUnitBallSettlesInTheLawsScale) {
  Matrix A(3, 3), B(3, 1);
  A << 0, 1, 0, 0, -10, 1, 0, -0.02, -2;
  B << 0, 0, 2;
  const double T = 100.0, tau = 25.0;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, T);
  spec.controller.kind = control::ControllerKind::fxt;
  spec.delay.tau = tau;
  spec.horizon = 2 * T + tau;
  spec.output.sample_period = 0.1;
  spec.integrator.error_estimate = false;
  const Vector x0 = Vector::Unit(3, 0);
  const Vector y0 = (A * tau).exp() * x0;
  const double c = std::max(std::sqrt(y0.dot(spec.design.PT * y0)), 1.0);
  const double r0 =
      math::HomogeneousNorm(math::Dilation(spec.design.Gd), spec.design.PT).evaluate(y0 / c).value;
  ASSERT_LT(r0, 1.0);  // the case: settling before T
  const RunResult res = make_simulator(spec)->run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::settled) << res.message;
  EXPECT_NEAR(res.settling_time, tau + T * r0, 1e-10 * T);
}

// A stop time the solver refuses as too close to its start is reached, not a failure
// (integrator.hpp, advance()): the triple integrator under u_fxt at T = 0.01 with measurement
// noise 1e-3 ||x0|| held T / 10^4 (the audit's run: tools/plant_audit.py --T 0.01
// --short-holds-at all, seed 1) stopped at t = 0.007755 with ARKODE's ARK_TOO_CLOSE: the
// one-step method in t stood one ulp (8.7e-19) before the jump 7755 h it was to stop at (as the
// ten-integrator chain's noise 1e-6 run at t = 0.006847). Horizon 0.008: just past it. What is
// checked is that the run goes on to its horizon (it failed at t = 0.007755 without the change:
// measured by reverting it); its trajectory's accuracy under short holds is the noise-fidelity
// tests' (NoiseHeldForShortPeriods...). Measured: 8,254 steps, sample times to t = 0.008.
TEST(AuditRegression, StopTimeAnUlpAheadIsReachedNotAFailure) {
  Matrix A(3, 3), B(3, 1);
  A << 0, 1, 0, 0, 0, 1, 0, 0, 0;
  B << 0, 0, 1;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, 0.01);
  spec.controller.kind = control::ControllerKind::fxt;
  spec.integrator.error_estimate = false;
  spec.horizon = 0.008;
  spec.output.sample_period = 1e-5;
  spec.output.final_window = 1e-3;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(3, 0.0011575836902790227);
  spec.noise.signal.period = 1.0000000000000002e-06;  // 0.01 * 1e-4 as the audit computes it
  Vector x0(3);
  x0 << 1.0, -0.5, 0.3;
  const RunResult r = make_simulator(spec)->run(x0, run_seed(1, 0));
  ASSERT_EQ(r.status, RunStatus::not_settled) << r.message;
  ASSERT_EQ(r.t.size(), 801);
  EXPECT_EQ(r.t[800], spec.horizon);
  EXPECT_TRUE(r.x.allFinite());
}

}  // namespace
}  // namespace ptsim::simulation
