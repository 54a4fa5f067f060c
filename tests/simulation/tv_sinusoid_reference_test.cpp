// The time-varying baseline tv at its default freeze (1e-6 T before T) under a sinusoidal
// disturbance q2 (tools/plant_audit.py's matched and unmatched conditions) against an independent
// reference. The engine solves tv before its freeze in s = -ln(1 - t/T), z = d(s) x, exactly per
// sub-step for the interpolated forcing (simulator.cpp, Run::tv_phase; a matrix exponential of a
// Jordan chain); the reference integrates the same loop
//     x' = (A + B (K0 + K_T d(-ln(1 - t/T)))) x + q2(t)      (d(-ln f) after the freeze)
// in physical time t by the 3-stage Radau IIA collocation method (order 5, L-stable: the loop's
// rates ~rho(M)/(T - t) are stiff near the freeze), in long double, with steps kappa (T - t)
// before the freeze (geometric towards it) and kappa (T - t_f + t - t_f) after it, hitting every
// sample time. No exponential, no s, no interpolation: what it shares with the engine is the
// law's formula and the coordinates xi where G_d = diag(lambda) (a similarity, homogeneous_
// coordinates.hpp), in which d(s) = diag(e^{lambda s}). Why long double: in double, the gain
// (T - t)^-lambda from t carries a relative rounding ~lambda 1e-16 T / (T - t) = 1e-10 at the
// freeze; in long double (64-bit mantissa) ~1e-13, below the tolerance by far.
// The reference runs at kappa and 2 kappa; their difference (the spread) bounds its error.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
using LVector = Eigen::Matrix<long double, Eigen::Dynamic, 1>;

struct Case {
  std::string plant;
  bool matched;
};

// tools/plant_audit.py's conditions: q2 = B gamma, gamma = 0.1 ||x0|| / T sin(5 t / T) per input
// (matched), or q2 = 1e-2 ||x0|| / T sin(5 t / T) on every component (unmatched); horizon 2 T.
ClosedLoopSpec disturbed(const std::string& plant, bool matched, Vector& x0) {
  const auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) + "/scenarios/plant_" +
                                              plant + ".yaml");
  ClosedLoopSpec spec = scenario::closed_loop_spec(s);
  x0 = s.initial_states.front();
  const double T = spec.design.T, n0 = x0.norm();
  spec.controller.kind = control::ControllerKind::tv;
  spec.horizon = 2.0 * T;
  spec.disturbance.matched = matched;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude =
      Vector::Constant(matched ? spec.design.B.cols() : x0.size(), (matched ? 0.1 : 1e-2) * n0 / T);
  spec.disturbance.signal.frequency = 5.0 / T;
  // Samples geometric in T - t from T / 2 down to 1e-7 T (beyond the freeze), then uniform.
  spec.output.sampling = OutputSampling::log_to_T;
  spec.output.log_start = 0.5;
  spec.output.log_floor = 1e-7;
  spec.output.sample_period = 0.01 * T;
  return spec;
}

// The reference at `times` (sorted) with step factor kappa (the header).
Matrix radau_reference(const ClosedLoopSpec& spec, const Vector& x0, const Eigen::VectorXd& times,
                       long double kappa) {
  const auto c = HomogeneousCoordinates::from_design(spec.design);
  const Eigen::Index n = x0.size();
  const long double T = spec.design.T, t_f = T * (1.0L - spec.controller.tv_freeze_fraction);
  const LMatrix A = c.A.cast<long double>(), B = c.B.cast<long double>(),
                K0 = c.gains.K0.cast<long double>(), KT = c.gains.KT.cast<long double>();
  const LVector lambda = c.lambda.cast<long double>();
  const plant::SignalSpec& q = spec.disturbance.signal;
  const LMatrix map = spec.disturbance.matched ? LMatrix(B)
                                               : LMatrix(c.Phi_inv.cast<long double>());
  const LVector amplitude = q.amplitude.cast<long double>();
  auto loop_matrix = [&](long double t) {
    const long double s = t < t_f ? -std::log1p(-t / T) : -std::log(1.0L - t_f / T);
    const LVector d = (s * lambda.array()).exp();
    return LMatrix(A + B * (K0 + KT * d.asDiagonal()));
  };
  auto forcing = [&](long double t) {
    return LVector(map * amplitude * std::sin(static_cast<long double>(q.frequency) * t +
                                               static_cast<long double>(q.phase)));
  };
  const long double r6 = std::sqrt(6.0L);
  const long double cs[3] = {(4 - r6) / 10, (4 + r6) / 10, 1};
  const long double a[3][3] = {{(88 - 7 * r6) / 360, (296 - 169 * r6) / 1800, (-2 + 3 * r6) / 225},
                               {(296 + 169 * r6) / 1800, (88 + 7 * r6) / 360, (-2 - 3 * r6) / 225},
                               {(16 - r6) / 36, (16 + r6) / 36, 1.0L / 9}};
  Matrix out(n, times.size());
  LVector x = (c.Phi_inv * x0).cast<long double>();
  long double t = 0;
  Eigen::Index k = 0;
  while (k < times.size() && times[k] <= 0) out.col(k++) = c.Phi * x.cast<double>();
  LMatrix S(3 * n, 3 * n);
  LVector r(3 * n);
  while (k < times.size()) {
    long double h = t < t_f ? kappa * (T - t) : kappa * (T - t_f + (t - t_f));
    h = std::min(h, 1e-3L * T);
    long double stop = times[k];
    if (t < t_f) stop = std::min(stop, t_f);
    const bool hit = t + h >= stop;
    if (hit) h = stop - t;
    // (I - h a (x) A(t + c_j h)) X = 1 (x) x + h a (x) f(t + c_j h); x_next = X_3.
    S.setIdentity();
    for (int j = 0; j < 3; ++j) {
      const LMatrix Aj = loop_matrix(t + cs[j] * h);
      const LVector fj = forcing(t + cs[j] * h);
      for (int i = 0; i < 3; ++i) S.block(i * n, j * n, n, n) -= h * a[i][j] * Aj;
      if (j == 0)
        for (int i = 0; i < 3; ++i) r.segment(i * n, n) = x;
      for (int i = 0; i < 3; ++i) r.segment(i * n, n) += h * a[i][j] * fj;
    }
    x = S.partialPivLu().solve(r).tail(n);
    t = hit ? stop : t + h;
    while (k < times.size() && times[k] <= t) out.col(k++) = c.Phi * x.cast<double>();
  }
  return out;
}

class TvSinusoid : public ::testing::TestWithParam<Case> {};

// Tolerance: the for tv, 1e-6 of sup ||x|| (tv's gain ~1e6^lambda at the freeze amplifies
// every difference), and at least 10x the reference's spread (so that the reference's own error
// cannot hide a failure). Measured: matched 4e-15 .. 6e-14 sup ||x||; unmatched 2.7e-14 .. 2.2e-12
// on the double integrator, attitude and fast-mode plants, 3.3e-9 .. 1.3e-8 sup ||x|| on the
// n = 3 plants (worst just after the freeze, t = 0.9999996 .. 0.9999998 T, where ||x|| peaks: 1.7e4 ||x0|| on the DC motor,
// 3.3e9 on the cart-pole; the unmatched q2 is not rejected and the gain at the freeze is
// ~1e6^lambda), reference spreads <= 1e-9 sup ||x||; steps 699 .. 1,250 (the step limit,
// 200,000, before t = 0.99987 T on main fb7864b for every unmatched case).
TEST_P(TvSinusoid, ReachesTheHorizonAndAgreesWithRadauInLongDouble) {
  const Case& cs = GetParam();
  Vector x0;
  const ClosedLoopSpec spec = disturbed(cs.plant, cs.matched, x0);
  ASSERT_EQ(spec.controller.tv_freeze_fraction, 1e-6);
  const RunResult res = Simulator(spec).run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LE(res.steps, 6000);  // the audit at T = 1: 699-1,250 steps (200,000: the limit before)
  const Matrix fine = radau_reference(spec, x0, res.t, 1e-3L);
  const Matrix coarse = radau_reference(spec, x0, res.t, 2e-3L);
  double worst = 0, spread = 0, sup_x = 0, worst_t = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    const double d = (res.x.col(k) - fine.col(k)).norm();
    if (d > worst) {
      worst = d;
      worst_t = res.t[k];
    }
    spread = std::max(spread, (fine.col(k) - coarse.col(k)).norm());
    sup_x = std::max(sup_x, fine.col(k).norm());
  }
  char what[256];
  std::snprintf(what, sizeof what, "%s %s: worst %.3g sup|x| at t = %.9g, spread %.3g, sup|x| %.3g, steps %ld",
                cs.plant.c_str(), cs.matched ? "matched" : "unmatched", worst / sup_x, worst_t,
                spread / sup_x, sup_x, res.steps);
  std::printf("%s\n", what);
  EXPECT_LE(spread, 0.1 * 1e-6 * sup_x) << what;
  EXPECT_LE(worst, 1e-6 * sup_x) << what;
}

// A random 8-state plant whose map into xi cancels (tests/data/random_plant_rand03_unstable_
// complex.yaml): the unmatched q2's component in xi, g = Phi^-1 a, is up to 540 times below
// |Phi^-1| |a|, the size its rounding follows, so the interpolant's check against 1e-14 |g| could
// not be met and the run failed at t = 0.12 ("could not be interpolated", main b550c7c); the
// check is now against |Phi^-1| |a| (Run::tv_phase). Judged like the library's cases above, on
// [0, T/2].
TEST(TvSinusoid, CancellingMapReachesTheHorizonAndAgreesWithRadauInLongDouble) {
  const auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) +
                                              "/tests/data/random_plant_rand03_unstable_complex.yaml");
  ClosedLoopSpec spec = scenario::closed_loop_spec(s);
  const Vector x0 = s.initial_states.front();
  // Over [0, T/2] only: towards the freeze (gain ~1e6^8 there, lambda up to 8) the reference
  // itself breaks down, as on the ten-integrator chain below (horizon 2 T: its two step sizes
  // differ by 100 % of sup ||x|| ~ 3e41, measured; the run reaches the horizon in 4,700 steps).
  spec.horizon = 0.5;
  spec.output.sampling = OutputSampling::uniform;
  spec.output.sample_period = 0.005;
  const RunResult res = Simulator(spec).run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  const Matrix fine = radau_reference(spec, x0, res.t, 1e-3L);
  const Matrix coarse = radau_reference(spec, x0, res.t, 2e-3L);
  double worst = 0, spread = 0, sup_x = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    worst = std::max(worst, (res.x.col(k) - fine.col(k)).norm());
    spread = std::max(spread, (fine.col(k) - coarse.col(k)).norm());
    sup_x = std::max(sup_x, fine.col(k).norm());
  }
  std::printf("rand03 unmatched: worst %.3g sup|x|, spread %.3g, sup|x| %.3g, steps %ld\n",
              worst / sup_x, spread / sup_x, sup_x, res.steps);
  EXPECT_LE(spread, 0.1 * 1e-6 * sup_x);
  EXPECT_LE(worst, 1e-6 * sup_x);
}

// The ten-integrator chain (README, known limits: z spans e^{9 s}): measured, not asserted.
// Measured: both conditions reach the horizon (7,143 steps); this reference itself overflows
// (sup ||x|| inf, its gain ~1e6^9 at the freeze), so the run's accuracy is not established.
TEST(TvSinusoidChain, DISABLED_Measure) {
  for (const bool matched : {false, true}) {
    Vector x0;
    const ClosedLoopSpec spec = disturbed("integrator_chain_10", matched, x0);
    const RunResult res = Simulator(spec).run(x0, 1);
    const Matrix fine = radau_reference(spec, x0, res.t, 1e-3L);
    const Matrix coarse = radau_reference(spec, x0, res.t, 2e-3L);
    double worst = 0, spread = 0, sup_x = 0, worst_t = 0;
    for (Eigen::Index k = 0; k < res.t.size(); ++k) {
      const double d = (res.x.col(k) - fine.col(k)).norm();
      if (d > worst) worst = d, worst_t = res.t[k];
      spread = std::max(spread, (fine.col(k) - coarse.col(k)).norm());
      sup_x = std::max(sup_x, fine.col(k).norm());
    }
    std::printf("chain %s: %s, worst %.3g sup|x| at t = %.9g, spread %.3g, sup|x| %.3g, steps %ld\n",
                matched ? "matched" : "unmatched", to_string(res.status), worst / sup_x, worst_t,
                spread / sup_x, sup_x, res.steps);
  }
}

INSTANTIATE_TEST_SUITE_P(
    AuditPlants, TvSinusoid,
    ::testing::Values(Case{"dc_motor", false}, Case{"dc_motor", true}, Case{"cart_pole", false},
                      Case{"cart_pole", true}, Case{"stiff", false}, Case{"stiff", true},
                      Case{"triple_integrator", false}, Case{"triple_integrator", true},
                      Case{"double_integrator", false}, Case{"double_integrator", true},
                      Case{"spacecraft_attitude", false}, Case{"spacecraft_attitude", true},
                      Case{"fast_mode", false}, Case{"fast_mode", true}),
    [](const ::testing::TestParamInfo<Case>& info) {
      return info.param.plant + (info.param.matched ? "_matched" : "_unmatched");
    });

}  // namespace
}  // namespace ptsim::simulation
