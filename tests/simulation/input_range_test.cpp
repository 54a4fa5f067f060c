// The ends of the supported input range (scenario/closed_loop_spec.hpp): integrator chains n = 2
// and 3 with the engine's computed design at T = 1e-6, 1, 1e6 and ||x0|| = 1e-150, 1, 1e150.
// Ground truth: Theorem thm:PT_hom_control, the closed loop reaches 0 at exactly T for every
// x0 != 0. Checked against the run's own error estimate (settling_error_estimate.hpp), which must
// itself be small relative to T, so that the check cannot pass on a loose estimate.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "design/prescribed_time_design.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

// x_i' = x_(i+1), x_n' = u.
void integrator_chain(int n, Matrix& A, Matrix& B) {
  A = Matrix::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1.0;
  B = Matrix::Zero(n, 1);
  B(n - 1, 0) = 1.0;
}

// The estimate bounds |t_s - T| (checked below); its own size is bounded so that the check means
// something: at rtol 1e-12 the settling error of these runs is ~1e-11 T (measured: at most
// 1.8e-11 T, estimates at most 6e-11 T), so an estimate above 1e-9 T would say the integration
// lost two digits.
constexpr double kEstimateAtMost = 1e-9;
// A run whose loop is the same for every T (the design beyond the SDP's time-scale window is the
// window's design dilated) costs about what a run at the window's end costs: measured 995 to
// 14,097 steps over these cases (n = 3 at T = 1e6 the most). Before, the design at T = 1e6
// rotated 1e6 times per e-fold of ||x||_d and hit the 200,000-step cap at t ~ 3.7e3; 40,000
// keeps a factor ~3 over the measured cost and 5 below the cap.
constexpr long kStepsAtMost = 40000;

TEST(InputRange, IntegratorChainsSettleAtTAtTheEndsOfTheRange) {
  for (int n : {2, 3}) {
    Matrix A, B;
    integrator_chain(n, A, B);
    Vector direction(n);
    for (int i = 0; i < n; ++i) direction(i) = std::pow(-0.5, i);  // (1, -0.5, 0.25)
    for (double T : {1e-6, 1.0, 1e6}) {
      ClosedLoopSpec spec;
      spec.design = design::design_prescribed_time(A, B, T);
      ASSERT_TRUE(spec.design.certificate.valid()) << "n = " << n << ", T = " << T;
      spec.controller.kind = control::ControllerKind::ct;
      spec.integrator.error_estimate = true;
      spec.horizon = 1.5 * T;
      spec.output.sample_period = T / 20.0;
      spec.output.final_window = 0.1 * T;
      spec.output.keep_samples = false;
      const auto simulator = make_simulator(spec);
      for (double size : {1e-150, 1.0, 1e150}) {
        SCOPED_TRACE("n = " + std::to_string(n) + ", T = " + std::to_string(T) +
                     ", ||x0|| ~ " + std::to_string(size));
        const Vector x0 = size * direction;
        const RunResult r = simulator->run(x0, 1);
        ASSERT_EQ(r.status, RunStatus::settled) << to_string(r.status) << ": " << r.message;
        const double error = r.settling_time - T;
        std::printf("  n = %d, T = %g, ||x0|| ~ %g: t_s - T = %.3e (%.1e T), estimate %.2e, "
                    "%ld steps\n",
                    n, T, size, error, error / T, r.settling_time_error_estimate, r.steps);
        EXPECT_LE(std::abs(error), r.settling_time_error_estimate);
        EXPECT_LE(r.settling_time_error_estimate, kEstimateAtMost * T);
        EXPECT_LE(r.steps, kStepsAtMost);
      }
    }
  }
}

}  // namespace
}  // namespace ptsim::simulation
