// Disturbed continuous runs against an independent reference (issue 17 item 1: the same accuracy
// with the polar tolerances graded by the state, simulator.cpp "The accuracy of disturbed runs").
//
// The reference is a second method: tools/disturbed_reference.py, scipy's DOP853 in physical time
// on the plant's own coordinates, x' = A x + B (u(x) + gamma(t)), with the law u_ct evaluated in
// Python (the homogeneous norm by a safeguarded Newton solve of x^T d(-s)^T P_T d(-s) x = 1 in
// G_d's eigenvectors; no polar coordinates, no regularised time, no code of the engine), run on
// the gains of the same design, its crossings of r = 1e-3, 1e-6, 1e-9, 1e-12 located by scipy's
// event finding and t_s extrapolated from r = 1e-12 as the engine does. The values below are its
// output at rtol 1e-14 (atol 1e-60: relative accuracy in every component near the origin); at
// rtol 1e-13 it agrees with them to 2.5e-15 (oscillator), 8.9e-15 (triple integrator),
// 1.6e-14 (attitude) and 1.4e-14 (fxt) in t and 5.6e-13, 3.9e-12, 6.6e-14, 1.8e-13 in x: the
// reference's own error is below 1 % of the tolerances checked. Its epsilon times are the last
// downward crossings of r = ||x/||x0|| ||_d (the engine's r and epsilon settling times).
//
// The tolerances are the requirements: settling time and epsilon-crossing times within
// 1e-10 T, x within 1e-9 (absolute, at equal t) on the samples. Both the graded tolerances (the
// default) and rtol relative to the polar state throughout (graded_tolerances = false, the
// method before) are held to them, and the graded run must take fewer steps. Measured (graded /
// before): oscillator t_s 1.4e-11 / 1.2e-12, x 1.8e-11 / 6.1e-12, 791 / 1,670 steps; triple
// integrator 1.3e-11 / 1.2e-12, 2,075 / 3,658 steps; attitude 2.1e-12 / 8.9e-13, 1,288 / 2,102;
// fxt 9.9e-12, x 2.6e-11, 2,384 / 3,853 steps.
// The companion run's settling-time error estimate must still bound the error.
// max|u|: the oscillator's peak is early (the law's ceiling over the sphere, 4.970, lies below
// it, so theta's tolerance grows fully in the tail) and is checked to 1e-9 relative (measured
// 5e-14); the triple integrator's is the limit cycle's near the origin (theta's tolerance stays
// within kGradedDirectionCap) and its reference is itself uncertain by 1.3e-7 (rtol 1e-13 vs
// 1e-14): checked to 1e-6 (measured 1.5e-7).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

struct Sample {
  double t;
  std::vector<double> x;
};

struct Reference {
  double settling_time;
  double epsilon_times[3];  // r = 1e-3, 1e-6, 1e-9
  double max_abs_u;
  double max_abs_u_tolerance;  // relative
  std::vector<Sample> samples;
};

struct Case {
  const char* name;
  ClosedLoopSpec spec;
  Vector x0;
  Reference reference;
};

ClosedLoopSpec disturbed_spec(const design::PrescribedTimeDesign& d, const Vector& amplitude,
                              double frequency, double phase) {
  ClosedLoopSpec spec;
  spec.design = d;
  spec.controller.kind = control::ControllerKind::ct;
  spec.horizon = 2.0;
  spec.output.sample_period = 0.01;
  spec.disturbance.matched = true;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = amplitude;
  spec.disturbance.signal.frequency = frequency;
  spec.disturbance.signal.phase = phase;
  return spec;
}

std::vector<Case> cases() {
  std::vector<Case> c;
  {
    // The paper's oscillator and gains, u_ct, B sin 5t from (0.7, 0) (fig:pert_matched_07;
    // scenarios/oscillator_matched_ct_x0_0.7.yaml).
    Vector x0(2);
    x0 << 0.7, 0.0;
    c.push_back({"oscillator B sin 5t",
                 disturbed_spec(design::paper_oscillator_design(1.0), Vector::Constant(1, 1.0), 5.0, 0.0),
                 x0,
                 {1.2158023731110206,
                  {1.2147718173617807, 1.215801456122046, 1.21580237210136},
                  4.9822063607568037,
                  1e-9,
                  {{0.10, {0.68223164820259841, -0.34060774299489627}},
                   {0.30, {0.56529096681507507, -0.78178342679180346}},
                   {0.50, {0.38359574855765394, -1.0087314195857575}},
                   {0.70, {0.17439271830877937, -1.0311314232954119}},
                   {0.90, {0.01046968730418317, -0.48800286756685485}},
                   {1.00, {-0.019008780079083333, -0.11162527095732652}},
                   {1.10, {-0.015502274799712928, 0.15152488857902252}},
                   {1.20, {-0.00021738683928544105, 0.049327145091412332}}}}});
  }
  {
    // A chain: the triple integrator (engine design, T = 1) under B 2 sin(3t + 0.4).
    Matrix A = Matrix::Zero(3, 3), B = Matrix::Zero(3, 1);
    A(0, 1) = A(1, 2) = 1;
    B(2, 0) = 1;
    Vector x0(3);
    x0 << 1.0, -0.5, 0.3;
    c.push_back({"triple integrator B 2 sin(3t + 0.4)",
                 disturbed_spec(design::design_prescribed_time(A, B, 1.0), Vector::Constant(1, 2.0), 3.0, 0.4),
                 x0,
                 {1.0024794252041573,
                  {1.0014830746825354, 1.0024784333437706, 1.0024794242078776},
                  102.27728009734473,
                  1e-6,
                  {{0.10, {0.93993379455179371, -0.80349652027507179, -5.802330823595792}},
                   {0.30, {0.63715218023975173, -2.1923009554008268, -4.8330257470198585}},
                   {0.50, {0.19093874592436166, -1.7882131042651637, 8.9110060377209397}},
                   {0.70, {0.024425633083550106, -0.10081571224771521, 2.6168516693681441}},
                   {0.90, {0.00096246762524308089, -0.041997640079058075, 2.4110341497691659}},
                   {1.00, {2.00182359678967e-08, -4.1418194913154588e-05, 0.057574652941183468}}}}});
  }
  {
    // MIMO: the spacecraft attitude plant (scenarios/plant_spacecraft_attitude.yaml, n = 6,
    // m = 3, engine design) under B (0.02, -0.01, 0.01) sin 4t.
    Matrix A = Matrix::Zero(6, 6), B = Matrix::Zero(6, 3);
    A(0, 3) = A(1, 4) = A(2, 5) = 1;
    A(3, 4) = -1;
    A(4, 3) = 0.5;
    B(3, 0) = 0.1;
    B(4, 1) = 0.05;
    B(5, 2) = 0.04;
    Vector x0(6), a(3);
    x0 << 0.1, -0.05, 0, 0, 0, 0.02;
    a << 0.02, -0.01, 0.01;
    c.push_back({"attitude B a sin 4t",
                 disturbed_spec(design::design_prescribed_time(A, B, 1.0), a, 4.0, 0.0),
                 x0,
                 {0.99883306584185161,
                  {0.9978335860869858, 0.99883206569011962, 0.99883306484157963},
                  10.119638635347213,
                  1e-9,
                  {{0.10, {0.095674725899351012, -0.047837058679195896, 0.0016913405478395415,
                           -0.084516520336097578, 0.042267058267598842, 0.013751914839940465}},
                   {0.40, {0.044298645599347479, -0.022137963641107684, 0.002938175950587033,
                           -0.21941735333087567, 0.1097626881835754, -0.004730808120501355}},
                   {0.70, {-0.0045451747853459522, 0.002286010622237471, 0.00035958065436305481,
                           -0.052579698537597405, 0.026221781786957197, -0.0077945888120577378}},
                   {0.90, {-0.00036440084083525068, 0.00018111374283694468, -7.997761606222475e-05,
                           0.035854516319036994, -0.017940399315402807, 0.0024567463185397724}}}}});
  }
  {
    // fxt from ||x0|| < 1 (c = 1, not ||x0||: the law's normalisation differs from the polar
    // coordinates'; scenarios/oscillator_matched_fxt_x0_0.2.yaml).
    Vector x0(2);
    x0 << 0.2, 0.0;
    ClosedLoopSpec spec =
        disturbed_spec(design::paper_oscillator_design(1.0), Vector::Constant(1, 1.0), 5.0, 0.0);
    spec.controller.kind = control::ControllerKind::fxt;
    c.push_back({"oscillator fxt B sin 5t", spec, x0,
                 {0.66588793185359219,
                  {0.66561268834889475, 0.66588733682512191, 0.66588793158559234},
                  3.7082783630270471,
                  1e-9,
                  {{0.10, {0.18727413414706695, -0.23803268221373428}},
                   {0.30, {0.11411624729805961, -0.43811551105480762}},
                   {0.50, {0.030343196816408013, -0.35423891743815111}},
                   {0.60, {0.0033172111914618568, -0.15565395004241417}}}}});
  }
  return c;
}

struct Errors {
  double settling = 0, estimate = 0, epsilon = 0, trajectory = 0, max_abs_u = 0;
  long steps = 0;
};

Errors errors(const Case& c, bool graded) {
  ClosedLoopSpec spec = c.spec;
  spec.integrator.graded_tolerances = graded;
  spec.integrator.error_estimate = true;  // the companion run (settling_error_estimate.hpp)
  const RunResult res = make_simulator(spec)->run(c.x0, 1);
  Errors e;
  EXPECT_EQ(res.status, RunStatus::settled) << c.name << ": " << res.message;
  if (res.status != RunStatus::settled) return e;
  e.steps = res.steps;
  e.settling = std::abs(res.settling_time - c.reference.settling_time);
  e.estimate = res.settling_time_error_estimate;
  for (int j = 0; j < 3; ++j)
    e.epsilon = std::max(e.epsilon, std::abs(res.epsilon_settling_times[j] - c.reference.epsilon_times[j]));
  for (const Sample& s : c.reference.samples) {
    // The engine's sample k is at min(k * 0.01, horizon): t = s.t exactly for k = round(s.t / 0.01).
    const auto k = static_cast<Eigen::Index>(std::lround(s.t / spec.output.sample_period));
    EXPECT_NEAR(res.t[k], s.t, 1e-15) << c.name;
    for (std::size_t i = 0; i < s.x.size(); ++i)
      e.trajectory = std::max(e.trajectory, std::abs(res.x(static_cast<Eigen::Index>(i), k) - s.x[i]));
  }
  e.max_abs_u = std::abs(res.max_abs_u / c.reference.max_abs_u - 1.0);
  return e;
}

TEST(DisturbedReference, GradedAndRelativeTolerancesMeetTheRequirements) {
  for (const Case& c : cases()) {
    const double T = c.spec.design.T;
    for (bool graded : {false, true}) {
      const Errors e = errors(c, graded);
      SCOPED_TRACE(std::string(c.name) + (graded ? " (graded)" : " (relative)"));
      EXPECT_LE(e.settling, 1e-10 * T);
      // The companion run has the same grading at 1/100 of the tolerances: its estimate still
      // bounds the error (measured 2.7e-11 / 1.4e-11, 2.7e-11 / 1.3e-11, 5.2e-12 / 2.1e-12).
      EXPECT_GE(e.estimate, e.settling);
      EXPECT_LE(e.epsilon, 1e-10 * T);
      EXPECT_LE(e.trajectory, 1e-9);
      EXPECT_LE(e.max_abs_u, c.reference.max_abs_u_tolerance);
    }
  }
}

// The point of the grading: fewer steps where the remaining contribution of the state is small.
// Oscillator: 791 against 1,670 (the bound 0.6 leaves 27 % for changes elsewhere); the other two
// cases must not cost more.
TEST(DisturbedReference, GradedTolerancesTakeFewerSteps) {
  const auto all = cases();
  const Errors before = errors(all[0], false), graded = errors(all[0], true);
  EXPECT_LT(graded.steps, 0.6 * before.steps) << graded.steps << " vs " << before.steps;
  for (std::size_t i = 1; i < all.size(); ++i)
    EXPECT_LT(errors(all[i], true).steps, errors(all[i], false).steps) << all[i].name;
}

}  // namespace
}  // namespace ptsim::simulation
