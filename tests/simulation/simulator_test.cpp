// Tests of the delay-free closed-loop simulator against the paper's claims and closed forms.
// Ground truths: the closed form of the nominal loop (simulation/nominal_closed_form.hpp), the settling-time
// functions of Theorems thm:PT_hom_control and thm:FxT_hom_control, the disturbance bound
// eq. pt_gamma, and the Filippov set at the origin (eq. Filippov_regularization).
#include "simulation/simulator.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>

#include <cmath>
#include <cstring>
#include <random>

#include "simulation/nominal_closed_form.hpp"
#include "simulation/output_grid.hpp"
#include "design/paper_example.hpp"
#include "math/homogeneous_norm.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

// The paper's oscillator design (Numerical Example), for a prescribed time T.
design::PrescribedTimeDesign oscillator(double T) { return design::paper_oscillator_design(T); }

ClosedLoopSpec nominal_spec(const design::PrescribedTimeDesign& d, control::ControllerKind kind) {
  ClosedLoopSpec spec;
  spec.design = d;
  spec.controller.kind = kind;
  spec.horizon = 1.5 * d.T;
  spec.output.sample_period = d.T / 100.0;
  spec.output.final_window = 0.1 * d.T;
  return spec;
}

double pt_norm(const design::PrescribedTimeDesign& d, const Vector& x) {
  return std::sqrt(x.dot(d.PT * x));
}

// Nominal u_ct: the settling time is exactly T (Theorem thm:PT_hom_control_robust) for every
// direction and magnitude of x0 and every T. Tolerance 1e-10 T (the required accuracy): the arrival
// extrapolation is exact nominally (dr/dt = -1/T) and leaves T eps_a = 1e-12 T; the rest is the
// integration error of t(sigma) at the default rtol (1e-12).
TEST(Simulator, NominalSettlingTimeIsExactlyTForAllDirectionsMagnitudesAndT) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  for (double T : {0.01, 1.0, 100.0}) {
    const auto d = oscillator(T);
    auto spec = nominal_spec(d, control::ControllerKind::ct);
    spec.output.keep_samples = false;
    Simulator sim(spec);
    for (double magnitude : {1e-6, 1e-3, 1.0, 1e3, 1e6}) {
      for (int k = 0; k < 4; ++k) {
        Vector x0(2);
        x0 << g(rng), g(rng);
        x0 *= magnitude / x0.norm();
        const auto res = sim.run(x0, 1);
        ASSERT_EQ(res.status, RunStatus::settled) << res.message << " T=" << T;
        EXPECT_NEAR(res.settling_time, T, 1e-10 * T) << "T=" << T << " |x0|=" << magnitude;
        EXPECT_LE(res.settling_time_error_bound, 2e-12 * T);
        EXPECT_EQ(res.arrival_times.size(), 1u);
        EXPECT_TRUE(res.exit_times.empty());
      }
    }
  }
}

// The trajectory matches the closed form (simulation/nominal_closed_form.hpp), in two ways.
//  (1) Shape, at equal homogeneous time: each sample's own r_k = ||x/||x0|| ||_d gives the time
//      t(r_k) = T (1 - r_k) of the closed form, and the error is measured in the homogeneous sense,
//      ||d(-ln r_k) (x_k - x_true)|| / ||x0||: relative to the size the state has in each
//      homogeneous direction. Tolerance 1e-9 (the required accuracy) on every sample before T.
//  (2) At equal t: ||x_k - x_true(t_k)||_2 / ||x_true(t_k)||_2 <= 1e-9 while r >= 0.1. Closer to T
//      an absolute time error delta_t (~5e-12 T at the default rtol 1e-12) alone gives a relative error
//      delta_t / (T - t), because the state there is a function of T - t: that is a property of
//      the time axis, not of the trajectory, and (1) covers it.
//  And r_k itself: |r_k - (1 - t_k/T)| <= 1e-10 (absolute; it is delta_t / T).
TEST(Simulator, NominalTrajectoryMatchesClosedForm) {
  for (double T : {0.01, 1.0, 100.0}) {
    for (double magnitude : {1e-6, 1.0, 1e6}) {
      const auto d = oscillator(T);
      auto spec = nominal_spec(d, control::ControllerKind::ct);
      spec.output.sample_period = T / 1000.0;
      Simulator sim(spec);
      Vector x0(2);
      x0 << 0.6 * magnitude, -0.8 * magnitude;
      const auto res = sim.run(x0, 1);
      ASSERT_EQ(res.status, RunStatus::settled);
      ASSERT_EQ(res.t.size(), 1501);
      const math::Dilation dil(d.Gd);
      const double n0 = pt_norm(d, x0);
      double worst_shape = 0, worst_plain = 0, worst_r = 0;
      for (Eigen::Index k = 0; k < res.t.size(); ++k) {
        const double t = res.t[k];
        if (t >= res.settling_time) {
          EXPECT_EQ(res.x.col(k).norm(), 0.0) << "t=" << t;  // held at the origin
          continue;
        }
        if (t >= T) {  // in [T, t_s): t_s - T <= 1e-10 T (previous test), so r <= 1e-10
          EXPECT_LE(res.r[k], 1e-10) << "t=" << t;
          continue;
        }
        const double rk = res.r[k];
        const Vector same_r = nominal_closed_form(d, x0, T * (1.0 - rk));
        const Vector e = dil.matrix(-std::log(rk)) * (res.x.col(k) - same_r);
        worst_shape = std::max(worst_shape, pt_norm(d, e) / n0);
        const double r = 1.0 - t / T;
        const Vector same_t = nominal_closed_form(d, x0, t);
        if (r >= 0.1)
          worst_plain = std::max(worst_plain, (res.x.col(k) - same_t).norm() / same_t.norm());
        worst_r = std::max(worst_r, std::abs(rk - r));
      }
      EXPECT_LE(worst_shape, 1e-9) << "T=" << T << " magnitude=" << magnitude;
      EXPECT_LE(worst_plain, 1e-9) << "T=" << T << " magnitude=" << magnitude;
      EXPECT_LE(worst_r, 1e-10) << "T=" << T << " magnitude=" << magnitude;
    }
  }
}

// Nominally ||x(t)|| <= ||x0|| (Lyapunov stability, proof of Theorem thm:PT_hom_control), in the
// norm of Theorem 1, part 3. Tolerance 1e-12 relative: rounding of the sampled states.
TEST(Simulator, NominalNormNeverExceedsInitialNorm) {
  const auto d = oscillator(1.0);
  Simulator sim(nominal_spec(d, control::ControllerKind::ct));
  for (double angle = 0; angle < 3.1; angle += 0.5) {
    Vector x0(2);
    x0 << std::cos(angle), std::sin(angle);
    const auto res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled) << res.message;
    ASSERT_EQ(res.t.size(), 151);  // samples every T/100 on [0, 1.5 T]
    const double n0 = pt_norm(d, x0);
    for (Eigen::Index k = 0; k < res.t.size(); ++k)
      EXPECT_LE(pt_norm(d, res.x.col(k)), n0 * (1 + 1e-12)) << "t=" << res.t[k];
  }
}

// u_pt settles at T too (Theorem thm:PT_hom_control).
TEST(Simulator, PtSettlesAtT) {
  const auto d = oscillator(1.0);
  auto spec = nominal_spec(d, control::ControllerKind::pt);
  spec.output.keep_samples = false;
  Simulator sim(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  const auto res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::settled);
  EXPECT_NEAR(res.settling_time, 1.0, 1e-10);
}

// u_fxt: settling time T for ||x0|| >= 1 and T ||x0||_d for ||x0|| < 1
// (Theorem thm:FxT_hom_control). ||x0||_d is computed independently with HomogeneousNorm.
// Tolerance 1e-10 T as above.
TEST(Simulator, FxtSettlingTimeFunction) {
  const auto d = oscillator(1.0);
  auto spec = nominal_spec(d, control::ControllerKind::fxt);
  spec.output.keep_samples = false;
  Simulator sim(spec);
  const math::HomogeneousNorm norm(math::Dilation(d.Gd), d.PT);
  for (double scale : {1e-4, 0.05, 0.3, 0.9, 1.0, 3.0, 1e3}) {
    Vector x0(2);
    x0 << 0.6, 0.8;
    x0 *= scale / pt_norm(d, x0);
    const auto res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled);
    const double expected = scale >= 1.0 ? 1.0 : norm.evaluate(x0).value;
    EXPECT_NEAR(res.settling_time, expected, 1e-10) << "||x0|| = " << scale;
  }
}

// A matched disturbance B gamma with ||B gamma|| <= ||x0|| lambda / (2 rho T) (eq. pt_gamma,
// lambda = lambda_min(X^{-1/2} G_d X^{1/2} + X^{1/2} G_d^T X^{-1/2})) is rejected and the state
// settles no later than rho T / (rho - 1) (Theorem thm:PT_hom_control_robust). Here T = 1 so
// P_T = X^{-1} and ||.|| is the X^{-1} norm. Checked for a constant and a sinusoidal gamma at the
// bound with rho = 2: settling by rho T/(rho - 1) = 2T, and not before T/(1 + 1/rho) (the same
// proof with the opposite sign: dr/dt >= -(1 + 1/rho)/T). Tolerance 1e-9: integration error.
TEST(Simulator, MatchedDisturbanceWithinBoundSettlesByRhoTOverRhoMinusOne) {
  const auto d = oscillator(1.0);
  Eigen::SelfAdjointEigenSolver<Matrix> es(d.X);
  const Matrix Xh = es.operatorSqrt(), Xmh = es.operatorInverseSqrt();
  const double lambda = math::lambda_min_sym(Xmh * d.Gd * Xh + Xh * d.Gd.transpose() * Xmh);
  const double rho = 2.0;
  Vector x0(2);
  x0 << 0.7, 0.0;
  const double n0 = pt_norm(d, x0);
  const Vector b = d.B.col(0);
  const double gamma_max = n0 * lambda / (2 * rho * 1.0) / pt_norm(d, b);
  for (auto kind : {plant::SignalKind::constant, plant::SignalKind::sinusoid}) {
    auto spec = nominal_spec(d, control::ControllerKind::ct);
    spec.horizon = 3.0;
    spec.disturbance.matched = true;
    spec.disturbance.signal.kind = kind;
    spec.disturbance.signal.amplitude = Vector::Constant(1, gamma_max);
    spec.disturbance.signal.frequency = 5.0;
    Simulator sim(spec);
    const auto res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled) << res.message;
    EXPECT_LE(res.settling_time, rho / (rho - 1) + 1e-9);
    EXPECT_GE(res.settling_time, 1.0 / (1.0 + 1.0 / rho) - 1e-9);
    EXPECT_TRUE(res.exit_times.empty());  // the equivalent control stays inside U0
  }
}

// The sliding mode at the origin: with a constant matched disturbance gamma the equivalent
// control is u_eq = -gamma; U0 = {||x0|| K_T v : v^T P_T v <= 1} (eq. Filippov_regularization)
// contains it iff gamma^2 <= ||x0||^2 (K_T P_T^{-1} K_T^T). A disturbance switched on after
// arrival (a sinusoid phase-shifted so it is small at arrival, then large) must make the state
// leave at the time the equivalent control leaves U0, computed here in closed form.
TEST(Simulator, SlidingModeIsLeftWhenTheEquivalentControlLeavesTheFilippovSet) {
  const auto d = oscillator(1.0);
  Vector x0(2);
  x0 << 0.7, 0.0;
  const double n0 = pt_norm(d, x0);
  const double s = (d.KT * d.PT.inverse() * d.KT.transpose())(0, 0);
  const double gamma_limit = n0 * std::sqrt(s);  // |u_eq| at the boundary of U0
  // gamma(t) = a sin(omega (t - 1)): at most 0.58 gamma_limit before the arrival near t = 1,
  // so that the state still reaches the origin, then exceeding gamma_limit.
  const double omega = 0.5, a = 1.2 * gamma_limit, phi = -0.5;
  auto spec = nominal_spec(d, control::ControllerKind::ct);
  spec.horizon = 3.5;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(1, a);
  spec.disturbance.signal.frequency = omega;
  spec.disturbance.signal.phase = phi;
  Simulator sim(spec);
  const auto res = sim.run(x0, 1);
  ASSERT_GE(res.arrival_times.size(), 1u);
  ASSERT_GE(res.exit_times.size(), 1u);
  // Exit when a |sin(omega (t - 1))| = gamma_limit: t = 1 + asin(1/1.2)/omega. The exit time is
  // located by bisection to ~1e-15 and does not depend on when the hold started (tolerance 1e-9
  // covers the conditioning of the crossing: d/dt of the margin is O(1) there).
  EXPECT_NEAR(res.exit_times.front(), 1.0 + std::asin(1.0 / 1.2) / omega, 1e-9);
  EXPECT_LT(res.arrival_times.front(), res.exit_times.front());
}

// With measurement noise there is no sliding mode: the control is single-valued at x = 0.
// The run must still complete and report a residual of the order of the noise.
TEST(Simulator, NoisyRunCompletesWithoutSliding) {
  const auto d = oscillator(1.0);
  auto spec = nominal_spec(d, control::ControllerKind::ct);
  spec.horizon = 2.0;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(2, 0.01);
  spec.noise.signal.period = 0.01;
  Simulator sim(spec);
  Vector x0(2);
  x0 << 0.7, 0.0;
  const auto res = sim.run(x0, 3);
  EXPECT_EQ(res.status, RunStatus::not_settled);
  EXPECT_TRUE(res.arrival_times.empty());
  EXPECT_GT(res.final_residual, 0.0);
  EXPECT_LT(res.final_residual, 0.5);  // ISS: bounded by a gain times the noise (Theorem 2)
  // The same seed gives the same run, bit for bit.
  const auto again = sim.run(x0, 3);
  EXPECT_EQ(again.final_residual, res.final_residual);
  EXPECT_EQ(again.steps, res.steps);
}

TEST(Simulator, BadInputIsRejected) {
  const auto d = oscillator(1.0);
  auto spec = nominal_spec(d, control::ControllerKind::ct);
  spec.horizon = -1;
  EXPECT_THROW(Simulator{spec}, math::InputError);
  spec = nominal_spec(d, control::ControllerKind::ct);
  spec.integrator.rtol = 0;
  EXPECT_THROW(Simulator{spec}, math::InputError);
  spec = nominal_spec(d, control::ControllerKind::ct);
  Simulator sim(spec);
  Vector bad(2);
  bad << std::nan(""), 0;
  EXPECT_THROW(sim.run(bad, 1), math::InputError);
  EXPECT_THROW(sim.run(Vector::Ones(3), 1), math::InputError);
}

// A solver failure is a status, not an exception: max_steps too small.
TEST(Simulator, SolverFailureIsAStatus) {
  const auto d = oscillator(1.0);
  auto spec = nominal_spec(d, control::ControllerKind::ct);
  spec.integrator.max_steps = 3;
  Simulator sim(spec);
  Vector x0(2);
  x0 << 0.2, 0;
  const auto res = sim.run(x0, 1);
  EXPECT_EQ(res.status, RunStatus::solver_failure);
  EXPECT_THAT(res.message, ::testing::HasSubstr("max_steps"));
}

// The linear feedback never reaches the origin in finite time: no arrival, epsilon-settling only.
TEST(Simulator, LinearFeedbackDoesNotSettleExactly) {
  const auto d = oscillator(1.0);
  auto spec = nominal_spec(d, control::ControllerKind::lin);
  spec.horizon = 10.0;  // A + B(K0 + K_T) has eigenvalues -1.5 +- 1.8i: r <= 1e-3 well before
  Simulator sim(spec);
  Vector x0(2);
  x0 << 0.2, 0;
  const auto res = sim.run(x0, 1);
  EXPECT_EQ(res.status, RunStatus::not_settled);
  EXPECT_TRUE(std::isnan(res.settling_time));
  EXPECT_FALSE(std::isnan(res.epsilon_settling_times[0]));  // r <= 1e-3 reached
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// Dense samples and statistics-only runs are the same integration: the feedback is evaluated at
// the samples on a copy of the run's controller workspace (controller.hpp), so the outcomes are
// bitwise equal (ptsim replay relies on it). Checked on a nominal and a noisy u_ct run (polar
// phase, and the physical phase after the noise hand-over) and a noisy lin run (the physical
// phase of a law continuous at the origin, whose samples also take r from their own norm).
TEST(Simulator, KeptSamplesDoNotChangeTheRunBitwise) {
  struct Case {
    control::ControllerKind kind;
    bool noisy;
  };
  for (const Case c : {Case{control::ControllerKind::ct, false}, Case{control::ControllerKind::ct, true},
                       Case{control::ControllerKind::lin, true}}) {
    const bool noisy = c.noisy;
    auto spec = nominal_spec(oscillator(1.0), c.kind);
    if (noisy) {
      spec.noise.signal.kind = plant::SignalKind::random;
      spec.noise.signal.amplitude = Vector::Constant(2, 1e-3);
      spec.noise.signal.period = 0.01;
    }
    spec.output.sample_period = 0.001;
    Simulator with(spec);
    spec.output.keep_samples = false;
    Simulator without(spec);
    Vector x0(2);
    x0 << 0.3, -0.2;
    const RunResult a = with.run(x0, 9), b = without.run(x0, 9);
    SCOPED_TRACE(to_string(c.kind) + (noisy ? ", noisy" : ", nominal"));
    // The noisy runs chatter about the origin up to the horizon (the physical phase).
    EXPECT_EQ(a.status, noisy ? RunStatus::not_settled : RunStatus::settled) << a.message;
    EXPECT_EQ(a.status, b.status);
    EXPECT_EQ(a.steps, b.steps);
    EXPECT_EQ(a.events, b.events);
    EXPECT_EQ(std::memcmp(&a.settling_time, &b.settling_time, sizeof(double)), 0);
    // The final residual is the sup of ||x|| over the step ends and the samples in the final
    // window (run_recorder.hpp): the run with samples takes it over more points of the same
    // trajectory, so it is >= (equal when the sup is at a step end, as for the u_ct runs).
    EXPECT_GE(a.final_residual, b.final_residual);
    if (c.kind == control::ControllerKind::ct) {
      EXPECT_EQ(std::memcmp(&a.final_residual, &b.final_residual, sizeof(double)), 0);
    }
    EXPECT_EQ(a.epsilon_settling_times.size(), b.epsilon_settling_times.size());
    for (std::size_t j = 0; j < a.epsilon_settling_times.size(); ++j)
      EXPECT_EQ(std::memcmp(&a.epsilon_settling_times[j], &b.epsilon_settling_times[j],
                            sizeof(double)), 0);
  }
}

// With output.sampling log_to_T the arrival instant is a sample of its own (output_grid.hpp):
// t = settling_time exactly (the same double), x = 0 and r = 0 there, while the samples with
// T - t >= 1e-11 T still have x != 0 (the arrival event fires at r = arrival_threshold = 1e-12,
// i.e. T - t ~ 1e-12 T; grid samples between it and t_s, within the extrapolated remaining time,
// are held at 0 as before; t_s is T to ~1e-11 T). Ground truth: the grid itself (output_sample_times) for the
// other samples, which must be exactly the grid's, in order, with t_s inserted once. A uniform
// grid gets no such sample (its samples are exactly output_sample_times).
TEST(Simulator, LogToTSamplesTheArrivalInstantItself) {
  auto spec = nominal_spec(oscillator(1.0), control::ControllerKind::ct);
  spec.horizon = 2.0;
  spec.output.sample_period = 0.001;
  spec.output.sampling = OutputSampling::log_to_T;
  Vector x0(2);
  x0 << 0.2, 0;
  const RunResult r = Simulator(spec).run(x0, 1);
  ASSERT_EQ(r.status, RunStatus::settled) << r.message;
  const std::vector<double> grid = output_sample_times(spec.output, spec.design.T, spec.horizon);
  // t_s may itself be a grid time: the exact t_s = T is one (the nominal ct run in the rotating
  // frame lands on it to the last bit), and then that grid sample is the arrival's.
  const bool on_grid = std::find(grid.begin(), grid.end(), r.settling_time) != grid.end();
  ASSERT_EQ(r.t.size(), static_cast<Eigen::Index>(grid.size()) + (on_grid ? 0 : 1));
  Eigen::Index k_s = -1;
  for (Eigen::Index k = 0; k < r.t.size(); ++k)
    if (r.t[k] == r.settling_time) k_s = k;
  ASSERT_GT(k_s, 0) << "no sample at t_s = " << r.settling_time;
  EXPECT_TRUE(r.x.col(k_s).isZero(0));
  EXPECT_EQ(r.r[k_s], 0.0);
  for (Eigen::Index k = 0; k < k_s; ++k)
    if (r.t[k] <= spec.design.T * (1 - 1e-11)) {
      EXPECT_GT(r.x.col(k).norm(), 0.0) << "t = " << r.t[k];
    }
  for (Eigen::Index k = k_s; k < r.t.size(); ++k) EXPECT_TRUE(r.x.col(k).isZero(0)) << "t = " << r.t[k];
  std::vector<double> others;
  for (Eigen::Index k = 0; k < r.t.size(); ++k)
    if (k != k_s || on_grid) others.push_back(r.t[k]);
  EXPECT_EQ(others, grid);

  spec.output.sampling = OutputSampling::uniform;
  const RunResult u = Simulator(spec).run(x0, 1);
  const std::vector<double> uniform = output_sample_times(spec.output, spec.design.T, spec.horizon);
  EXPECT_EQ(std::vector<double>(u.t.data(), u.t.data() + u.t.size()), uniform);
}

}  // namespace
}  // namespace ptsim::simulation
