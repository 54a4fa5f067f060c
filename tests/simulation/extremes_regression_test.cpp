// Noisy runs outside the audit's grid (tools/plant_audit.py --T 1e-3,1e3, --x0-scale, noise at and
// above ||x0||; the extremes audit of 2026-12-25): each test is one failure it found, fixed,
// checked against the independent physical-time reference of noise_reference.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include <unsupported/Eigen/MatrixFunctions>

#include "design/prescribed_time_design.hpp"
#include "noise_reference.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "control/controller.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/nominal_closed_form.hpp"
#include "simulation/seeds.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using testing::Agreement;
using testing::compare_with_reference;
using testing::describe;

// A shipped scenario at prescribed time T (designed anew), x0 its first initial state.
struct Scenario {
  ClosedLoopSpec spec;
  Vector x0;
};

Scenario shipped_at(const std::string& file, double T) {
  auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) + "/scenarios/" + file);
  s.T = T;
  return Scenario{scenario::closed_loop_spec(s), s.initial_states.front()};
}

// A switch surface of the law met in the physical phase, then met again at the restart that
// followed it: the paper's oscillator under u_ct at T = 1,000 (its gains' K0 x cancels the
// oscillation, so a held noise value acts as a constant input of ~1e-3 ||x0|| against the loop's
// rate ~||x0|| / T^2 and swings x_hat back out to u_ct's switch r = 1 (eq. PT_hom_control_robust's
// min{1, .}) at t = 32.36, before T). The restart there found the surface's root again ~5e-19 of
// sigma on (its function's rounding at the restart point), restarted again, and so on until the
// step limit at t = 32.3609 (200,001 steps; tools/plant_audit.py --T 1e3, noise 1e-3 ||x0|| held
// 1e-2 T, seed 1). The polar phase steps through such a repeat (kSwitchRepeatWindow); now the
// physical phase too. Measured over [0, 100] (4 crossings of held values, the switch at 32.36):
// 246 steps, worst 3.8e-12 ||x0|| against the reference (BDF in t, fresh at every jump, rtol 1e-15:
// it knows no switch surfaces), spread 5.6e-13; bound issue 12 item 3's 1e-7 ||x0||. Over 2 T
// the audit's run takes 2,605 steps (budget 6,000).
TEST(NoiseExtremes, SwitchSurfaceRightAfterAPhysicalRestartIsSteppedThrough) {
  Scenario sc = shipped_at("oscillator_nominal.yaml", 1000.0);
  ClosedLoopSpec spec = sc.spec;
  spec.controller.kind = control::ControllerKind::ct;
  spec.horizon = 100.0;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(sc.x0.size(), 1e-3 * sc.x0.norm());
  spec.noise.signal.period = 10.0;
  spec.output.sampling = OutputSampling::uniform;
  spec.output.sample_period = 5.0;
  spec.output.final_window = 0.5;
  spec.integrator.error_estimate = false;
  spec.integrator.max_steps = 20'000;  // without the fix the run spends them all at t = 32.3609
  testing::ReferenceSettings reference;
  reference.rtol = 1e-3 * spec.integrator.rtol;
  reference.atol = 1e-5 * spec.integrator.atol;
  const Agreement a = compare_with_reference(spec, sc.x0, run_seed(1, 0), reference);
  SCOPED_TRACE(describe(a));
  ASSERT_TRUE(a.reference_ok) << a.reference_failure;
  ASSERT_EQ(a.status, RunStatus::not_settled) << a.message;
  EXPECT_LT(a.reference_spread, 1e-8 * sc.x0.norm());
  EXPECT_LT(a.worst, 1e-7 * sc.x0.norm());
  EXPECT_LE(a.run_steps, 1'000);
}

// `spec` under tv with the input delay tau to the horizon, samples every 1e-3 (uniform), no
// error estimate: the delayed tv cases below.
ClosedLoopSpec delayed_tv_sampled(ClosedLoopSpec spec, double tau, double horizon) {
  spec.controller.kind = control::ControllerKind::tv;
  spec.delay.tau = tau;
  spec.horizon = horizon;
  spec.output.sampling = OutputSampling::uniform;
  spec.output.sample_period = 1e-3;
  spec.integrator.error_estimate = false;
  return spec;
}

// The time-varying baseline's numerical zero under a long delay on an unstable plant: the cart-pole
// (scenarios/plant_cart_pole.yaml, pole eigenvalue 4.646) at T = 1 with tau = 4 T (--tau 4). The
// predictor loop's y reaches r < 1e-150 at t_z = 1.00022 (u_tv frozen at T - 1e-6 T, gains ~1e6)
// and is 0 from then on, so x(t) = y(t - tau) = 0 for t >= t_z + tau (proof of Theorem
// thm:PT_predictor, q2 = 0): the reference here is that identity. The plant, propagated
// open-loop from the history of u, instead kept the rounding of the cancellation of terms of
// max ||y|| = 4.5e8 = 2.0e9 ||x0|| (max|u| 2.7e9), grown by e^{4.646 t}: ||x|| = 0.25 = 1.1 ||x0||
// at t = 5.5, final residual (sup ||x|| over the final window) 2.55 = 11.4 ||x0|| at t = 6, under
// status not_settled, within the identity's tolerance (max(1e-3, eps max ||e^{A r}||_F)
// max ||y||), i.e. silently. Now the numerical zero
// is an arrival for the plant, as pt's, ct's and fxt's are: x = 0 exactly from t_z + tau (the
// snap's own check, ||x(t_z + tau-)|| <= 1e-3 max ||y||, still guards it). The identity before
// t_z + tau is unchanged (checked at t = 5: x(5) against y(1), 2e-4 relative, as before).
TEST(DelayExtremes, TimeVaryingNumericalZeroIsTheDelayedPlantsArrival) {
  Scenario sc = shipped_at("plant_cart_pole.yaml", 1.0);
  const ClosedLoopSpec spec = delayed_tv_sampled(sc.spec, 4.0, 6.0);
  const RunResult res = make_simulator(spec)->run(sc.x0, run_seed(1, 0));
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  ASSERT_NE(res.message.find("numerical zero"), std::string::npos) << res.message;
  const double t_z = std::atof(res.message.substr(res.message.find("t = ") + 4).c_str());
  EXPECT_NEAR(t_z, 1.00022, 1e-5);
  double y_sup = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) y_sup = std::max(y_sup, res.y.col(k).norm());
  Eigen::Index checked = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    const double t = res.t[k];
    if (t > t_z + spec.delay.tau) {
      EXPECT_EQ(res.x.col(k).norm(), 0.0) << "t = " << t;
      ++checked;
    } else if (std::abs(t - 5.0) < 1e-9) {
      const Eigen::Index j = k - 4000;  // t - tau on the same grid
      ASSERT_NEAR(res.t[j], 1.0, 1e-9);
      EXPECT_LT((res.x.col(k) - res.y.col(j)).norm(), 1e-3 * res.y.col(j).norm() + 1e-12 * y_sup);
    }
  }
  EXPECT_GT(checked, 900);
  EXPECT_EQ(res.message.find("not resolved"), std::string::npos) << res.message;
}

// Where no snap comes before the horizon, the final x of lin / tv under a delay can still be the
// open-loop plant's rounding, far above the state it should be: a six-integrator chain (x' = A x
// + e6 u, A the shift) under tv at T = 1, tau = T, from e1. Its y reaches r < 1e-150 in the
// linear phase's last sub-step (recognised at the horizon t = 3, so no snap), and x(3) is
// 2.0e-7 ||x0|| against x(3) = y(2) = 0 of the identity (max|u| 9.1e5; 7 integrators 4.2e-5,
// 10 integrators 4.67 ||x0||), within the identity's tolerance max(1e-3, eps kappa) max ||y||.
// The run's message now says that x is not resolved there and what y(t - tau) is (status and
// samples unchanged); a resolved end (the cart-pole's snap above) says nothing.
TEST(DelayExtremes, UnresolvedFinalStateOfTheDelayedPlantIsSaid) {
  const int n = 6;
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1.0;
  B(n - 1, 0) = 1.0;
  ClosedLoopSpec plain;
  plain.design = design::design_prescribed_time(A, B, 1.0);
  const ClosedLoopSpec spec = delayed_tv_sampled(plain, 1.0, 3.0);
  const Vector x0 = Vector::Unit(n, 0);
  const RunResult res = make_simulator(spec)->run(x0, run_seed(1, 0));
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  const Eigen::Index last = res.t.size() - 1;
  ASSERT_NEAR(res.t[last], 3.0, 1e-12);
  const double d = res.x.col(last).norm();
  EXPECT_GT(d, 1e-9);  // the open-loop rounding kept (y(2) = 0)
  EXPECT_EQ(res.y.col(last - 1000).norm(), 0.0);
  EXPECT_NE(res.message.find("x is not resolved at the end"), std::string::npos) << res.message;
}

// The random stiff plant rand04_stiff (tests/data/random_plant_rand04_stiff.yaml; eigenvalues of A
// -0.51 .. -7,135), law and condition set by the test.
Scenario stiff_random_plant(control::ControllerKind kind) {
  const auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) +
                                              "/tests/data/random_plant_rand04_stiff.yaml");
  Scenario sc{scenario::closed_loop_spec(s), s.initial_states.front()};
  sc.spec.controller.kind = kind;
  return sc;
}

// tv without noise or disturbance on rand04_stiff at T = 1: its loop in s = -ln(1 - t/T) turns at
// |mu| = 364 per unit s (kTvNominalTurnRate), and the stepped method reached the step limit at
// t = 0.999905, before the freeze (main dff9f9d: 130,508 Adams steps in sigma to the hand-over,
// then BDF in t). The run now takes the exact solution in s to the freeze. The truth: along the
// nominal u_ct trajectory from x0 (||x0 / ||x0|| ||_d = 1) ||x / ||x0|| ||_d = 1 - t/T, so u_ct's
// gain K0 + K_T d(-ln ||x / ||x0|| ||_d) is tv's K0 + K_T d(s) there, and tv's trajectory is u_ct's
// closed form (nominal_closed_form.hpp) up to the freeze. Measured: worst 3.3e-10 sup ||x|| over
// the samples t <= T (1 - 1e-6), sup ||x|| = 3.8e2 ||x0|| (the design's transient), 2 steps. The
// bound 1e-9 sup ||x|| is the problem's own conditioning, not the method's: the design's
// matrices in double (|A0| = 3.5e4 in x) perturb the loop by ~eps |A0| T per unit s, grown by the
// transient (~4e-8 absolute); a 40-digit exponential (mpmath) of the same double design differs
// from the run by 1.3e-10 sup ||x||, from the closed form by about as much. Horizon T: the frozen
// loop after it (the linear phase, ~8e5 sub-steps to the numerical zero) is not what is tested.
TEST(StiffRandomPlant, TimeVaryingNominalIsTheClosedFormToTheFreeze) {
  Scenario sc = stiff_random_plant(control::ControllerKind::tv);
  sc.spec.horizon = sc.spec.design.T;
  const RunResult res = make_simulator(sc.spec)->run(sc.x0, run_seed(1, 0));
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  const double t_freeze = sc.spec.design.T * (1.0 - sc.spec.controller.tv_freeze_fraction);
  double worst = 0, sup_x = 0;
  Eigen::Index checked = 0;
  for (Eigen::Index k = 0; k < res.t.size() && res.t[k] <= t_freeze; ++k, ++checked) {
    const Vector truth = nominal_closed_form(sc.spec.design, sc.x0, res.t[k]);
    worst = std::max(worst, (res.x.col(k) - truth).norm());
    sup_x = std::max(sup_x, truth.norm());
  }
  std::printf("rand04_stiff tv nominal: worst %.3g sup|x|, sup|x| %.3g, steps %ld\n", worst / sup_x,
              sup_x, res.steps);
  EXPECT_EQ(checked, 1000);
  EXPECT_LT(worst, 1e-9 * sup_x);
  EXPECT_LE(res.steps, 10);
}

// u_ct under the input delay tau = T/4 on rand04_stiff at T = 1 (tools/plant_audit.py's delay
// condition): the predictor loop is observed (its ControlHistory), so it kept the fixed frame, and
// its nominal flow turns at 364 rad per unit sigma (~1,600 turns to the arrival): 149,407 Adams
// steps and a settling time 1.03e-10 T off T + tau (main dff9f9d), above the engine's 1e-10 T.
// It now takes the rotating frame (kObservedRotatingTurnRate). The truth: the predictor y obeys
// the nominal loop from y0 = e^{A tau} x0 (eq. predictor), so y(t) is u_ct's closed form from y0
// (nominal_closed_form.hpp) and settles at T exactly (Theorem thm:PT_hom_control), x at T + tau.
// Measured: settling time 8e-15 T below T + tau, y within 4.2e-10 sup ||y|| of the closed form
// (the problem's own conditioning on this design, see the test above), 4,571 steps.
TEST(StiffRandomPlant, DelayedCtSettlesAtTPlusTau) {
  Scenario sc = stiff_random_plant(control::ControllerKind::ct);
  ClosedLoopSpec& spec = sc.spec;
  spec.delay.tau = 0.25 * spec.design.T;
  spec.horizon = 2.0 * spec.design.T + spec.delay.tau;
  const RunResult res = make_simulator(spec)->run(sc.x0, run_seed(1, 0));
  ASSERT_EQ(res.status, RunStatus::settled) << res.message;
  const double T = spec.design.T;
  const double tolerance = spec.design.certificate.settling_rate_error * T +
                           res.settling_time_error_bound + 10 * spec.integrator.rtol * T;
  EXPECT_NEAR(res.settling_time, T + spec.delay.tau, tolerance);
  EXPECT_LT(tolerance, 2e-11 * T);  // the premise: the failure (1.03e-10 T) lies outside
  const Vector y0 = (spec.design.A * spec.delay.tau).exp() * sc.x0;
  double worst = 0, y_sup = 0;
  for (Eigen::Index k = 0; k < res.t.size() && res.t[k] < T; ++k) {
    const Vector truth = nominal_closed_form(spec.design, y0, res.t[k]);
    worst = std::max(worst, (res.y.col(k) - truth).norm());
    y_sup = std::max(y_sup, truth.norm());
  }
  std::printf("rand04_stiff ct delayed: settling %.17g, y worst %.3g sup|y|, steps %ld\n",
              res.settling_time, worst / y_sup, res.steps);
  EXPECT_LT(worst, 1e-9 * y_sup);
  EXPECT_LE(res.steps, 10'000);
}

// tv under held measurement noise (1e-6 ||x0|| held T/100) on rand04_stiff: after the freeze the
// frozen loop turns at 3.6e8 rad per T, and its linear phase's state settled within ~1.8e-5 T of
// each jump to a rounding floor 2.0e-13 of the rest point (balanced norm), above
// LinearSegmentPropagator::kAtRest = 1e-13, so every held value was sub-stepped at 1/64 turn
// (~3.7e7 sub-steps each): the run did not end (main 95e7fe5), then stopped at the sub-step limit
// with solver_failure (main ffdfc84, at t = 1.00004 under max_steps 200). That floor is the
// rounded map's fixed point (I - E)^{-1} r (LinearSegmentPropagator::rest_floor), now part of
// the at-rest test. The truth: the rest point x* = -A_f^{-1} B K_f q of each held value q,
// solved here in long double (in xi, A_f = A + B K_f with the law's frozen gain; full pivoting, no
// exponential, no balancing: partial pivoting on this graded A_f was 132x off). Checked at the
// samples of the held values after T, each >= 1e-3 T after its jump (~1,500 decay times of the
// slowest mode, Re lambda = -1.5e6 / T): measured 0 (the run's state is that rest point rounded
// to double at all 100 samples; a 50-digit mpmath solve of the same matrices: <= 9e-17 ||x*|| at
// every hold's end). Bound 1e-13 ||x*||; with the remainder E x + F b of before instead of
// LinearSegmentPropagator::advance_at_rest the same run is 9.4e5 ||x*|| off in plant coordinates
// (F b's rounding, 1.2e-10 in the balanced norm, lands on components that D scales by ~1e11).
// (The physical-time reference of noise_reference.hpp is not the truth here: its long-double
// closed form of the frozen loop was 4.5e-4 ||x*|| off in the held value [1.05, 1.06) T.)
// Steps: one per held value (111); sub-steps 635,361, ~6.6e4 per held value after the freeze
// (the transient to the floor, 1.8e-5 T at 1/64 turn = 2.7e-10 T); bound 1e5 per held value.
// 0.2 s.
TEST(StiffRandomPlant, TimeVaryingHeldNoiseReachesTheHorizonAtTheHeldRestPoints) {
  Scenario sc = stiff_random_plant(control::ControllerKind::tv);
  ClosedLoopSpec& spec = sc.spec;
  const double T = spec.design.T;
  spec.horizon = 1.1 * T;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(sc.x0.size(), 1e-6 * sc.x0.norm());
  spec.noise.signal.period = 1e-2 * T;
  const std::uint64_t seed = run_seed(1, 0);
  const RunResult res = make_simulator(spec)->run(sc.x0, seed);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;  // the horizon reached
  const double held_values = spec.horizon / spec.noise.signal.period;
  EXPECT_LE(res.steps, std::lround(held_values) + 1);
  EXPECT_LE(res.rhs_evaluations, static_cast<long>(1e5 * held_values));

  using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  using LVector = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
  const auto c = HomogeneousCoordinates::from_design(spec.design);
  const Matrix BK =
      c.B * control::make_controller(c.law_options(spec.controller), c.gains)->linear_gain();
  const Eigen::FullPivLU<LMatrix> A_f((c.A + BK).cast<long double>());
  plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), sc.x0.size());
  q1.prepare(spec.horizon);
  Vector q(sc.x0.size());
  double worst = 0;
  Eigen::Index checked = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    const double t = res.t[k], holds = t / spec.noise.signal.period;
    if (t < T + 1e-3 * T) continue;
    // The value held on the stretch the sample closes or lies in (a sample at a jump is the
    // previous held value's end).
    q1.value(std::abs(holds - std::round(holds)) < 1e-6 ? t - 1e-3 * T : t, q);
    const LVector b = (BK * (c.Phi_inv * q)).cast<long double>();
    const Vector rest = c.Phi * Vector(LVector(-A_f.solve(b)).cast<double>());
    worst = std::max(worst, (res.x.col(k) - rest).norm() / rest.norm());
    ++checked;
  }
  std::printf("rand04_stiff tv held noise: steps %ld, sub-steps %ld, worst %.3g ||x*|| (%ld samples)\n",
              res.steps, res.rhs_evaluations, worst, static_cast<long>(checked));
  EXPECT_GE(checked, 90);
  EXPECT_LT(worst, 1e-13);
}

}  // namespace
}  // namespace ptsim::simulation
