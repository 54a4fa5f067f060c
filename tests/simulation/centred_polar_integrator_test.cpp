// CentredPolarIntegrator (centred_polar_integrator.hpp) as an integrator in (t, w), on the nominal
// loop, where the ground truth is the closed form of the homogeneous flow
// (control::HomogeneousFlow::advance, proof of Theorem thm:PT_hom_control: independent of every
// integrator and of the polar coordinates). Without noise the physical loop is centred on x = 0,
// the law's singular point, so x_hat = x = S w: the integrator's coordinates are the law's.
// The fast regime itself (noise, rest points) is tested against the measurement-centred reference
// in rest_point_test.cpp.
#include "simulation/centred_polar_integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "control/homogeneous_flow.hpp"
#include "design/paper_example.hpp"
#include "math/homogeneous_norm.hpp"
#include "math/linalg.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/physical_closed_loop.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

struct NominalLoop {
  explicit NominalLoop(control::ControllerKind kind)
      : coordinates(HomogeneousCoordinates::from_design(design::paper_oscillator_design(1.0))),
        controller(control::make_controller(
            coordinates.law_options([&] {
              control::ControllerOptions o;
              o.kind = kind;
              return o;
            }()),
            coordinates.gains)),
        q1(Matrix::Identity(2, 2), plant::Signal(plant::SignalSpec{}, 2)),
        q2(Matrix::Identity(2, 2), plant::Signal(plant::SignalSpec{}, 2)),
        loop(coordinates, *controller, q2, q1, {}),
        ws(controller->make_workspace()) {}
  HomogeneousCoordinates coordinates;
  std::unique_ptr<const control::Controller> controller;
  plant::MappedSignal q1, q2;
  PhysicalClosedLoop loop;
  control::ControllerWorkspace ws;
};

// u_ct from xi0 with ||xi0|| = 0.2 over [0, 0.6 T] (r from 1 to 0.4: 1.5 turns of theta), at the
// relative tolerance 1e-8 (tolerance factor 1e4 on rtol 1e-12, the fast regime's order):
//   * every step's end and every dense point (7 inside each step) within 2e-8 ||x0|| of the
//     closed form, twice the tolerance's reach (measured in 22 steps: step ends 2.6e-9, dense
//     2.6e-9 ||x0||: the dense output is the second solve, at the steps' own accuracy; the cubic
//     interpolant, dense_estimate, 2.7e-7, 100x coarser, which is why samples do not use it);
//     With DOP853's 8th-order method (erk_integrator.hpp): 10 steps, step ends 1.7e-11, dense
//     5.2e-11, cubic interpolant 5.7e-6 ||x0|| (its long steps are why samples take the second
//     solve); its steps must be fewer than Dormand-Prince's;
//   * the stop time is exact: the last step ends at t = 0.6 and says so;
//   * last_step() is the step's length in t; the dense derivative at a step's end is the loop's
//     field there (1e-12 relative; measured 4.9e-16: the interpolant's derivative at its node).
TEST(CentredPolarIntegrator, NominalLoopFollowsTheClosedFormAndStopsExactly) {
  long dp5_steps = 0;
  for (ErkTable table : {ErkTable::dormand_prince_5_4, ErkTable::dormand_prince_8_5}) {
    NominalLoop nl(control::ControllerKind::ct);
    const auto& c = nl.coordinates;
    const control::HomogeneousFlow flow(c.A, c.B, c.gains);
    const math::HomogeneousNorm norm(math::Dilation(c.gains.Gd), c.gains.PT);
    Vector xi0(2);
    xi0 << 0.6, -0.8;
    xi0 *= 0.2 / math::quadratic_norm(c.gains.PT, xi0);  // ||xi0|| in P_T: 0.2
    const double N0 = 0.2;
    nl.controller->reset(xi0, nl.ws);
    nl.loop.start_run(N0, nl.ws);
    const Vector w0 = nl.loop.start_segment(0.0, xi0, 1e-300);
    ToleranceSettings tol;
    tol.rtol = 1e-12;
    tol.atol.assign(2, 1e-13);
    CentredPolarIntegrator integ(nl.loop, c, tol, 1.0, table);
    integ.set_tolerance_factor(1e4);
    integ.begin_run();
    integ.reset(0.0, w0, 1e-3);
    const double t_end = 0.6;
    double worst_end = 0, worst_dense = 0, worst_estimate = 0, worst_rate = 0;
    Vector xi_true(2), w(2), xi(2), dw(2), f(2);
    auto error = [&](double t, const Vector& w_t) {
      flow.advance(xi0, 1.0, t, xi_true);
      nl.loop.state(w_t, xi);
      return (xi - xi_true).norm() / N0;
    };
    long steps = 0;
    double t_prev = 0;
    bool stopped = false;
    while (integ.s() < t_end && steps < 10000) {
      const auto outcome = integ.step(t_end);
      ASSERT_NE(outcome, Integrator::Outcome::failure) << integ.failure_message();
      ++steps;
      const double t = integ.s();
      EXPECT_NEAR(integ.last_step(), t - t_prev, 1e-15);
      worst_end = std::max(worst_end, error(t, integ.y()));
      for (int k = 1; k < 8; ++k) {
        const double tk = t_prev + (t - t_prev) * k / 8.0;
        integ.dense(tk, w, 0);
        worst_dense = std::max(worst_dense, error(tk, w));
        integ.dense_estimate(tk, w);
        worst_estimate = std::max(worst_estimate, error(tk, w));
      }
      stopped = integ.reached_limit();
      if (!stopped) {  // a step's end, the interpolant's node (the stop time is a root inside)
        integ.dense(t, dw, 1);
        nl.loop.rhs(t, integ.y().data(), f.data());
        worst_rate = std::max(worst_rate, (dw - f).norm() / f.norm());
      }
      t_prev = t;
    }
    EXPECT_TRUE(stopped);
    EXPECT_EQ(integ.s(), t_end);
    EXPECT_LT(worst_end, 2e-8);
    EXPECT_LT(worst_dense, 2e-8);
    EXPECT_GT(worst_estimate, worst_dense);
    EXPECT_LT(worst_rate, 1e-12);
    EXPECT_LT(steps, 60);  // the nominal loop is smooth in sigma: a few steps per turn
    if (table == ErkTable::dormand_prince_5_4) {
      dp5_steps = steps;
    } else {
      EXPECT_LT(steps, dp5_steps);
    }
  }
}

}  // namespace
}  // namespace ptsim::simulation
