// Tests of the continuous input-delay loop with Artstein's predictor (delayed_simulator.hpp).
// Ground truths: Theorem thm:PT_predictor (settling at exactly T + tau for phi = 0), the identity
// x(t + tau) = y(t) of its proof, the predictor formula evaluated independently from the
// integrated x and the history (predictor.hpp), the paper's two-initial-states counter-example
// for phi != 0 (closed forms of x0* and of x(tau) for the oscillator), and, with a disturbance,
// the Cauchy formula x(t) = y(t - tau) + int_{t-tau}^t e^{A(t-s)} q2(s) ds with the integral in
// closed form (Van Loan's augmented exponential of the sinusoid's generator).
#include "simulation/delayed_simulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include <unsupported/Eigen/MatrixFunctions>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "math/dilation.hpp"
#include "math/homogeneous_norm.hpp"

namespace ptsim::simulation {
namespace {

ClosedLoopSpec delayed_spec(double T, double tau, double horizon) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(T);
  spec.controller.kind = control::ControllerKind::ct;
  spec.delay.tau = tau;
  spec.horizon = horizon;
  spec.output.sample_period = 0.01;
  spec.output.final_window = 0.1;
  return spec;
}

// The chain of n integrators (scenarios/plant_integrator_chain_10.yaml for n = 10) under the
// engine's design for T, with the input delay tau.
ClosedLoopSpec chain_spec(int n, double T, double tau, control::ControllerKind kind) {
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1.0;
  B(n - 1, 0) = 1.0;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, T);
  spec.controller.kind = kind;
  spec.delay.tau = tau;
  return spec;
}

// The cart-pole (scenarios/plant_cart_pole.yaml, open-loop unstable: eigenvalue 4.65/s) under
// the engine's design for T, u_ct, input delay tau.
ClosedLoopSpec cart_pole_spec(double T, double tau) {
  Matrix A(4, 4), B(4, 1);
  A << 0, 1, 0, 0, 0, 0, -0.981, 0, 0, 0, 0, 1, 0, 0, 21.582, 0;
  B << 0, 1, 0, -2;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, T);
  spec.controller.kind = control::ControllerKind::ct;
  spec.delay.tau = tau;
  return spec;
}

Vector vec2(double a, double b) {
  Vector v(2);
  v << a, b;
  return v;
}

// Theorem thm:PT_predictor: with phi = 0 the plant reaches x = 0 at exactly T + tau for every
// x0 != 0 (directions, magnitudes 1e-3..1e3), and x(t) != 0 before. Tolerances: the settling time
// is the feedback loop's (1e-10 T, as the delay-free tests: extrapolation 1e-12 T plus the
// integration error of t ~ rtol T) plus tau exactly. The integrated x just before T + tau, where
// the identity x = y(. - tau) = 0 takes over, is only as accurate as the plant's integration
// (physical time, an input oscillating log-periodically near T + tau): ||x(T + tau-)|| <= 1e-9
// ||x0|| (measured up to 1.9e-10 ||x0||, at the largest tau / T).
TEST(DelayedSimulator, SettlesAtExactlyTPlusTauForEveryInitialState) {
  for (double T : {0.5, 1.0, 3.0}) {
    for (double tau : {0.1, 0.5, 1.5}) {
      auto spec = delayed_spec(T, tau, T + tau + 0.5);
      DelayedSimulator sim(spec);
      for (double magnitude : {1e-3, 1.0, 1e3}) {
        for (double angle : {0.0, 2.0, 4.0}) {
          const Vector x0 = magnitude * vec2(std::cos(angle), std::sin(angle));
          const auto res = sim.run(x0, 1);
          ASSERT_EQ(res.status, RunStatus::settled) << res.message;
          EXPECT_NEAR(res.settling_time, T + tau, 1e-10 * T) << "T=" << T << " tau=" << tau;
          EXPECT_LE(sim.diagnostics().snap_jump, 1e-9 * magnitude) << "T=" << T << " tau=" << tau;
          for (Eigen::Index k = 0; k < res.t.size(); ++k) {
            if (res.t[k] < T + tau - 1e-9) {
              EXPECT_GT(res.x.col(k).norm(), 0.0);
            } else if (res.t[k] > res.settling_time) {
              EXPECT_EQ(res.x.col(k).norm(), 0.0);
            }
          }
          ASSERT_EQ(res.arrival_times.size(), 1u);
          EXPECT_EQ(res.arrival_times[0], res.settling_time);
          EXPECT_EQ(res.final_residual, 0.0);
        }
      }
    }
  }
}

// The predictor is the future state: (1) y(t) of the feedback loop equals the predictor formula
// evaluated from the integrated x(t) and the history (an independent computation: closed-form
// products per piece, not the loop's ODE), and (2) x(t + tau) = y(t). Both compare two CVODE
// integrations at rtol = 1e-12 over [0, 2.5] with errors ~ rtol ||x0|| per unit time, amplified
// by at most ||e^{A s}|| = 1: tolerance 1e-10 ||x0|| (measured 2e-11 ||x0|| here, up to 2e-10 for
// tau = 1.5, T = 0.5).
TEST(DelayedSimulator, PredictorEqualsTheFutureState) {
  for (double magnitude : {0.2, 50.0}) {
    auto spec = delayed_spec(1.0, 0.5, 2.5);
    DelayedSimulator sim(spec);
    sim.set_check_predictor(true);
    const Vector x0 = magnitude * vec2(1.0, 0.0);
    const auto res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled);
    ASSERT_EQ(res.t.size(), 251);
    ASSERT_EQ(res.y.cols(), 251);
    EXPECT_LE(sim.diagnostics().max_predictor_mismatch, 1e-10 * magnitude);
    double worst = 0;
    for (Eigen::Index k = 0; k + 50 < res.t.size(); ++k)  // tau = 50 samples
      worst = std::max(worst, (res.x.col(k + 50) - res.y.col(k)).norm());
    EXPECT_LE(worst, 1e-10 * magnitude);
    // y0 = e^{A tau} x0 for phi = 0: for the oscillator e^{A tau} = [[cos, sin], [-sin, cos]].
    EXPECT_NEAR(res.y(0, 0), magnitude * std::cos(0.5), 1e-15 * magnitude);
    EXPECT_NEAR(res.y(1, 0), -magnitude * std::sin(0.5), 1e-15 * magnitude);
  }
}

// The paper's argument after Theorem thm:PT_predictor: with a constant phi != 0, the initial
// state x0* = -e^{-A tau} int_{-tau}^0 e^{-A theta} B phi dtheta has y0 = 0, so x(tau) = 0 and x
// stays 0 (settling at tau), while 2 x0* has y0 = e^{A tau} x0* != 0, x(tau) = y0 != 0 and settles
// at T + tau: two non-zero initial states, two settling times. Closed forms for the oscillator:
// int_{-tau}^0 e^{-A theta} B dtheta = (1 - cos tau, sin tau)^T, e^{-A tau} = [[cos, -sin],
// [sin, cos]]. x(tau) from the plant's integration: to ~rtol ||x0*|| (tolerance 1e-10 ||x0*||).
TEST(DelayedSimulator, ConstantInitialControlGivesTwoSettlingTimes) {
  const double tau = 0.5, phi = 0.5, T = 1.0;
  auto spec = delayed_spec(T, tau, 2.5);
  spec.delay.initial_control = InitialControlKind::constant;
  spec.delay.phi_value = Vector::Constant(1, phi);
  DelayedSimulator sim(spec);
  const Vector I = phi * vec2(1 - std::cos(tau), std::sin(tau));
  Matrix E_minus(2, 2);
  E_minus << std::cos(tau), -std::sin(tau), std::sin(tau), std::cos(tau);
  const Vector x_star = -(E_minus * I);

  const auto a = sim.run(x_star, 1);
  EXPECT_TRUE(sim.diagnostics().y0.isZero(0.0));
  ASSERT_EQ(a.status, RunStatus::settled) << a.message;
  EXPECT_EQ(a.settling_time, tau);
  EXPECT_LE(sim.diagnostics().snap_jump, 1e-10 * x_star.norm());  // x(tau-) from the plant
  for (Eigen::Index k = 0; k < a.t.size(); ++k) {
    if (a.t[k] < tau - 1e-9) {
      EXPECT_GT(a.x.col(k).norm(), 0.0);
    } else if (a.t[k] > tau) {
      EXPECT_EQ(a.x.col(k).norm(), 0.0);
    }
  }

  const auto b = sim.run(2.0 * x_star, 1);
  const Vector y0 = sim.diagnostics().y0;
  Matrix E_plus(2, 2);
  E_plus << std::cos(tau), std::sin(tau), -std::sin(tau), std::cos(tau);
  EXPECT_LE((y0 - E_plus * x_star).norm(), 1e-15);
  ASSERT_EQ(b.status, RunStatus::settled) << b.message;
  EXPECT_NEAR(b.settling_time, T + tau, 1e-10 * T);
  const Eigen::Index k_tau = 50;  // t = 0.5 = tau
  ASSERT_DOUBLE_EQ(b.t[k_tau], tau);
  EXPECT_LE((b.x.col(k_tau) - y0).norm(), 1e-10 * x_star.norm());  // x(tau) = y0 != 0
  EXPECT_GT(b.x.col(k_tau).norm(), 0.1 * x_star.norm());
  EXPECT_GT(std::abs(b.settling_time - a.settling_time), 0.9 * T);
}

// phi given as held samples: x on [0, tau] is driven by phi only, so x(tau) = y0 (the identity
// at t = 0), with y0 in closed form: for the oscillator int_a^b e^{-A theta} B dtheta =
// (cos b - cos a, sin b - sin a)^T... with the sign of e^{-A theta} B = (-sin theta, cos theta)^T.
// The plant must stop at the jumps of phi (+ tau) to get x(tau) to rtol: 1e-10 ||x0||.
TEST(DelayedSimulator, SampledInitialControlIsHeldAndIntegratedExactly) {
  const double tau = 0.5;
  auto spec = delayed_spec(1.0, tau, 2.0);
  spec.delay.initial_control = InitialControlKind::samples;
  spec.delay.phi_times = {-0.5, -0.3, -0.05};
  spec.delay.phi_values.resize(1, 3);
  spec.delay.phi_values << 1.0, -2.0, 0.5;
  DelayedSimulator sim(spec);
  const Vector x0 = vec2(0.2, 0.1);
  const auto res = sim.run(x0, 1);
  Vector I = Vector::Zero(2);
  const double knots[] = {-0.5, -0.3, -0.05, 0.0};
  for (int j = 0; j < 3; ++j) {
    const double a = knots[j], b = knots[j + 1], c = spec.delay.phi_values(0, j);
    I += c * vec2(std::cos(b) - std::cos(a), std::sin(b) - std::sin(a));
  }
  Matrix E_plus(2, 2);
  E_plus << std::cos(tau), std::sin(tau), -std::sin(tau), std::cos(tau);
  const Vector y0 = E_plus * x0 + I;
  EXPECT_LE((sim.diagnostics().y0 - y0).norm(), 1e-15);
  EXPECT_LE((res.x.col(50) - y0).norm(), 1e-10 * x0.norm());
  ASSERT_EQ(res.status, RunStatus::settled);
  EXPECT_NEAR(res.settling_time, 1.0 + tau, 1e-10);
}

// The matched disturbance q2 = B sin(5t) with tau = 0.5 (the continuous counterpart of
// fig:delay_pert_matched_02/07): in the predictor loop it is e^{A tau} B sin(5t), unmatched, so
// it is not rejected (eq. system_y_pert); x stays bounded (ISS, eq. ISS_like_estimate_delay).
// Ground truth: x(t) = y(t - tau) + int_{t-tau}^t e^{A(t-s)} B sin(5s) ds, the integral by the
// augmented exponential of (A, B) driven by the generator of sin(5t), to 1e-9 (two CVODE
// integrations at rtol 1e-12 over 4 time units, plus the oscillating y near the origin).
TEST(DelayedSimulator, MatchedSinusoidIsNotRejectedButBounded) {
  const double tau = 0.5;
  auto spec = delayed_spec(1.0, tau, 4.0);
  spec.disturbance.matched = true;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(1, 1.0);
  spec.disturbance.signal.frequency = 5.0;
  DelayedSimulator sim(spec);
  for (double magnitude : {0.2, 0.7}) {
    const auto res = sim.run(vec2(magnitude, 0.0), 1);
    ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
    EXPECT_TRUE(std::isnan(res.settling_time));
    EXPECT_GT(res.final_residual, 1e-2);  // not rejected
    double sup = 0;
    for (Eigen::Index k = 0; k < res.t.size(); ++k) sup = std::max(sup, res.x.col(k).norm());
    EXPECT_LE(sup, 2.0);  // bounded (ISS): measured ~0.8 for |x0| = 0.7
    // Cauchy formula: z' = A z + B w0, w' = [[0, 5], [-5, 0]] w, w(s) = (sin 5s, cos 5s).
    Matrix M = Matrix::Zero(4, 4);
    M.topLeftCorner(2, 2) = spec.design.A;
    M(1, 2) = 1.0;
    M(2, 3) = 5.0;
    M(3, 2) = -5.0;
    const Matrix E = (M * tau).exp();
    double worst = 0;
    for (Eigen::Index k = 50; k < res.t.size(); ++k) {
      const double s0 = res.t[k] - tau;
      Vector w0(4);
      w0 << 0, 0, std::sin(5 * s0), std::cos(5 * s0);
      const Vector integral = (E * w0).head(2);
      worst = std::max(worst, (res.x.col(k) - res.y.col(k - 50) - integral).norm());
    }
    EXPECT_LE(worst, 1e-9) << "|x0| = " << magnitude;
  }
}

// Memory: the history holds the window [t - tau, t] (plus the feedback loop's lead of tau/8), so
// its size and capacity do not grow with the horizon (2.5 vs 250: after settling the stay at the
// origin is one piece).
TEST(DelayedSimulator, HistoryMemoryIsBoundedAsTheHorizonGrows) {
  std::size_t pieces[2], capacity[2];
  int i = 0;
  for (double horizon : {2.5, 250.0}) {
    auto spec = delayed_spec(1.0, 0.5, horizon);
    spec.output.keep_samples = false;
    DelayedSimulator sim(spec);
    const auto res = sim.run(vec2(0.2, 0.0), 1);
    ASSERT_EQ(res.status, RunStatus::settled);
    pieces[i] = sim.diagnostics().max_history_pieces;
    capacity[i] = sim.diagnostics().max_history_capacity;
    ++i;
  }
  EXPECT_EQ(pieces[0], pieces[1]);
  EXPECT_EQ(capacity[0], capacity[1]);
  EXPECT_LE(capacity[0], 2048u);
}

// The history reproduces the feedback's control: a Simulator run reports its u to an observer
// that keeps every piece; at 15000 sample times before arrival the stored u (degree-8
// Chebyshev interpolants of each CVODE step) equals the control evaluated directly on CVODE's
// dense output (the run's u samples). Both come from the same dense output, so the difference is
// the interpolation error alone: measured 1.3e-14 (2.3e-13 at degree 6, 1.3e-9 at degree 4);
// tolerance: see the bound below (the location of the sample times, not the interpolation, dominates).
TEST(DelayedSimulator, HistoryReproducesTheFeedbackControlOnTheDenseOutput) {
  struct Recorder final : ControlObserver {
    ControlHistory h{1};
    void smooth(double a, double b, bool bp, const ControlSource& s) override { h.append_smooth(a, b, bp, s); }
    void constant(double a, double b, bool bp, const Eigen::Ref<const Vector>& u) override {
      h.append_constant(a, b, bp, u);
    }
  } recorder;
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.horizon = 1.5;
  spec.output.sample_period = 1e-4;
  Simulator sim(spec);
  const auto res = sim.run(vec2(0.2, 0.0), 1, &recorder);
  ASSERT_EQ(res.status, RunStatus::settled);
  EXPECT_EQ(recorder.h.begin(), 0.0);
  EXPECT_GE(recorder.h.end(), 1.5 - 1e-12);
  const double t_a = res.settling_time - res.settling_time_error_bound;
  double worst = 0;
  Vector u(1);
  for (Eigen::Index k = 0; k < res.t.size() && res.t[k] < t_a; ++k) {
    recorder.h.value(res.t[k], ControlHistory::Side::right, u);
    worst = std::max(worst, std::abs(u[0] - res.u(0, k)));
  }
  // The samples' times are located to 4e-16 t (Newton on the dense output) and u turns at up to
  // ~|u|/(T - t) ~ 1e4 |u| at the last sample before T (T - t = 1e-4): a time error of 4e-16
  // moves u by up to ~4e-12 there; measured 1.1e-12 with the structured eigenbasis.
  EXPECT_LE(worst, 5e-12);
  recorder.h.value(1.2, ControlHistory::Side::right, u);  // at the origin: u_eq = 0 exactly
  EXPECT_EQ(u[0], 0.0);
}

// make_simulator builds the delayed loop for tau > 0; the delayed simulator refuses tau = 0.
TEST(DelayedSimulator, IsWhatMakeSimulatorBuildsForAPositiveDelay) {
  auto spec = delayed_spec(1.0, 0.5, 2.0);
  auto sim = make_simulator(spec);
  EXPECT_NE(dynamic_cast<DelayedSimulator*>(sim.get()), nullptr);
  const auto res = sim->run(vec2(0.2, 0.0), 1);
  EXPECT_EQ(res.status, RunStatus::settled);
  spec.delay.tau = 0.0;
  EXPECT_THROW(DelayedSimulator{spec}, math::InputError);
  EXPECT_THROW(simulate_run(delayed_spec(1.0, 0.5, 2.0), Vector::Zero(3), 1), math::InputError);
}

// The ten-integrator chain (scenarios/plant_integrator_chain_10.yaml) under the engine's design,
// u_ct, x0 = e_1, tau = T/4: its trajectory grows to ~6e10 ||x0|| (max|u| 3.3e12) before it
// lands. The plant's integration, with its absolute tolerance scaled by ||x0|| only, stopped at
// the step limit at T + tau (2,000,000 steps at t = 1.25 when allowed); with the scale following
// the trajectory (kPlantScaleGrowth) the run settles. Ground truths: Theorem thm:PT_predictor,
// t_s = T + tau, to the feedback loop's accuracy: eps T + b + 100 rtol T (eps the design
// certificate's settling-rate error, b the run's own extrapolation bound, 100 rtol T the
// integration of t; the plant library test's bound, tests/scenarios/plant_library_test.py),
// measured |t_s - T - tau| = 3.4e-12; and the identity x(t) = y(t - tau) of its proof, to 1e-9 of
// the largest state: the plant is integrated at rtol relative to its largest state, whose
// rounding in A x + B u(t - tau) alone is ~1e-16 of it per step (measured 3.2e-11; 60,132 steps,
// 9,752 of them the plant's).
TEST(DelayedSimulator, TenIntegratorChainWithAGrowingTrajectorySettlesAtTPlusTau) {
  const int n = 10;
  const double T = 1.0, tau = 0.25;
  auto spec = chain_spec(n, T, tau, control::ControllerKind::ct);
  ASSERT_TRUE(spec.design.certificate.valid());
  spec.horizon = T + tau + 0.25;
  spec.output.sample_period = 0.0025;  // tau = 100 samples
  spec.output.final_window = 0.1;
  DelayedSimulator sim(spec);
  Vector x0 = Vector::Zero(n);
  x0[0] = 1.0;
  const auto res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::settled) << res.message;
  const double eps = spec.design.certificate.settling_rate_error;
  EXPECT_NEAR(res.settling_time, T + tau,
              eps * T + res.settling_time_error_bound + 100 * spec.integrator.rtol * T);
  double largest = 0, worst = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) largest = std::max(largest, res.x.col(k).norm());
  for (Eigen::Index k = 0; k + 100 < res.t.size(); ++k)
    worst = std::max(worst, (res.x.col(k + 100) - res.y.col(k)).norm());
  EXPECT_GT(largest, 1e9);  // the premise: a trajectory far above ||x0|| = 1
  EXPECT_LE(worst, 1e-9 * largest);
}

// The audit's cell integrator_chain_10 / fxt / delay at T = 100 (tools/plant_audit.py): the chain
// of ten integrators, the engine's design, u_fxt, x0 = e_1, tau = T/4 = 25. The feedback loop
// arrives at t_s ~ 9.49 and the history is then one constant piece to the horizon, so the plant's
// last interval is [t_s, t_s + tau] in one go, while ||x||_inf grows from 1 to 166 in it. With the
// scale checked only at interval ends the plant kept its absolute tolerance at ||x0|| there and
// stopped at the step limit 2e-4 before the arrival (200,000 steps at t = 34.4902); with the scale
// following the trajectory at every step it settles (216,380 steps, 162,056 of them the plant's).
// Ground truth: Theorems thm:FxT_hom_control and thm:PT_predictor, t_s = tau + T ||y0 / c||_d
// with y0 = e^{A tau} x0 (= e_1: e_1 spans the chain's kernel) and c = max(||y0||_{P_T}, 1), the
// audit's closed form, with ||.||_d evaluated independently by HomogeneousNorm. Tolerance as the
// test above, eps T + b + 100 rtol T (measured |t_s - expected| = 2.7e-11 = 2.7e-13 T).
// Second ground truth: the identity x(t + tau) = y(t) of the proof of Theorem thm:PT_predictor,
// the plant (closed form from the history of u) against the feedback loop's y (its own
// integration in polar coordinates), and the snap's jump ||x(t_s + tau-)||, both to 1e-7 max ||y||.
// Measured 3.9e-9 / 4.2e-9: the feedback loop's integration error carried open-loop by the chain's
// e^{A s} (~s^9 / 9!), so it scales with rtol (5.1e-7, 5.2e-8, 3.9e-9, 8e-10 at rtol 1e-10 ..
// 1e-13). Before the observer's u was timed right in the fixed frame in the law's scale (fxt with
// c = 1 > ||y0||_{P_T}: sigma_at in simulator.cpp) both were 3.0e-3: the history's u was up to
// 6e-8 off in t.
TEST(DelayedSimulator, TenIntegratorChainFxtAtTHundredSettlesAtTheClosedForm) {
  const int n = 10;
  const double T = 100.0, tau = 25.0;
  auto spec = chain_spec(n, T, tau, control::ControllerKind::fxt);
  ASSERT_TRUE(spec.design.certificate.valid());
  spec.horizon = T + tau + 100.0;
  spec.output.sample_period = 0.1;
  DelayedSimulator sim(spec);
  Vector x0 = Vector::Zero(n);
  x0[0] = 1.0;
  const auto res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::settled) << res.message;
  const Vector y0 = (spec.design.A * tau).exp() * x0;
  const double c = std::max(std::sqrt(y0.dot(spec.design.PT * y0)), 1.0);
  const math::HomogeneousNorm norm(math::Dilation(spec.design.Gd), spec.design.PT);
  const double expected = tau + T * std::min(1.0, norm.evaluate(y0 / c).value);
  const double eps = spec.design.certificate.settling_rate_error;
  EXPECT_LT(expected, T + tau - 1.0);  // the premise: fxt from ||y0 / c||_d < 1 lands before T
  EXPECT_NEAR(res.settling_time, expected,
              eps * T + res.settling_time_error_bound + 100 * spec.integrator.rtol * T);
  double largest = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k)
    largest = std::max(largest, res.x.col(k).cwiseAbs().maxCoeff());
  EXPECT_GT(largest, 64.0);  // the premise: the trajectory outgrows the scale (kPlantScaleGrowth)
  double y_sup = 0, worst = 0;
  for (Eigen::Index k = 0; k < res.y.cols(); ++k) y_sup = std::max(y_sup, res.y.col(k).norm());
  for (Eigen::Index k = 0; k + 250 < res.t.size(); ++k)  // tau = 250 samples
    worst = std::max(worst, (res.x.col(k + 250) - res.y.col(k)).norm());
  EXPECT_LE(worst, 1e-7 * y_sup);
  EXPECT_LE(sim.diagnostics().snap_jump, 1e-7 * y_sup);
}

// The plant's free response on [0, tau] (u = phi = 0) is x(t) = e^{A t} x0, a closed form. On the
// cart-pole (scenarios/plant_cart_pole.yaml, open-loop unstable: eigenvalue 4.65/s) with tau = 5,
// y0 = e^{A tau} x0 is 1.1e10 x0: a plant scale max(||x0||, ||y0||) made z = x / scale ~ 1e-11,
// which met the absolute tolerance 1e-13 with almost any step (at tau = 25 x(tau) came out 4.8e12
// instead of 1.3e50). With the scale starting at ||x0|| and following the growth, x(t) is
// e^{A t} x0 to the integration's relative accuracy: tolerance 1e-9 of ||e^{A t} x0|| (rtol 1e-12
// per step, the relative error growing ~3e-11 per second of the growth: measured 7.6e-10 at
// t = 25, here 2.3e-10).
TEST(DelayedSimulator, UnstablePlantFollowsItsFreeResponseBeforeTau) {
  const double T = 1.0, tau = 5.0;
  auto spec = cart_pole_spec(T, tau);
  ASSERT_TRUE(spec.design.certificate.valid());
  const Matrix& A = spec.design.A;
  spec.horizon = tau + 0.5;
  spec.output.sample_period = 0.05;
  DelayedSimulator sim(spec);
  Vector x0(4);
  x0 << 0.1, 0.0, 0.2, 0.0;
  const auto res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;  // the horizon ends before T + tau
  EXPECT_GT(sim.diagnostics().y0.norm(), 1e9 * x0.norm());  // the premise: y0 far above x0
  double worst = 0;
  int checked = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    if (res.t[k] > tau) break;
    const Vector free = (A * res.t[k]).exp() * x0;
    worst = std::max(worst, (res.x.col(k) - free).norm() / free.norm());
    ++checked;
  }
  EXPECT_EQ(checked, 101);  // t = 0, 0.05, ..., tau
  EXPECT_LE(worst, 1e-9);
}

// The audit's cell stiff / fxt / delay at T = 100 (tools/plant_audit.py, scenarios/plant_stiff.yaml:
// eigenvalues 0, -1, -1000, BDF), tau = T/4 = 25, x0 = (1, 0, 0). Integrated by CVODE in physical
// time the plant stopped at the step limit at t = 37.84 (200,000 plant steps, ~323,000 needed);
// propagated by the closed form per piece of the history (Predictor::fit/response) it settles.
// Ground truths: (1) Theorems thm:FxT_hom_control and thm:PT_predictor, t_s = tau + T ||y0 / c||_d
// with y0 = e^{A tau} x0, c = max(||y0||_{P_T}, 1) (the audit's closed form; ||.||_d evaluated
// independently by HomogeneousNorm), to the audit's delay tolerance 1e-10 T (measured 2.6e-12 T);
// (2) a second method on a shorter case: CVODE (BDF, rtol 1e-12) integrating the same plant in
// physical time up to t = 28 (it gets there within 1,000,000 steps), x to 50 rtol of the largest
// state (measured 2.8e-11 = 28 rtol). The gap is CVODE's: the closed form is exact to rounding for
// the history's u (with one piece per step, no spans, the same 9.0e-12 from y below), CVODE's
// plant is 2.7e-11 from y, and the gap follows CVODE's rtol (1.3e-10 / 2.8e-11 / 1.4e-11 at rtol
// 1e-11 / 1e-12 / 1e-13, with the feedback loop's own rtol alike); a scipy Radau integration of
// the delay-free loop (rtol 1e-12 and 1e-13 agree to 1e-13) is 6.5e-11 from y and from both x
// alike (the law evaluated in x with P_T rounded, not in the engine's xi): it does not separate
// the two plants at this level. (It was 4.6e-12 before the observer's u was timed right, a
// different u; that engine was not re-run.) (3) the identity x(t + tau) = y(t) of the proof
// against the feedback loop's y (its own CVODE integration in polar coordinates) and the snap
// jump ||x(t_s + tau-)||, to 30 rtol of the largest state (measured 9.1e-12 / 2.6e-12: the
// feedback loop's integration error, 5.7e-11 at rtol 1e-11). Before the observer's u was timed
// right in the law's scale (sigma_at in simulator.cpp) they were 1.2e-7 / 2.2e-9, with both plant
// methods alike.
TEST(DelayedSimulator, StiffPlantFxtAtTHundredSettlesWithTheClosedFormPlant) {
  Matrix A(3, 3), B(3, 1);
  A << 0, 1, 0, 0, -1, 1, 0, 0, -1000;
  B << 0, 0, 1000;
  const double T = 100.0, tau = 25.0;
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, T);
  ASSERT_TRUE(spec.design.certificate.valid());
  spec.controller.kind = control::ControllerKind::fxt;
  spec.integrator.method = IntegrationMethod::bdf;
  spec.delay.tau = tau;
  spec.horizon = 60.0;
  spec.output.sample_period = 0.1;  // tau = 250 samples
  DelayedSimulator sim(spec);
  Vector x0 = Vector::Zero(3);
  x0[0] = 1.0;
  const auto res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::settled) << res.message;
  const Vector y0 = (A * tau).exp() * x0;
  const double c = std::max(std::sqrt(y0.dot(spec.design.PT * y0)), 1.0);
  const math::HomogeneousNorm norm(math::Dilation(spec.design.Gd), spec.design.PT);
  const double expected = tau + T * std::min(1.0, norm.evaluate(y0 / c).value);
  EXPECT_LT(expected, T + tau - 1.0);  // the premise: fxt lands before T + tau
  EXPECT_NEAR(res.settling_time, expected, 1e-10 * T);
  double largest = 0, worst = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) largest = std::max(largest, res.x.col(k).norm());
  for (Eigen::Index k = 0; k + 250 < res.t.size(); ++k)
    worst = std::max(worst, (res.x.col(k + 250) - res.y.col(k)).norm());
  const double rtol = spec.integrator.rtol;
  EXPECT_LE(worst, 30 * rtol * largest);
  EXPECT_LE(sim.diagnostics().snap_jump, 30 * rtol * largest);

  auto shorter = spec;
  shorter.horizon = 28.0;
  shorter.integrator.max_steps = 1000000;
  DelayedSimulator cvode(shorter);
  cvode.set_closed_form_plant(false);
  const auto ref = cvode.run(x0, 1);
  ASSERT_EQ(ref.status, RunStatus::not_settled) << ref.message;  // the horizon ends before t_s
  ASSERT_EQ(ref.t.size(), 281);
  double apart = 0;
  for (Eigen::Index k = 0; k < ref.t.size(); ++k) {
    ASSERT_EQ(ref.t[k], res.t[k]);
    apart = std::max(apart, (ref.x.col(k) - res.x.col(k)).norm());
  }
  EXPECT_LE(apart, 50 * rtol * largest);
}

// The cart-pole (scenarios/plant_cart_pole.yaml, open-loop unstable: max Re eig(A) = 4.65) at
// T = 10, tau = 2.5: the plant, propagated open-loop from the history of u, leaves the identity
// x(t) = y(t - tau) as its rounding grows as e^{4.65 t} (about ln(1e16) / 4.65 = 7.9 after the
// start of the stretch it amplifies), before the snap at T + tau = 12.5 sets x = 0. That was a
// silent "settled" over a wrong x (at T = 100: ||x|| up to 1e240 against max ||y|| = 9e52); the
// run now fails and says why. Ground truth: the feedback loop's y (an independent integration):
// the departure the check reports is real (||x(t + tau) - y(t)|| >= max ||y|| at the reported
// time, from the samples), and early on x follows y (<= 1e-9 max ||y|| at t = tau + 0.1: the
// check is not what a correct x would trip).
TEST(DelayedSimulator, UnstablePlantLeavingThePredictorIdentityFailsWithTheReason) {
  const double T = 10.0, tau = 2.5;
  auto spec = cart_pole_spec(T, tau);
  ASSERT_TRUE(spec.design.certificate.valid());
  spec.horizon = T + tau + 1.0;
  spec.output.sample_period = 0.01;  // tau = 250 samples
  DelayedSimulator sim(spec);
  Vector x0(4);
  x0 << 0.1, 0.0, 0.2, 0.0;
  const auto res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::solver_failure);
  EXPECT_NE(res.message.find("left the identity x(t) = y(t - tau)"), std::string::npos) << res.message;
  EXPECT_NE(res.message.find("max Re eig(A) = 4.646"), std::string::npos) << res.message;
  const auto at = res.message.find("first at t = ");
  ASSERT_NE(at, std::string::npos) << res.message;
  const double t_departed = std::stod(res.message.substr(at + 13));
  double y_sup = 0;
  for (Eigen::Index k = 0; k < res.y.cols(); ++k) y_sup = std::max(y_sup, res.y.col(k).norm());
  const auto k_dep = static_cast<Eigen::Index>(std::lround(t_departed / 0.01));
  const auto k_early = static_cast<Eigen::Index>(std::lround((tau + 0.1) / 0.01));
  ASSERT_LT(k_dep, res.t.size());
  EXPECT_GT(t_departed, tau);
  EXPECT_LT(t_departed, T + tau);
  EXPECT_GE((res.x.col(k_dep) - res.y.col(k_dep - 250)).norm(), y_sup);
  EXPECT_LE((res.x.col(k_early) - res.y.col(k_early - 250)).norm(), 1e-9 * y_sup);
}

// The cell integrator_chain_10 / kind / delay at T = 100 (x0 = e_1, tau = T / 4, horizon 2T + tau,
// samples every T / 1000: tau = 250 samples).
RunResult chain_cell_at_T100(control::ControllerKind kind, ClosedLoopSpec& spec) {
  const int n = 10;
  const double T = 100.0;
  spec = chain_spec(n, T, T / 4, kind);
  spec.horizon = 2 * T + spec.delay.tau;
  spec.output.sample_period = 0.1;
  DelayedSimulator sim(spec);
  return sim.run(Vector::Unit(n, 0), 1);
}

// max_k ||x(t_k) - y_ref(t_k - tau)|| over t_k >= tau (tau = 250 samples), with the identity held
// to 1e-9 y_sup for t_k <= 50, where e^{A r} is still small.
double chain_identity_error(const RunResult& res, const Matrix& y_ref, double y_sup) {
  double worst = 0;
  for (Eigen::Index k = 250; k < res.t.size(); ++k) {
    const double d = (res.x.col(k) - y_ref.col(k - 250)).norm();
    worst = std::max(worst, d);
    if (res.t[k] <= 50.0 + 1e-9) {
      EXPECT_LE(d, 1e-9 * y_sup) << "t = " << res.t[k];
    }
  }
  return worst;
}

// The chain of ten integrators under lin and tv at T = 100, tau = 25, x0 = e_1 (the delay audit's
// cells, tools/plant_audit.py): these never snap to x = 0, so the identity x(t) = y(t - tau) of the
// proof of Theorem thm:PT_predictor is the only check of the plant, propagated open-loop by
// e^{A r} (~r^9 / 9!: an error of 1e-18 in x_10 at t = 25 is 1e-3 in x_1 at t = 225). The plant's
// steps that merged several history pieces held their interpolant's deviation only against
// rtol ||x||_inf, ~1e-5 of |u| here (|x_1| ~ 1, |x_10| <~ 1e-6): x(225) left y(200) by 7.6e-3
// (lin) / 3.6e-2 (tv) max ||y||, which an earlier note took for rounding (eps ||e^{A t}||_2 = 0.9).
// It was the merge (one piece per step: 5.6e-5 / 2.0e-4); with the deviation also held per
// component against rtol max_t |x_i| it is 5.6e-5 / 1.9e-4 (advance_exact in
// delayed_simulator.cpp). Ground truth for lin, whose gain is constant: the closed form
// y(t) = e^{(A + B K) t} y0, y0 = e^{A tau} x0 (= x0: e_1 spans the chain's kernel), and
// x(t) = y(t - tau). Against it (checked to 50 digits: the feedback loop's y is right to 1.9e-12
// max ||y||) the plant's error is what the feedback loop's own u error explains (u - K y at the
// samples, propagated open-loop: 5.3e-5 at t = 225). Tolerances: y to 1e-10 max ||y|| (its
// integration, measured 1.9e-12 with the closed form in double here), x to 5e-4 max ||y||
// (measured 5.6e-5, the old merge 7.6e-3), and 1e-9 max ||y|| for t <= 50 where e^{A r} is small
// (measured 1.6e-12). 0.2 s.
TEST(DelayedSimulator, TenIntegratorChainLinFollowsItsClosedFormWithTheDelay) {
  ClosedLoopSpec spec;
  const auto res = chain_cell_at_T100(control::ControllerKind::lin, spec);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  const Matrix& A = spec.design.A;
  const Matrix M = A + spec.design.B * (spec.design.K0 + spec.design.KT);
  const Matrix step = (M * spec.output.sample_period).exp();
  Matrix y_exact(A.rows(), res.t.size());
  y_exact.col(0) = (A * spec.delay.tau).exp() * res.x.col(0);
  for (Eigen::Index k = 1; k < res.t.size(); ++k) y_exact.col(k) = step * y_exact.col(k - 1);
  double y_sup = 0, y_err = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    ASSERT_NEAR(res.t[k], k * spec.output.sample_period, 1e-9);
    y_sup = std::max(y_sup, y_exact.col(k).norm());
    y_err = std::max(y_err, (res.y.col(k) - y_exact.col(k)).norm());
  }
  EXPECT_LE(y_err, 1e-10 * y_sup);
  EXPECT_LE(chain_identity_error(res, y_exact, y_sup), 5e-4 * y_sup);
}

// tv on the same cell: no closed form (the gain grows as 1 / (T - t) to its freeze at
// T (1 - 1e-6)), so the ground truth is the identity x(t) = y(t - tau) itself, y the feedback
// loop's independent integration (in polar coordinates). Tolerance 1e-3 max ||y|| at every sample
// (measured 1.9e-4 at t = 225, what one piece per step gives too: 2.0e-4; the old merge 3.6e-2)
// and 1e-9 max ||y|| for t <= 50 (measured 5.5e-13). 1.9 s.
TEST(DelayedSimulator, TenIntegratorChainTvKeepsThePredictorIdentity) {
  ClosedLoopSpec spec;
  const auto res = chain_cell_at_T100(control::ControllerKind::tv, spec);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  double y_sup = 0;
  for (Eigen::Index k = 0; k < res.y.cols(); ++k) y_sup = std::max(y_sup, res.y.col(k).norm());
  EXPECT_LE(chain_identity_error(res, res.y, y_sup), 1e-3 * y_sup);
}

// identity_departure (delayed_simulator.hpp) on constructed samples: the oscillator A (||e^{A r}||
// = 1, kappa = sqrt 2 in the Frobenius norm), tau = 0.5, y(t) = (cos t, -sin t), x(t) = y(t - tau)
// from tau on. A departure of 1e-2 max ||y|| at one sample, far below the 2 max ||y|| test and
// without a snap, is reported with its time (before, only a snap jump or ||x|| > 2 max ||y|| was);
// one of 1e-4 (below the 1e-3 floor) is not; and on the ten-integrator chain, whose kappa(t)
// reaches 1e15, the same 1e-2 is within eps kappa(t) at t = 225 (what rounding explains) and
// reported at t = 40 (eps kappa = 6e-8).
TEST(DelayedSimulator, IdentityCheckReportsAMismatchThatRoundingCannotExplain) {
  auto make = [](double tau, double h, int K, double t_bad, double size) {
    RunResult res;
    res.t.resize(K);
    res.x.resize(2, K);
    Matrix y(2, K);
    for (int k = 0; k < K; ++k) {
      res.t[k] = k * h;
      y.col(k) = vec2(std::cos(k * h), -std::sin(k * h));
      const double s = k * h - tau;
      res.x.col(k) = s >= -1e-12 ? vec2(std::cos(s), -std::sin(s)) : vec2(0.5, 0.0);
      if (std::abs(k * h - t_bad) < 0.5 * h) res.x(0, k) += size;
    }
    res.y = y;
    return res;
  };
  Matrix A(2, 2);
  A << 0, 1, -1, 0;
  const Vector x0 = vec2(0.5, 0.0), y0 = vec2(1.0, 0.0);
  const double eps = std::numeric_limits<double>::epsilon(), nan = std::nan("");
  const auto bad = make(0.5, 0.01, 300, 1.5, 1e-2);
  const std::string msg = identity_departure(A, 0.5, bad, bad.y, x0, y0, nan, eps);
  EXPECT_NE(msg.find("||x(t) - y(t - tau)|| = 0.01 at t = 1.5"), std::string::npos) << msg;
  const auto fine = make(0.5, 0.01, 300, 1.5, 1e-4);
  EXPECT_EQ(identity_departure(A, 0.5, fine, fine.y, x0, y0, nan, eps), "");

  // The same samples embedded in the first two components of the ten-integrator chain, whose
  // kappa(t) (~t^9 / 9!) is what the tolerance follows.
  const int n = 10;
  Matrix C = Matrix::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) C(i, i + 1) = 1.0;
  auto embed = [&](const RunResult& r) {
    RunResult e = r;
    e.x = Matrix::Zero(n, r.x.cols());
    e.x.topRows(2) = r.x;
    Matrix ye = Matrix::Zero(n, r.y.cols());
    ye.topRows(2) = r.y;
    e.y = ye;
    return e;
  };
  Vector x0c = Vector::Zero(n), y0c = Vector::Zero(n);
  x0c.head(2) = x0;
  y0c.head(2) = y0;
  const auto late = embed(make(25.0, 0.1, 2251, 225.0, 1e-2));
  EXPECT_EQ(identity_departure(C, 25.0, late, late.y, x0c, y0c, nan, eps), "");
  const auto early = embed(make(25.0, 0.1, 2251, 40.0, 1e-2));
  const std::string m2 = identity_departure(C, 25.0, early, early.y, x0c, y0c, nan, eps);
  EXPECT_NE(m2.find("at t = 40"), std::string::npos) << m2;
}

}  // namespace
}  // namespace ptsim::simulation
