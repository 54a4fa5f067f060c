// The contract "control() does not allocate" (controller.hpp), checked by counting heap
// allocations (tests/support/allocation_counter.hpp).
#include "../support/allocation_counter.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "control/controller.hpp"

namespace ptsim::control {
namespace {

using ptsim::testing::start_counting;
using ptsim::testing::stop_counting;

FeedbackGains oscillator_gains() {  // the paper's design, T = 1 (see controller_test.cpp)
  FeedbackGains g;
  g.K0.resize(1, 2);
  g.K0 << 1, 0;
  g.KT.resize(1, 2);
  g.KT << -5.5, -3;
  Matrix X(2, 2);
  X << 1, -2, -2, 5.5;
  g.PT = X.inverse();
  g.Gd = Matrix::Zero(2, 2);
  g.Gd.diagonal() << 2, 1;
  return g;
}

TEST(NoAllocation, ControlAndSwitchSurfacesDoNotAllocate) {
  PTSIM_REQUIRE_COUNTER();
  const FeedbackGains g = oscillator_gains();
  ControllerOptions linear;
  linear.kind = ControllerKind::linear;
  linear.linear_gain = g.KT;
  // Points inside and outside the initial ball, tiny, and the origin; times before and after
  // the tv freeze (T = 1, freeze fraction 1e-6).
  std::vector<Vector> xs;
  for (double s : {1e-12, 1e-3, 0.1, 0.5, 2.0, 100.0}) {
    Vector x(2);
    x << 0.6 * s, -0.9 * s;
    xs.push_back(x);
  }
  xs.push_back(Vector::Zero(2));
  for (ControllerKind kind : {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt,
                              ControllerKind::lin, ControllerKind::tv, ControllerKind::linear}) {
    ControllerOptions o = kind == ControllerKind::linear ? linear : ControllerOptions{};
    o.kind = kind;
    auto law = make_controller(o, g);
    Vector x0(2);
    x0 << 0.7, 0.0;
    law->reset(x0);
    const FilippovSet U0 = law->filippov_set();
    Vector u(1);
    double gv[1] = {0.0};
    double sink = 0.0;
    start_counting();
    for (double t : {0.0, 0.3, 0.999999, 1.0, 2.0})
      for (const Vector& x : xs) {
        law->control(t, x, u);
        sink += u(0) + law->last_normalized_norm();
        if (law->switch_surface_count() > 0) {
          law->switch_surfaces(t, x, gv);
          sink += gv[0];
        }
        sink += U0.margin(u);
      }
    const long n = stop_counting();
    EXPECT_EQ(n, 0) << to_string(kind);
    EXPECT_TRUE(std::isnan(sink) || std::isfinite(sink));  // keep the loop from being elided
  }
}

}  // namespace
}  // namespace ptsim::control
