// The contract "value() and derivative() do not allocate" (signal.hpp, lti_plant.hpp), checked by
// counting heap allocations (tests/support/allocation_counter.hpp).
#include "../support/allocation_counter.hpp"

#include <gtest/gtest.h>

#include "plant/lti_plant.hpp"

namespace ptsim::plant {
namespace {

using ptsim::testing::start_counting;
using ptsim::testing::stop_counting;

TEST(NoAllocation, SignalValueAndPlantDerivativeDoNotAllocate) {
  PTSIM_REQUIRE_COUNTER();
  Matrix A(2, 2), B(2, 1);
  A << 0, 1, -1, 0;
  B << 0, 1;
  SignalSpec sine;
  sine.kind = SignalKind::sinusoid;
  sine.amplitude = Vector::Ones(1);
  sine.frequency = 5.0;
  SignalSpec noise;
  noise.kind = SignalKind::random;
  noise.amplitude = Vector::Constant(2, 0.1);
  noise.distribution = RandomDistribution::gaussian;
  LtiPlant matched(A, B, MappedSignal(B, Signal(sine, 1)));
  LtiPlant general(A, B, MappedSignal(Matrix::Identity(2, 2), Signal(noise, 2)));
  general.disturbance().prepare(2.0);
  const LtiPlant free(A, B, MappedSignal{});
  Vector x(2), u(1), dx(2), q(2);
  x << 0.3, -0.2;
  u << 1.5;
  double sink = 0.0;
  start_counting();
  for (int k = 0; k < 200; ++k) {
    const double t = k * 0.01;
    matched.derivative(t, x, u, dx);
    sink += dx.sum();
    general.derivative(t, x, u, dx);
    sink += dx.sum();
    free.derivative(t, x, u, dx);
    sink += dx.sum();
    general.disturbance_value(t, q);
    sink += q.sum() + general.disturbance().next_breakpoint(t);
  }
  const long n = stop_counting();
  EXPECT_EQ(n, 0);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace ptsim::plant
