// The polar phase in the rotating frame (rotating_frame.hpp) against the fixed frame and the
// closed form of the nominal loop (simulation/nominal_closed_form.hpp, the ground truth).
#include "simulation/rotating_frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "control/homogeneous_flow.hpp"
#include "math/dilation.hpp"
#include "math/homogeneous_norm.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/nominal_closed_form.hpp"
#include "simulation/polar_closed_loop.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

ClosedLoopSpec spec_for(const design::PrescribedTimeDesign& d, control::ControllerKind kind,
                        IntegrationFrame frame) {
  ClosedLoopSpec spec;
  spec.design = d;
  spec.controller.kind = kind;
  spec.horizon = 1.5 * d.T;
  spec.output.sample_period = d.T / 200.0;
  spec.output.final_window = 0.1 * d.T;
  spec.integrator.frame = frame;
  return spec;
}

// Two of the engine's designs (T = 1): the triple integrator and the cart-pole, upright.
design::PrescribedTimeDesign triple_integrator_design() {
  Matrix A = Matrix::Zero(3, 3), B = Matrix::Zero(3, 1);
  A(0, 1) = A(1, 2) = 1;
  B(2, 0) = 1;
  return design::design_prescribed_time(A, B, 1.0);
}

design::PrescribedTimeDesign cart_pole_design() {
  Matrix A = Matrix::Zero(4, 4), B = Matrix::Zero(4, 1);
  A(0, 1) = 1;
  A(1, 2) = -0.981;
  A(2, 3) = 1;
  A(3, 2) = 21.582;
  B(1, 0) = 1;
  B(3, 0) = -2;
  return design::design_prescribed_time(A, B, 1.0);
}

// Worst homogeneous error at equal t, ||d(-ln(1 - t/T)) (x_k - x_true(t_k))||_P / ||x0||, over
// the samples before T (the error measure of the accuracy benchmark).
double worst_trajectory_error(const design::PrescribedTimeDesign& d, const Vector& x0,
                              const RunResult& res) {
  const math::Dilation dil(d.Gd);
  const double n0 = std::sqrt(x0.dot(d.PT * x0));
  double worst = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    const double t = res.t[k];
    if (t >= d.T) continue;
    const Vector e = dil.matrix(-std::log(1.0 - t / d.T)) * (res.x.col(k) - nominal_closed_form(d, x0, t));
    worst = std::max(worst, std::sqrt(e.dot(d.PT * e)) / n0);
  }
  return worst;
}

// Nominal pt and ct (and fxt where ||x0|| >= 1, where it is ct) in both frames: settling at T
// within 1e-10 T and the trajectory within 1e-9 at equal homogeneous time (the required
// accuracies), at T = 0.01, 1, 100. The rotating frame integrates a deviation that is zero up to
// rounding, so its steps are set by kMaxFrameStep: at most 40 (sigma = 27.6 to r = 1e-12 in steps
// of at most 8, CVODE's first steps growing from its initial estimate; measured 6-8), against
// ~500-700 in the fixed frame.
TEST(RotatingFrame, NominalRunsMatchTheClosedFormInBothFrames) {
  for (double T : {0.01, 1.0, 100.0}) {
    const auto d = design::paper_oscillator_design(T);
    for (auto kind : {control::ControllerKind::pt, control::ControllerKind::ct,
                      control::ControllerKind::fxt}) {
      for (auto frame : {IntegrationFrame::rotating, IntegrationFrame::fixed}) {
        Vector x0(2);
        x0 << 3.0, -1.0;
        // fxt is ct only where ||x0|| >= 1 (c = max{||x0||, 1}); at T = 100 this x0 has ||x0|| < 1.
        if (kind == control::ControllerKind::fxt && x0.dot(d.PT * x0) < 1.0) continue;
        const auto res = Simulator(spec_for(d, kind, frame)).run(x0, 1);
        const std::string what = "T=" + std::to_string(T) + " law " + control::to_string(kind) +
                                 " frame " + to_string(frame);
        ASSERT_EQ(res.status, RunStatus::settled) << what << ": " << res.message;
        EXPECT_NEAR(res.settling_time, T, 1e-10 * T) << what;
        EXPECT_LE(worst_trajectory_error(d, x0, res), 1e-9) << what;
        if (frame == IntegrationFrame::rotating) {
          EXPECT_LE(res.steps, 40) << what;
        } else {
          EXPECT_GE(res.steps, 300) << what;
        }
      }
    }
  }
}

// fxt from ||x0|| < 1 (c = 1, eq. FxT_hom_control): the frame integrates in the coordinates of
// x / c, where the loop is the nominal rotation, and converts to the run's (rotating_frame.hpp).
// Ground truth: Theorem thm:FxT_hom_control's settling time T ||x0||_d and its closed form
// x(t) = F(x0, t) with rho = ||x0 / c||_d (control::HomogeneousFlow::advance), both independent
// of CVODE and of the polar coordinates. Required: settling within 1e-10 T, the trajectory within
// 1e-9 at equal homogeneous time (||d(-ln r(t)) (x_k - x(t))||, r(t) = ||x0||_d - t / T the
// closed form's ||x(t)||_d), and a few steps (the deviation is zero to rounding; bound as in the
// nominal test above), against ~4,400 in the fixed frame.
TEST(RotatingFrame, FxtFromInsideTheUnitBallIsTheNominalRotationInItsOwnScale) {
  for (double T : {0.01, 1.0, 100.0}) {
    const auto d = design::paper_oscillator_design(T);
    const math::HomogeneousNorm norm(math::Dilation(d.Gd), d.PT);
    const control::HomogeneousFlow flow(d.A, d.B, control::FeedbackGains{d.K0, d.KT, d.PT, d.Gd, d.T});
    const math::Dilation dil(d.Gd);
    for (double size : {0.9, 0.2, 1e-3}) {
      Vector x0(2);
      x0 << 0.6, -0.8;
      x0 *= size / std::sqrt(x0.dot(d.PT * x0));  // ||x0|| = size < 1: c = 1
      const double r0 = norm.evaluate(x0).value;
      auto spec = spec_for(d, control::ControllerKind::fxt, IntegrationFrame::rotating);
      spec.output.sample_period = r0 * T / 200.0;
      const auto res = Simulator(spec).run(x0, 1);
      const std::string what = "T=" + std::to_string(T) + " ||x0||=" + std::to_string(size);
      ASSERT_EQ(res.status, RunStatus::settled) << what << ": " << res.message;
      EXPECT_NEAR(res.settling_time, r0 * T, 1e-10 * T) << what;
      EXPECT_LE(res.steps, 40) << what;
      double worst = 0;
      Vector x_true(2);
      for (Eigen::Index k = 0; k < res.t.size(); ++k) {
        const double r = r0 - res.t[k] / T;
        if (!(r > 0)) continue;
        flow.advance(x0, r0, res.t[k], x_true);
        const Vector e = dil.matrix(-std::log(r)) * (res.x.col(k) - x_true);
        worst = std::max(worst, std::sqrt(e.dot(d.PT * e)));
      }
      EXPECT_LE(worst, 1e-9) << what;
    }
  }
}

// The paper's oscillator under u_fxt from x0 = (0.2, 0), without disturbance or noise: ||x0|| < 1,
// so the law's normalisation is c = 1 and k = c / ||x0|| = 5. Its polar loop, the run's polar
// initial state y0 = (0, 0, xi0 / ||x0||) and the law's workspace after its reset.
struct FxtOscillatorFromInside {
  design::PrescribedTimeDesign d = design::paper_oscillator_design(1.0);
  HomogeneousCoordinates c = HomogeneousCoordinates::from_design(d);
  std::unique_ptr<control::Controller> law = [this] {
    control::ControllerOptions options;
    options.kind = control::ControllerKind::fxt;
    return control::make_controller(options, c.gains);
  }();
  plant::MappedSignal q2{c.B, plant::Signal(plant::SignalSpec{}, 1)};
  plant::MappedSignal q1{c.Phi_inv, plant::Signal(plant::SignalSpec{}, 2)};
  PolarClosedLoop loop{c, *law, q2, q1, {}, 1e-12};
  Vector xi0 = c.Phi_inv * (Vector(2) << 0.2, 0.0).finished();
  double n0 = std::sqrt(xi0.dot(c.gains.PT * xi0));
  control::ControllerWorkspace ws = law->make_workspace();
  Vector y0 = (Vector(4) << 0.0, 0.0, xi0[0] / n0, xi0[1] / n0).finished();
  FxtOscillatorFromInside() { law->reset(xi0, ws); }
};

// The conversion from the frame's scale to the run's polar coordinates, on PolarIntegrator
// directly (fxt from ||x0|| = 0.2, k = c / ||x0|| = 5): the polar state presented is on the run's
// unit sphere (||theta|| = 1, rho = ln||x / ||x0|| ||_d of the state it stands for), and the
// dense derivative is the derivative of the dense state: central differences of dense(s) with
// h = 1e-5 agree with dense(s, 1) to h^2 |y'''| / 6 (measured 1.5e-7 at h = 1e-4, so ~1.5e-9
// here) plus rounding ~1e-16 / h = 1e-11 (the interpolant is a polynomial in s composed with
// the smooth conversion); 1e-6 leaves a factor of ~500, and a wrong a' shows at O(1).
TEST(RotatingFrame, ConvertedDenseOutputAndItsDerivative) {
  FxtOscillatorFromInside f;
  const auto& c = f.c;
  IntegratorSettings defaults;
  const auto settings = cvode_settings(defaults, 4);
  PolarIntegrator integrator(f.loop, c, settings, true,
                             std::make_unique<CvodeIntegrator>(f.loop, settings));
  ASSERT_DOUBLE_EQ(f.ws.normalization, 1.0);
  f.loop.start_run(f.n0, true, 10.0, f.ws);
  integrator.select(true, f.ws.normalization / f.n0);
  ASSERT_TRUE(integrator.rotating());
  integrator.reset(0.0, f.y0);
  ASSERT_EQ(integrator.step(1e6), Integrator::Outcome::step);
  const double s1 = integrator.s();
  ASSERT_GT(s1, 0.5);
  const math::HomogeneousNorm norm(math::Dilation(c.gains.Gd), c.gains.PT);
  Vector y(4), yp(4), ym(4), dy(4);
  const double h = 1e-5;
  for (double f : {0.25, 0.5, 0.75}) {
    const double s = f * s1;
    integrator.dense(s, y);
    const Vector theta = y.tail(2);
    EXPECT_NEAR(theta.dot(c.gains.PT * theta), 1.0, 1e-13) << s;
    // xi / ||x0|| = d(rho) theta: its homogeneous norm is e^rho.
    Vector xi(2);
    for (int i = 0; i < 2; ++i) xi[i] = std::exp(c.lambda[i] * y[1]) * theta[i];
    EXPECT_NEAR(norm.evaluate(xi).log_value, y[1], 1e-13) << s;
    integrator.dense(s, dy, 1);
    integrator.dense(s + h, yp);
    integrator.dense(s - h, ym);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(dy[i], (yp[i] - ym[i]) / (2 * h), 1e-6) << s << " " << i;
  }
}

// The BDF alternative of the polar phase (CvodeSettings::stiff_alternative; simulator.cpp,
// "Unmatched disturbances near the origin", Run::stiff_rest_point) belongs to the integrator that
// steps. fxt from ||x0|| = 0.2 (k = c / ||x0|| = 5) steps in the fixed frame of the law's scale:
// use_stiff switches that frame's CVODE and leaves the run-scale frame's alone (before, the
// simulator held the run-scale frame's CVODE and switched it, and the law-scale frame that
// stepped stayed on Adams). The reset of a run (use_stiff(false) after select) acts on the frame
// selected. Ground truth for the BDF run: the same frame on Adams, both at rtol 1e-12 over
// sigma in [0, 5] (rho from 0 to -4.9); measured 5.7e-11 apart (max over the components); 1e-8
// leaves a factor of ~170, and a frame that did not integrate the loop is O(1) off.
TEST(RotatingFrame, StiffSwitchActsOnTheFrameThatSteps) {
  FxtOscillatorFromInside f;
  auto& loop = f.loop;
  const auto& c = f.c;
  IntegratorSettings defaults;
  auto settings = cvode_settings(defaults, 4);
  settings.stiff_alternative = true;
  PolarIntegrator integrator(
      loop, c, settings, false, std::make_unique<CvodeIntegrator>(loop, settings),
      [&](OdeSystem& frame) { return std::make_unique<CvodeIntegrator>(frame, settings); });
  ASSERT_DOUBLE_EQ(f.ws.normalization, 1.0);
  const double s_end = 5.0;
  auto run = [&](bool stiff) {
    loop.start_run(f.n0, true, 10.0, f.ws);
    integrator.select(false, f.ws.normalization / f.n0);
    EXPECT_FALSE(integrator.run_coordinates());  // the fixed frame in the law's scale
    integrator.use_stiff(false);                 // a run's reset (Run::execute)
    EXPECT_TRUE(integrator.can_use_stiff());
    EXPECT_FALSE(integrator.stiff_active());
    if (stiff) integrator.use_stiff(true);
    EXPECT_EQ(integrator.stiff_active(), stiff);
    integrator.reset(0.0, f.y0);
    const long steps0 = integrator.steps();
    while (integrator.s() < s_end) {
      if (integrator.step(s_end) == Integrator::Outcome::failure) break;
    }
    EXPECT_EQ(integrator.s(), s_end);
    return std::make_pair(Vector(integrator.y()), integrator.steps() - steps0);
  };
  const auto [adams, adams_steps] = run(false);
  const auto [bdf, bdf_steps] = run(true);
  EXPECT_LE((bdf - adams).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT(adams[1], -4.0);  // rho fell with sigma (measured -4.90)
  // BDF (orders <= 5) stepped, not Adams (orders <= 12) again: on this smooth, non-stiff loop
  // measured 712 steps against 200.
  EXPECT_GT(bdf_steps, 2 * adams_steps);
  // The run-scale frame was not switched; selecting it reads its own (configured) method.
  integrator.select(false, 1.0);
  EXPECT_TRUE(integrator.run_coordinates());
  EXPECT_TRUE(integrator.can_use_stiff());
  EXPECT_FALSE(integrator.stiff_active());
  // Without an alternative in the active frame there is nothing to switch.
  PolarIntegrator plain(loop, c, cvode_settings(defaults, 4), false,
                        std::make_unique<CvodeIntegrator>(loop, cvode_settings(defaults, 4)));
  EXPECT_FALSE(plain.can_use_stiff());
  EXPECT_FALSE(plain.stiff_active());
  plain.use_stiff(false);
  EXPECT_THROW(plain.use_stiff(true), std::logic_error);
}

// The frame is a change of variables, exact for any state: where the loop is not the nominal
// rotation (fxt from ||x0|| < 1, normalised by c = 1; a plant of the engine's design, n = 3 and
// 4) the two frames give the same settling time to within the run's error estimate (the
// companion run at rtol / 100, settling_error_estimate.hpp) of each.
TEST(RotatingFrame, BothFramesAgreeWithinTheErrorEstimate) {
  struct Case {
    design::PrescribedTimeDesign d;
    control::ControllerKind kind;
    Vector x0;
  };
  std::vector<Case> cases;
  cases.push_back({design::paper_oscillator_design(1.0), control::ControllerKind::fxt,
                   (Vector(2) << 0.2, 0.0).finished()});
  cases.push_back({triple_integrator_design(), control::ControllerKind::ct,
                   Vector::Constant(3, 0.5)});
  cases.push_back({cart_pole_design(), control::ControllerKind::ct,
                   (Vector(4) << 0.1, 0.0, 0.2, 0.0).finished()});
  for (const auto& c : cases) {
    double t_s[2], estimate[2];
    for (int f = 0; f < 2; ++f) {
      auto spec = spec_for(c.d, c.kind, f == 0 ? IntegrationFrame::rotating : IntegrationFrame::fixed);
      spec.output.keep_samples = false;
      spec.integrator.error_estimate = true;
      const auto res = make_simulator(spec)->run(c.x0, 1);
      ASSERT_EQ(res.status, RunStatus::settled) << res.message;
      t_s[f] = res.settling_time;
      estimate[f] = res.settling_time_error_estimate;
    }
    EXPECT_LE(std::abs(t_s[0] - t_s[1]), estimate[0] + estimate[1])
        << "n=" << c.x0.size() << " " << t_s[0] << " vs " << t_s[1];
  }
}

// Runs with a disturbance keep the fixed frame (simulator.cpp): the option changes nothing there.
TEST(RotatingFrame, DisturbedRunsUseTheFixedFrameBitwise) {
  const auto d = design::paper_oscillator_design(1.0);
  RunResult res[2];
  for (int f = 0; f < 2; ++f) {
    auto spec = spec_for(d, control::ControllerKind::ct,
                         f == 0 ? IntegrationFrame::rotating : IntegrationFrame::fixed);
    spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
    spec.disturbance.signal.amplitude = Vector::Constant(1, 1.0);
    spec.disturbance.signal.frequency = 5.0;
    spec.horizon = 2.0;
    res[f] = Simulator(spec).run((Vector(2) << 0.7, 0.0).finished(), 1);
  }
  ASSERT_EQ(res[0].status, RunStatus::settled);
  EXPECT_EQ(res[0].settling_time, res[1].settling_time);
  EXPECT_EQ(res[0].steps, res[1].steps);
  EXPECT_TRUE(res[0].x == res[1].x);
}

// The modes' bound of the law over the rest of a step (RotatingFrame::control_bound), against the
// law itself evaluated on the step's dense output every 1e-3 rad of turn (the ground truth; a
// second computation of u through the controller): the largest |u_i| from s to the step's end
// never exceeds c times the bound from s. For one pair of modes (the oscillator; the triple
// integrator's M_T has a zero mode besides) the bound is the supremum the trajectory reaches
// every turn once the K0 x term has decayed (rho < -13: e^{2 rho} < 1e-11), so on a late step
// of ~8 in sigma (~10 rad) the sampled maximum is within (5e-4)^2 / 2 relative of it (1e-6
// leaves room); for the cart-pole's two pairs the bound only has to hold.
TEST(RotatingFrame, ControlBoundHoldsOnTheNominalFlowAndIsReachedForOnePairOfModes) {
  struct Case {
    design::PrescribedTimeDesign d;
    control::ControllerKind kind;
    Vector x0;
    bool one_pair;
  };
  std::vector<Case> cases;
  const auto oscillator = design::paper_oscillator_design(1.0);
  cases.push_back({oscillator, control::ControllerKind::pt, (Vector(2) << 0.2, 0.0).finished(), true});
  // fxt from ||x0|| < 1: the frame in x / c with c = 1 (the run's coordinates are converted).
  cases.push_back({oscillator, control::ControllerKind::fxt, (Vector(2) << 0.2, 0.0).finished(), true});
  cases.push_back({triple_integrator_design(), control::ControllerKind::pt,
                   Vector::Constant(3, 0.5), true});
  cases.push_back({cart_pole_design(), control::ControllerKind::pt,
                   (Vector(4) << 0.1, 0.0, 0.2, 0.0).finished(), false});
  for (const auto& k : cases) {
    const auto c = HomogeneousCoordinates::from_design(k.d);
    const Eigen::Index n = c.lambda.size();
    control::ControllerOptions options;
    options.kind = k.kind;
    const auto law = control::make_controller(options, c.gains);
    const plant::MappedSignal q2(c.B, plant::Signal(plant::SignalSpec{}, 1));
    const plant::MappedSignal q1(c.Phi_inv, plant::Signal(plant::SignalSpec{}, n));
    PolarClosedLoop loop(c, *law, q2, q1, {}, 1e-12);
    const auto settings = cvode_settings(IntegratorSettings{}, static_cast<int>(n + 2));
    PolarIntegrator integrator(loop, c, settings, true,
                               std::make_unique<CvodeIntegrator>(loop, settings));
    const Vector xi0 = c.Phi_inv * k.x0;
    const double n0 = std::sqrt(xi0.dot(c.gains.PT * xi0));
    auto ws = law->make_workspace();
    law->reset(xi0, ws);
    loop.start_run(n0, false, 10.0, ws);
    integrator.select(true, ws.normalization / n0);
    const std::string what = "n=" + std::to_string(n) + " " + control::to_string(k.kind);
    ASSERT_TRUE(integrator.rotating()) << what;
    Vector y(n + 2), xi(n), xi_m(n), u(1);
    y << 0.0, 0.0, xi0 / n0;
    integrator.reset(0.0, y);
    auto probe = ws;
    double step_max = 0, step_bound = 0;
    while (integrator.s() < 20.0) {
      const double s0 = integrator.s();
      ASSERT_NE(integrator.step(1e6), Integrator::Outcome::failure) << what;
      const double s1 = integrator.s();
      const int points = static_cast<int>(std::ceil(integrator.rotation_rate() * (s1 - s0) / 1e-3));
      double suffix_max = 0;  // max |u| over [s_j, s1]
      for (int j = points; j >= 0; --j) {
        const double s = s0 + (s1 - s0) * j / points;
        integrator.dense(s, y);
        loop.evaluate(y.data(), xi, xi_m, u, probe);
        suffix_max = std::max(suffix_max, u.cwiseAbs().maxCoeff());
        ASSERT_LE(suffix_max, ws.normalization * integrator.control_bound(s) * (1 + 1e-12))
            << what << " s=" << s << " in [" << s0 << ", " << s1 << "]";
      }
      step_max = suffix_max;
      step_bound = ws.normalization * integrator.control_bound(s0);
    }
    if (k.one_pair) {
      EXPECT_NEAR(step_max, step_bound, 1e-6 * step_bound) << what;
    }
  }
}

// max|u| where the steps are long against u's variation: the rotating frame's steps span whole
// turns (8-130 steps per run), the fixed frame's Adams steps ~0.05 rad of turn (~5e-4 relative
// below the peak at step ends alone). Reference: the fixed frame (a second method) sampled every
// 1e-5 T, the largest |u_i| over its samples (not its max_abs_u, which the search inside steps
// under test contributes to), within |u''| (1e-5 T)^2 / 8 of the peak (<= ~1e-9 relative for
// these runs); 1e-7 relative leaves room for the two integrations' own difference (rtol 1e-12).
// Both frames without samples must reach it: the points inside long steps and the refinement of
// peaks next to step ends (simulator.cpp, record_control_inside_step). Without the refinement the
// rotating frame's value was 8e-3 low for the oscillator's fxt, the fixed frame's 4.7e-4 for ct.
// Plants: the oscillator (ct, pt, fxt from ||x0|| < 1 and > 1) and two of the engine's designs
// (triple integrator, cart-pole).
TEST(RotatingFrame, MaxAbsUReachesThePeakInsideLongSteps) {
  struct Case {
    design::PrescribedTimeDesign d;
    control::ControllerKind kind;
    Vector x0;
  };
  std::vector<Case> cases;
  const auto oscillator = design::paper_oscillator_design(1.0);
  for (auto kind : {control::ControllerKind::ct, control::ControllerKind::pt,
                    control::ControllerKind::fxt})
    cases.push_back({oscillator, kind, (Vector(2) << 0.2, 0.0).finished()});
  cases.push_back({oscillator, control::ControllerKind::fxt, (Vector(2) << 3.0, 1.0).finished()});
  cases.push_back({triple_integrator_design(), control::ControllerKind::ct,
                   Vector::Constant(3, 0.5)});
  cases.push_back({cart_pole_design(), control::ControllerKind::ct,
                   (Vector(4) << 0.1, 0.0, 0.2, 0.0).finished()});
  for (const auto& c : cases) {
    ClosedLoopSpec fine = spec_for(c.d, c.kind, IntegrationFrame::fixed);
    fine.output.sample_period = 1e-5 * c.d.T;
    const auto reference = Simulator(fine).run(c.x0, 1);
    const std::string what = "n=" + std::to_string(c.x0.size()) + " " +
                             control::to_string(c.kind) + " x0_1=" + std::to_string(c.x0[0]);
    ASSERT_EQ(reference.status, RunStatus::settled) << what << ": " << reference.message;
    const double peak = reference.u.cwiseAbs().maxCoeff();
    for (auto frame : {IntegrationFrame::rotating, IntegrationFrame::fixed}) {
      ClosedLoopSpec spec = spec_for(c.d, c.kind, frame);
      spec.output.sample_period = c.d.T;  // no samples near the peak
      const auto res = Simulator(spec).run(c.x0, 1);
      const std::string which = what + (frame == IntegrationFrame::rotating ? " rotating" : " fixed");
      ASSERT_EQ(res.status, RunStatus::settled) << which << ": " << res.message;
      if (frame == IntegrationFrame::rotating) {
        EXPECT_LT(4 * res.steps, reference.steps) << which;  // long steps: the case being tested
      }
      EXPECT_NEAR(res.max_abs_u, peak, 1e-7 * peak) << which;
    }
  }
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// The ten-integrator chain (scenarios/plant_integrator_chain_10.yaml, x0 = e_1): M_T's
// eigenbasis is ill-conditioned in xi (cond P_T = 1.2e8 there), so the frame works in the
// P_T-orthonormal basis psi (rotating_frame.hpp). Ground truths: the settling time of the design,
// T for pt and ct (Theorem thm:PT_hom_control) and T min(1, ||x0 / c||_d) for fxt with
// c = max(||x0||, 1) (Theorem thm:FxT_hom_control; ||x0|| is 6.3e-5 at T = 100, so c = 1 and
// ||x0 / c||_d = 0.095 from math::HomogeneousNorm, independent of the simulator); and the fixed
// frame, a second integration of the same loop, where it is affordable (pt and ct at T = 1:
// 50,380 steps). Required: settling within 1e-10 T (issue 12; measured 1.3e-12 T at T = 1,
// 4.3e-15 T for fxt at T = 100), at most 2,000 steps (issue 12 item 2's base budget; measured
// 970 at T = 1, 721 for fxt at T = 100, against 50,380 fixed and the step limit), and samples
// that agree with the fixed frame's to the same 1e-10 T as a shift in time: in the homogeneous
// measure of the accuracy benchmark, e(t) = ||d(-ln r) (x_rot - x_fixed)||_P / ||x0|| with
// r = 1 - t/T, a time shift dt shows as dt / (r T), so r e(t) <= 1e-10 (measured max 5.9e-11,
// at t = 0.998 T where e = 2.9e-8; both are integrations at rtol 1e-12 of a loop that turns ~220
// times).
TEST(RotatingFrame, TenIntegratorChainInThePsiBasis) {
  const int n = 10;
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
  B(n - 1, 0) = 1;
  const Vector x0 = Vector::Unit(n, 0);
  for (const auto& [T, kind] : {std::pair{1.0, control::ControllerKind::pt},
                                std::pair{1.0, control::ControllerKind::ct},
                                std::pair{100.0, control::ControllerKind::fxt}}) {
    const auto d = design::design_prescribed_time(A, B, T);
    const std::string what = "T=" + std::to_string(T) + " law " + control::to_string(kind);
    const double size = std::sqrt(x0.dot(d.PT * x0));
    const double c = std::max(size, 1.0);
    const double expected =
        kind == control::ControllerKind::fxt
            ? T * std::min(1.0, math::HomogeneousNorm(math::Dilation(d.Gd), d.PT)
                                    .evaluate(x0 / c)
                                    .value)
            : T;
    auto spec = spec_for(d, kind, IntegrationFrame::rotating);
    spec.output.sample_period = expected / 500.0;
    const auto res = Simulator(spec).run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled) << what << ": " << res.message;
    EXPECT_NEAR(res.settling_time, expected, 1e-10 * T) << what;
    EXPECT_LE(res.steps, 2000) << what;
    if (kind == control::ControllerKind::fxt) continue;  // the fixed frame reaches the step limit
    spec.integrator.frame = IntegrationFrame::fixed;
    const auto fixed = Simulator(spec).run(x0, 1);
    ASSERT_EQ(fixed.status, RunStatus::settled) << what;
    ASSERT_EQ(fixed.t.size(), res.t.size()) << what;
    const math::Dilation dil(d.Gd);
    double worst = 0;
    for (Eigen::Index k = 0; k < res.t.size(); ++k) {
      if (res.t[k] >= T) continue;
      const Vector e = dil.matrix(-std::log(1.0 - res.t[k] / T)) * (res.x.col(k) - fixed.x.col(k));
      worst = std::max(worst, (1.0 - res.t[k] / T) * std::sqrt(e.dot(d.PT * e)) / size);
    }
    EXPECT_LE(worst, 1e-10) << what;
  }
}

}  // namespace
}  // namespace ptsim::simulation
