// The tail of matched-disturbance runs in closed form (tail_turn.hpp; simulator.cpp, "The tail of
// matched-disturbance runs").
//
// 1. TailTurn against an exact self-similar flow: rho' = -1, theta' = M theta (a rotation of
//    period 2 pi), tau' = e^rho, whose solution is known in closed form (the nominal loop's form,
//    nominal_closed_form.hpp): rho = rho0 - s, theta = e^{sM} theta0,
//    tau = tau0 + e^rho0 (1 - e^-s). A turn recorded at steps h = 0.1 must give every later turn:
//    rho exactly (the cubic Hermite interpolant reproduces linear functions; the shift i D is
//    exact to rounding), theta to the interpolant's error h^4/384 max|theta''''| = 2.6e-7 (bound
//    3e-7), tau to e^rho0 times the same bound (the turn's tau, scaled by q^i <= 1).
// 2. The engine with the closed form against the same runs integrated step by step
//    (integrator.tail_closed_form = false, the second method): the oscillator under u_ct and
//    B sin 5t from (0.7, 0) (the paper's fig:pert_matched_07) and u_fxt from (0.2, 0). Settling
//    and epsilon times within 1e-12 T (the closed form's error estimate is ~rtol T; measured
//    differences ~1e-14), max|u| identical (the law's ceiling keeps the tail below it), a sample
//    inside the jumped turns (3e-10 T before t_s, rho ~ -22) at relative 1e-4 (the step-by-step
//    run is itself accurate there to its graded tolerance, 1e-6 relative per step over ~100
//    steps; the closed form to the Hermite error 1e-6), and fewer steps. The closed form's
//    accuracy against an independent reference is disturbed_reference_test.cpp's (the default
//    is on there).
#include <gtest/gtest.h>

#include <cmath>

#include "design/paper_example.hpp"
#include "math/constants.hpp"
#include "simulation/simulator.hpp"
#include "simulation/tail_turn.hpp"

namespace ptsim::simulation {
namespace {

using math::kPi;
using math::Vector;

Vector rotation_state(double s, double tau0, double rho0) {
  Vector y(4);
  y << tau0 + std::exp(rho0) * (1.0 - std::exp(-s)), rho0 - s, std::cos(s), -std::sin(s);
  return y;
}

Vector rotation_rate(const Vector& y) {
  Vector dy(4);
  dy << std::exp(y[1]), -1.0, y[3], -y[2];
  return dy;
}

TEST(TailTurn, RepeatsAnExactSelfSimilarFlow) {
  const double tau0 = 1.2, rho0 = -3.0, h = 0.1;
  TailTurn turn;
  turn.start(0.0, rotation_state(0.0, tau0, rho0), rotation_rate(rotation_state(0.0, tau0, rho0)));
  double s = h;
  for (; !turn.returned(rotation_state(s, tau0, rho0)); s += h) {
    ASSERT_LT(s, 7.0) << "no return detected";
    const Vector y = rotation_state(s, tau0, rho0);
    turn.add(s, y, rotation_rate(y));
  }
  // The return is the first step end past 2 pi.
  EXPECT_GT(s, 2 * kPi);
  EXPECT_LE(s, 2 * kPi + h);
  const Vector y_return = rotation_state(2 * kPi, tau0, rho0);
  turn.close(2 * kPi, y_return, rotation_rate(y_return));
  EXPECT_NEAR(turn.period(), 2 * kPi, 1e-15);
  EXPECT_NEAR(turn.drop(), 2 * kPi, 1e-14);
  EXPECT_LT(turn.closure(), 1e-15);
  Vector y(4);
  for (int i : {1, 2, 5}) {
    for (int k = 0; k < turn.intervals(); ++k) {
      for (double f : {0.0, 0.3, 0.77}) {
        const double sk = turn.offset(k) + f * (turn.offset(k + 1) - turn.offset(k));
        turn.state(i, k, sk, y);
        const Vector exact = rotation_state(i * 2 * kPi + sk, tau0, rho0);
        EXPECT_NEAR(y[1], exact[1], 1e-13) << i << " " << k;
        EXPECT_NEAR(y[2], exact[2], 3e-7) << i << " " << k;
        EXPECT_NEAR(y[3], exact[3], 3e-7) << i << " " << k;
        EXPECT_NEAR(y[0], exact[0], 3e-7 * std::exp(rho0) + 1e-15) << i << " " << k;
      }
    }
  }
}

struct TailCase {
  control::ControllerKind kind;
  double x0;
};

ClosedLoopSpec matched_spec(control::ControllerKind kind, bool closed_form) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.controller.kind = kind;
  spec.horizon = 2.0;
  spec.disturbance.matched = true;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(1, 1.0);
  spec.disturbance.signal.frequency = 5.0;
  spec.integrator.tail_closed_form = closed_form;
  return spec;
}

TEST(TailTurn, ClosedFormAgreesWithTheStepByStepTail) {
  for (const TailCase& c : {TailCase{control::ControllerKind::ct, 0.7},
                            TailCase{control::ControllerKind::fxt, 0.2}}) {
    Vector x0(2);
    x0 << c.x0, 0.0;
    // The settling time of the step-by-step run, then a sample grid with one point 3e-10 T
    // before it (inside the jumped turns).
    ClosedLoopSpec probe = matched_spec(c.kind, false);
    probe.output.keep_samples = false;
    const RunResult first = Simulator(probe).run(x0, 1);
    ASSERT_EQ(first.status, RunStatus::settled);
    const double t_sample = first.settling_time - 3e-10;
    RunResult res[2];
    for (int closed = 0; closed < 2; ++closed) {
      ClosedLoopSpec spec = matched_spec(c.kind, closed == 1);
      spec.output.sample_period = t_sample / 1000.0;
      res[closed] = Simulator(spec).run(x0, 1);
      ASSERT_EQ(res[closed].status, RunStatus::settled);
    }
    const RunResult& stepwise = res[0];
    const RunResult& closed = res[1];
    SCOPED_TRACE(c.kind == control::ControllerKind::ct ? "ct" : "fxt");
    EXPECT_NEAR(closed.settling_time, stepwise.settling_time, 1e-12);
    for (std::size_t j = 0; j < closed.epsilon_settling_times.size(); ++j)
      EXPECT_NEAR(closed.epsilon_settling_times[j], stepwise.epsilon_settling_times[j], 1e-12);
    EXPECT_EQ(closed.max_abs_u, stepwise.max_abs_u);
    EXPECT_LT(closed.steps, stepwise.steps - 50);
    ASSERT_EQ(closed.t.size(), stepwise.t.size());
    const Eigen::Index k = 1000;
    ASSERT_NEAR(closed.t[k], t_sample, 1e-15);
    const double size = stepwise.x.col(k).norm();
    EXPECT_GT(size, 0.0);
    EXPECT_LT((closed.x.col(k) - stepwise.x.col(k)).norm(), 1e-4 * size);
    // Every sample: within the trajectory requirement (1e-9) of the step-by-step run.
    EXPECT_LT((closed.x - stepwise.x).cwiseAbs().maxCoeff(), 1e-9);
  }
}

}  // namespace
}  // namespace ptsim::simulation
