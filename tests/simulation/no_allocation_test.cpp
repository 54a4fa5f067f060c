// The right-hand side and the root functions of the closed loop do not allocate (the simulator's
// contract, simulator.hpp), checked by counting heap allocations
// (tests/support/allocation_counter.hpp): with a matched sinusoidal disturbance, random
// measurement noise and the u_ct law, i.e. every branch of PolarClosedLoop::rhs and ::roots.
#include "../support/allocation_counter.hpp"

#include <gtest/gtest.h>

#include "design/paper_example.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/polar_closed_loop.hpp"

namespace ptsim::simulation {
namespace {

using ptsim::testing::start_counting;
using ptsim::testing::stop_counting;

TEST(NoAllocation, ClosedLoopRightHandSideAndRoots) {
  PTSIM_REQUIRE_COUNTER();
  const auto design = design::paper_oscillator_design(1.0);
  const auto coords = HomogeneousCoordinates::from_design(design);
  control::ControllerOptions options;
  options.kind = control::ControllerKind::ct;
  auto controller = control::make_controller(options, coords.gains);
  plant::SignalSpec sinus;
  sinus.kind = plant::SignalKind::sinusoid;
  sinus.amplitude = Vector::Constant(1, 1.0);
  sinus.frequency = 5.0;
  plant::SignalSpec noise;
  noise.kind = plant::SignalKind::random;
  noise.amplitude = Vector::Constant(2, 0.01);
  plant::MappedSignal q2(coords.B, plant::Signal(sinus, 1));
  plant::MappedSignal q1(coords.Phi_inv, plant::Signal(noise, 2));
  q1.prepare(2.0);
  PolarClosedLoop loop(coords, *controller, q2, q1, {1e-3, 1e-6}, 1e-12);
  Vector x0(2);
  x0 << 0.2, 0.0;
  control::ControllerWorkspace ws = controller->make_workspace();
  controller->reset(coords.Phi_inv * x0, ws);
  loop.start_run(1.0, false, 2.0, ws);
  Vector y(4), dy(4), g(loop.root_count());
  y << 0.3, -0.5, 0.6, 0.8;
  loop.rhs(0.0, y.data(), dy.data());  // warm-up outside the count
  start_counting();
  for (int i = 0; i < 100; ++i) {
    y[0] = 0.01 * i;
    loop.rhs(0.0, y.data(), dy.data());
    loop.roots(0.0, y.data(), g.data());
  }
  EXPECT_EQ(stop_counting(), 0);
  EXPECT_TRUE(dy.allFinite());
}

}  // namespace
}  // namespace ptsim::simulation
