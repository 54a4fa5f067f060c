// The contract "control() does not allocate" (controller.hpp), checked by counting heap
// allocations (tests/support/allocation_counter.hpp).
#include "../support/allocation_counter.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "control/controller.hpp"
#include "control/sampled_feedback.hpp"
#include "math/zero_order_hold.hpp"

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
    ControllerWorkspace ws = law->make_workspace();
    law->reset(x0, ws);
    ControllerWorkspace probe = ws;
    const FilippovSet U0 = law->filippov_set(ws);
    Vector u(1);
    double gv[1] = {0.0};
    double sink = 0.0;
    start_counting();
    for (double t : {0.0, 0.3, 0.999999, 1.0, 2.0})
      for (const Vector& x : xs) {
        law->control(t, x, u, ws);
        sink += u(0) + ws.normalized_norm;
        if (law->switch_surface_count() > 0) {
          law->switch_surfaces(t, x, ws, gv);
          sink += gv[0];
        }
        // The simulator evaluates dense samples on a copy of the run's workspace, taken at every
        // step: a copy into a workspace of the same law reuses its storage.
        probe = ws;
        law->control(t, x, u, probe);
        sink += u(0);
        // The polar form of the continuous loop (x = ||x0|| d(rho) theta, here theta = x, rho = 0).
        law->control_polar(t, x, 0.7, 0.0, x, u, probe);
        law->switch_surfaces_polar(t, x, 0.7, 0.0, x, probe, gv);
        sink += u(0) + gv[0];
        sink += U0.margin(u);
      }
    const long n = stop_counting();
    EXPECT_EQ(n, 0) << to_string(kind);
    EXPECT_TRUE(std::isnan(sink) || std::isfinite(sink));  // keep the loop from being elided
  }
}

// The contract "SampledFeedback::control does not allocate" (sampled_feedback.hpp), over whole
// sampled runs of both schemes from x0 inside and outside the unit ball of ||.||_d (ct and fxt
// start in the linear region there), through the flow, landing and origin phases. The first run
// may allocate (the linear region's exponential is formed once per h); the second's control()
// calls must not.
TEST(NoAllocation, SampledFeedbackControlDoesNotAllocate) {
  PTSIM_REQUIRE_COUNTER();
  const FeedbackGains g = oscillator_gains();
  Matrix A(2, 2), B(2, 1);
  A << 0, 1, -1, 0;
  B << 0, 1;
  const double h = 0.01;
  const auto zoh = math::zero_order_hold(A, B, h);
  for (SamplingScheme scheme : {SamplingScheme::explicit_hold, SamplingScheme::consistent})
    for (ControllerKind kind : {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt})
      for (double magnitude : {0.2, 5.0}) {
        ControllerOptions o;
        o.kind = kind;
        auto feedback = make_sampled_feedback(scheme, h, o, g, A, B, 0);
        SampledFeedbackWorkspace ws = feedback->make_workspace();
        Vector x0(2), x(2), next(2), u(1);
        x0 << magnitude, 0.0;
        double sink = 0.0;
        long n = 0;
        auto run = [&](bool count) {  // reset() is per run and may allocate; control() not
          x = x0;
          feedback->reset(x0, ws);
          if (count) start_counting();
          for (long k = 0; k <= 150; ++k) {
            feedback->control(k, static_cast<double>(k) * h, x, u, ws);
            sink += u(0) + ws.normalized_norm;
            next.noalias() = zoh.Ad * x;
            next.noalias() += zoh.Bd * u;
            x = next;
          }
          if (count) n = stop_counting();
        };
        run(false);
        run(true);
        EXPECT_EQ(n, 0) << to_string(scheme) << " " << to_string(kind) << " |x0| = " << magnitude;
        EXPECT_TRUE(std::isnan(sink) || std::isfinite(sink));
      }
}

}  // namespace
}  // namespace ptsim::control
