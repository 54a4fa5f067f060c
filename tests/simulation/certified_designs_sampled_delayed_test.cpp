// The sampled and the delayed loops on designs that ptsim certifies in its coordinates xi but whose
// pair (P_T, K_T) rounded in x misses the settling rate (the certificate's settling_rate_error_x >
// 1e-9): pairs of the seeded random family (tests/design/random_plant_family.hpp). Both loops
// integrate in xi (sampled_simulator.hpp, delayed_simulator.hpp) and must land at the prescribed
// time. Ground truths: Theorem thm:PT_hom_control (the consistent scheme lands at the first
// sampling instant >= T) and Theorem thm:PT_predictor (the predictor loop settles at T + tau); the
// recorded x (mapped back from xi) against the plant's ZOH recursion in x written out here.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "../design/random_plant_family.hpp"
#include "design/prescribed_time_design.hpp"
#include "math/zero_order_hold.hpp"
#include "simulation/delayed_simulator.hpp"
#include "simulation/sampled_simulator.hpp"

namespace ptsim::simulation {
namespace {

// Pairs of the family with settling_rate_error_x > 1e-9 (measured 2.3e-3, 5.1e-8, 2.0e-6, 5.0e-6,
// 2.0e-4; n = 5, 7, 9, 10, 7; m = 1, 2, 3, 3, 2), certified in xi (rate error <= 1.4e-13), whose
// loops turn slowly enough (<= 11 rad per T) for a short test. The other such pairs of the family
// are beyond these loops' reach in double precision, in x as in xi (README, known limits): 1, 5,
// 8 and 12 turn at 27..2300 rad per T, their delayed runs stop at the step limit and their
// consistent landings need inputs of 1e8..1e15 whose rounding leaves x above the arrival level;
// 14's sampled loop diverges (inputs 1e19); 13's sampled pair at h = T/100 fails the rank test.
constexpr int kFormerlyRefusedPairs[] = {6, 7, 9, 18, 20};

struct FormerlyRefused {
  testing::PlantCase plant;
  ClosedLoopSpec loop;  // the u_ct loop of the engine's design of the plant
};

// The pairs above with their loops, each checked to be certified and of the kind the delayed and
// sampled loops refused while they integrated in x.
std::vector<FormerlyRefused> formerly_refused() {
  const auto family = testing::random_plant_family();
  std::vector<FormerlyRefused> out;
  for (int i : kFormerlyRefusedPairs) {
    FormerlyRefused f;
    f.plant = family[i];
    f.loop.design = design::design_prescribed_time(f.plant.A, f.plant.B, f.plant.T);
    f.loop.controller.kind = control::ControllerKind::ct;
    const auto& c = f.loop.design.certificate;
    EXPECT_TRUE(c.valid()) << f.plant.name;
    EXPECT_GT(c.settling_rate_error_x.value_or(0.0), design::Certificate::kResidualTolerance)
        << f.plant.name;
    out.push_back(std::move(f));
  }
  return out;
}

Vector initial_state(Eigen::Index n) {
  Vector x0 = Vector::Ones(n);
  for (Eigen::Index i = 0; i < n; ++i) x0[i] = (i % 2 == 0 ? 1.0 : -0.5) / (1.0 + i);
  return x0;
}

// Consistent scheme, h = T/100 (k_land = 100), landing over L = 30 samples: the run settles at
// exactly k_land h (arrival judged on ||x_k|| <= 1e-12 ||x0|| at every later instant), and not
// one instant earlier. L = 30 rather than the default nn: with nn samples the landing's gain
// ~h^-nn gives inputs up to 4e8 (pair 6) whose rounding leaves x above the arrival level
// (measured: pair 6 not settled, 18 and 20 one to five samples late); over 30 samples the inputs
// are 10 to 50 times smaller and all five land exactly.
// The recorded x is checked against the plant itself: the ZOH recursion x_{k+1} = Ad x_k + Bd u_k
// in x (math::zero_order_hold of the user's (A, B), not the simulator's xi) driven by the run's
// own inputs, relative to the scale of the terms it sums, max_k (||Ad x_k|| + ||Bd u_k||).
// Tolerance 1e-12: both recursions round each step at ~1e-16 of that scale (the simulator's in
// xi, mapped by Phi), and the differences add up over 150 steps, with some amplification by
// ||Ad^k|| on these unstable plants; measured <= 2.3e-15.
TEST(CertifiedDesigns, ConsistentSampledLoopLandsAtTheFirstInstantAfterT) {
  for (auto& [pc, spec] : formerly_refused()) {
    SCOPED_TRACE(pc.name);
    const auto& d = spec.design;
    const double h = d.T / 100;
    spec.sampling = {SamplingScheme::consistent, h};
    spec.sampling.landing_samples = 30;
    spec.horizon = 1.5 * d.T;
    spec.output.sample_period = h;  // x.col(k) = x(t_k)
    SampledSimulator sim(spec);
    const Vector x0 = initial_state(pc.A.rows());
    const RunResult res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled) << res.message;
    EXPECT_EQ(res.settling_time, 100 * h);
    ASSERT_EQ(res.t.size(), 151);
    EXPECT_GT(res.x.col(99).norm(), 1e-6 * x0.norm()) << "at the origin before T";

    const auto zoh = math::zero_order_hold(pc.A, pc.B, h);
    Vector x = x0;
    double scale = 0, worst = 0;
    for (Eigen::Index k = 0; k < res.t.size(); ++k) {
      worst = std::max(worst, (x - res.x.col(k)).norm());
      const Vector free = zoh.Ad * x, forced = zoh.Bd * res.u.col(k);
      scale = std::max(scale, free.norm() + forced.norm());
      x = free + forced;
    }
    std::printf("  %s: max|u| %.3g, recursion mismatch %.2e of %.3g\n", pc.name.c_str(),
                res.max_abs_u, worst / scale, scale);
    EXPECT_LE(worst, 1e-12 * scale);
  }
}

// The continuous predictor loop, tau = T/4: settles at T + tau (Theorem thm:PT_predictor).
// Tolerance 1e-9 T: the certificate bounds the settling time's relative error by the settling-rate
// error of what the feedback integrates (certified <= 1e-9, here <= 1.4e-13), and the integration
// adds ~rtol-level errors (measured |t_s - T - tau| <= 1.7e-12 T on these pairs). The integrated
// plant just before T + tau, where x = y(. - tau) = 0 takes over, is as accurate as the plant's
// integration: CVODE's local errors of ~rtol = 1e-12 of states up to S = sup ||x(t)||
// (final_residual over a window that is the whole run), over 0.6e4..3.5e4 steps, grow like a
// random walk to ~2e-10 S; bound 1e-8 S (measured <= 1.6e-11 S, with S up to 1.3e5 ||x0||).
TEST(CertifiedDesigns, PredictorLoopSettlesAtTPlusTau) {
  for (auto& [pc, spec] : formerly_refused()) {
    SCOPED_TRACE(pc.name);
    const auto& d = spec.design;
    spec.delay.tau = 0.25 * d.T;
    spec.horizon = 1.5 * d.T + spec.delay.tau;
    spec.output.keep_samples = false;
    spec.output.final_window = spec.horizon;  // final_residual = sup ||x(t)|| over the run
    DelayedSimulator sim(spec);
    const Vector x0 = initial_state(pc.A.rows());
    const RunResult res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled) << res.message;
    const double err = std::abs(res.settling_time - (d.T + spec.delay.tau));
    const double S = res.final_residual;
    std::printf("  %s: |t_s - T - tau| = %.2e T, snap %.2e S, S = %.3g ||x0||, steps %ld\n",
                pc.name.c_str(), err / d.T, sim.diagnostics().snap_jump / S, S / x0.norm(),
                res.steps);
    EXPECT_LE(err, 1e-9 * d.T);
    EXPECT_LE(sim.diagnostics().snap_jump, 1e-8 * S);
  }
}

}  // namespace
}  // namespace ptsim::simulation
