// DOP853's coefficients as a custom ARKODE table (erk_integrator.hpp, dormand_prince_8_5_table),
// checked independently of ARKODE and of ptsim's loops. Ground truth: the Kepler problem
//     q'' = -q / |q|^3,   q(0) = (1 - e, 0),   q'(0) = (0, sqrt((1 + e) / (1 - e))),
// whose solution is closed form through Kepler's equation E - e sin E = t (q = (cos E - e,
// sqrt(1 - e^2) sin E)), solved by Newton to rounding. Its field is nonlinear in all four
// components, so every elementary differential up to order 8 enters the local error (a scalar or
// linear test problem would not see the order conditions of the higher trees).
#include "simulation/erk_integrator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace ptsim::simulation {
namespace {

constexpr double kEccentricity = 0.5;

// The closed form at t: (q, q').
std::vector<double> kepler_exact(double t) {
  const double e = kEccentricity;
  double E = t;
  for (int i = 0; i < 50; ++i) E -= (E - e * std::sin(E) - t) / (1 - e * std::cos(E));
  const double s = std::sqrt(1 - e * e), d = 1 - e * std::cos(E);
  return {std::cos(E) - e, s * std::sin(E), -std::sin(E) / d, s * std::cos(E) / d};
}

void kepler_field(const double* y, double* dy) {
  const double r3 = std::pow(y[0] * y[0] + y[1] * y[1], 1.5);
  dy[0] = y[2];
  dy[1] = y[3];
  dy[2] = -y[0] / r3;
  dy[3] = -y[1] / r3;
}

class KeplerSystem final : public OdeSystem {
 public:
  int dimension() const override { return 4; }
  int root_count() const override { return 0; }
  int rhs(double, const double* y, double* dy) override {
    kepler_field(y, dy);
    return 0;
  }
  int roots(double, const double*, double*) override { return 0; }
};

// max-norm error at t_end of N fixed steps of the table with weights `w` (b or d), by the test's
// own Runge-Kutta loop (not ARKODE).
double fixed_step_error(const ButcherTable& t, const std::vector<double>& w, double t_end, int N) {
  const int s = t.stages;
  const double h = t_end / N;
  std::vector<double> y = kepler_exact(0.0), K(4 * s), yi(4);
  for (int n = 0; n < N; ++n) {
    for (int i = 0; i < s; ++i) {
      for (int c = 0; c < 4; ++c) {
        yi[c] = y[c];
        for (int j = 0; j < i; ++j) yi[c] += h * t.A[s * i + j] * K[4 * j + c];
      }
      kepler_field(yi.data(), &K[4 * i]);
    }
    for (int c = 0; c < 4; ++c)
      for (int i = 0; i < s; ++i) y[c] += h * w[i] * K[4 * i + c];
  }
  const std::vector<double> exact = kepler_exact(t_end);
  double err = 0;
  for (int c = 0; c < 4; ++c) err = std::max(err, std::abs(y[c] - exact[c]));
  return err;
}

// The table's structure: explicit (A strictly lower), the row sums c_i = sum_j a_ij (every
// method's internal consistency, Hairer-Norsett-Wanner (1.9)), and the weights of the method and
// of its embedding summing to 1 (order 1). Bound: 4 ulp of the sum of |a_ij| (the largest rows
// have entries ~40 that cancel to c_i <= 1: measured 6.1e-15 absolute in row 8, 1e-16 relative to
// that sum), 1e-15 for the weights (measured 4.4e-16 / 6.7e-16). ARKODE's own checker
// (ARKodeButcherTable_CheckOrder, up to order 6 only; not called here: tests do not see SUNDIALS)
// reported method order >= 6 and embedding order 5.
TEST(Dop853Table, IsExplicitAndConsistent) {
  const ButcherTable& t = dormand_prince_8_5_table();
  ASSERT_EQ(t.stages, 12);
  EXPECT_EQ(t.q, 8);
  EXPECT_EQ(t.p, 5);
  ASSERT_EQ(t.A.size(), 144u);
  ASSERT_EQ(t.c.size(), 12u);
  double sum_b = 0, sum_d = 0;
  for (int i = 0; i < 12; ++i) {
    double row = 0, magnitude = 0;
    for (int j = 0; j < 12; ++j) {
      if (j >= i) {
        EXPECT_EQ(t.A[12 * i + j], 0.0) << "a(" << i << ", " << j << ")";
      }
      row += t.A[12 * i + j];
      magnitude += std::abs(t.A[12 * i + j]);
    }
    EXPECT_LE(std::abs(row - t.c[i]), 4 * 2.2e-16 * std::max(magnitude, 1.0)) << "row " << i;
    sum_b += t.b[i];
    sum_d += t.d[i];
  }
  EXPECT_NEAR(sum_b, 1.0, 1e-15);
  EXPECT_NEAR(sum_d, 1.0, 1e-15);
  EXPECT_EQ(t.c[0], 0.0);
  EXPECT_EQ(t.c[11], 1.0);
}

// The order conditions, all at once, by convergence: over t in [0, 2] (most of one orbit, through
// its pericentre) the global error of N fixed steps falls like N^-8 for the method and N^-5 for
// its embedding. Measured (max-norm): method 1.03e-8, 2.97e-11, 1.36e-13 at N = 16, 32, 64 (orders
// 8.44, 7.77; at N = 128 rounding, 8.4e-15); embedding 2.47e-6, 9.14e-8, 2.74e-9, 8.11e-11 at N =
// 16 ... 128 (orders 4.76, 5.06, 5.08). Bounds: the method's observed orders in [7.5, 8.7] (a
// coefficient wrong in its 5th digit already shows order <= 7 or an error floor), the embedding's
// last two in [4.8, 5.3]: an embedding of order 4 or 6 fails them.
TEST(Dop853Table, ConvergesAtOrderEightWithAnEmbeddingOfOrderFive) {
  const ButcherTable& t = dormand_prince_8_5_table();
  const double e16 = fixed_step_error(t, t.b, 2.0, 16), e32 = fixed_step_error(t, t.b, 2.0, 32),
               e64 = fixed_step_error(t, t.b, 2.0, 64);
  SCOPED_TRACE("method errors " + std::to_string(e16) + ", " + std::to_string(e32) + ", " +
               std::to_string(e64));
  for (double order : {std::log2(e16 / e32), std::log2(e32 / e64)}) {
    EXPECT_GT(order, 7.5);
    EXPECT_LT(order, 8.7);
  }
  const double d32 = fixed_step_error(t, t.d, 2.0, 32), d64 = fixed_step_error(t, t.d, 2.0, 64),
               d128 = fixed_step_error(t, t.d, 2.0, 128);
  for (double order : {std::log2(d32 / d64), std::log2(d64 / d128)}) {
    EXPECT_GT(order, 4.8);
    EXPECT_LT(order, 5.3);
  }
}

// The table through ARKODE (ErkIntegrator: ERKStepSetTable, ARKODE's stepping and error control)
// on Kepler over [0, 20] (3.2 orbits) at rtol = atol = 1e-8 and 1e-10, against the closed form,
// and against Dormand-Prince 5(4) on the same problem and tolerances. Measured: DOP853 132 / 259
// steps, error 9.6e-9 / 9.7e-12 (154 / 316, 1.3e-8 / 2.5e-11 in ARKODE's fixed-step band, the
// test below); Dormand-Prince 288 / 721 steps, 2.3e-6 / 1.3e-9 (its global
// error over 3 orbits ~1e3 times the tolerance). Bounds: DOP853 within 10x the tolerance, which
// the 12-stage table as ARKODE 6.4.1 would step it fails (5.5e-6 / 6.7e-8: it reuses the 12th
// stage's right-hand side as the next step's first, erk_integrator.cpp, custom_table),
// Dormand-Prince within 1e3x; DOP853 at most 0.6x Dormand-Prince's steps.
TEST(Dop853Table, ThroughArkodeFollowsTheClosedFormInFewerStepsThanDormandPrince54) {
  for (double tol : {1e-8, 1e-10}) {
    long steps[2] = {0, 0};
    int k = 0;
    for (ErkTable table : {ErkTable::dormand_prince_5_4, ErkTable::dormand_prince_8_5}) {
      KeplerSystem kepler;
      ErkSettings s;
      s.rtol = tol;
      s.atol.assign(4, tol);
      s.table = table;
      ErkIntegrator integ(kepler, s);
      const std::vector<double> y0 = kepler_exact(0.0);
      integ.begin_run();
      integ.reset(0.0, Eigen::Map<const math::Vector>(y0.data(), 4), 0.0);
      while (integ.s() < 20.0)
        ASSERT_NE(integ.step(20.0), Integrator::Outcome::failure) << integ.failure_message();
      const std::vector<double> exact = kepler_exact(20.0);
      double err = 0;
      for (int c = 0; c < 4; ++c) err = std::max(err, std::abs(integ.y()[c] - exact[c]));
      SCOPED_TRACE("tol " + std::to_string(tol) + " table " + std::to_string(k) + ": error " +
                   std::to_string(err) + ", steps " + std::to_string(integ.steps()));
      EXPECT_LT(err, (table == ErkTable::dormand_prince_8_5 ? 10 : 1e3) * tol);
      steps[k++] = integ.steps();
    }
    EXPECT_LT(steps[1], 0.6 * steps[0]);
  }
}

// DOP853's steps follow its controller (erk_integrator.cpp, kFreeStepGrowth): ARKODE's default
// band of growth factors [1, 1.5] in which it keeps the step unchanged held DOP853's steps at one
// size for runs of several steps where the controller proposed growth (the centred polar
// coordinates of the fast regime: plateaus of 8, 4 and 2 equal steps in one held value), costing
// steps at no gain in accuracy. Ground truth: the Kepler problem's closed form over [0, 20] at
// rtol = atol = 1e-8 and 1e-10 (the test above). Measured (band -> none): 154 -> 132 and 316 ->
// 259 steps, of which 87 -> 3 and 197 -> 0 repeat the step before exactly (the 3: the step after
// a rejection at periapsis, which ARKODE does not let grow), error 1.3e-8 -> 9.6e-9 and 2.5e-11
// -> 9.7e-12. Checked: fewer than 5 % of the steps repeat the one before (the band's signature:
// 56-62 %; the last step, cut at the stop time, excluded), the error within 10x the tolerance as
// above, and the steps at most the band's count less 5 %.
TEST(Dop853Table, StepsFollowTheControllerWithoutARunOfEqualSteps) {
  struct Measured {
    double tol;
    long steps_with_band;
  };
  for (const Measured m : {Measured{1e-8, 154}, Measured{1e-10, 316}}) {
    KeplerSystem kepler;
    ErkSettings s;
    s.rtol = m.tol;
    s.atol.assign(4, m.tol);
    s.table = ErkTable::dormand_prince_8_5;
    ErkIntegrator integ(kepler, s);
    const std::vector<double> y0 = kepler_exact(0.0);
    integ.begin_run();
    integ.reset(0.0, Eigen::Map<const math::Vector>(y0.data(), 4), 0.0);
    double h_prev = 0;
    int repeats = 0;
    while (integ.s() < 20.0) {
      ASSERT_NE(integ.step(20.0), Integrator::Outcome::failure) << integ.failure_message();
      if (integ.s() < 20.0 && integ.last_step() == h_prev) ++repeats;
      h_prev = integ.last_step();
    }
    const std::vector<double> exact = kepler_exact(20.0);
    double err = 0;
    for (int c = 0; c < 4; ++c) err = std::max(err, std::abs(integ.y()[c] - exact[c]));
    SCOPED_TRACE("tol " + std::to_string(m.tol) + ": error " + std::to_string(err) + ", steps " +
                 std::to_string(integ.steps()) + ", repeated " + std::to_string(repeats));
    EXPECT_LT(repeats, 0.05 * integ.steps());
    EXPECT_LT(err, 10 * m.tol);
    EXPECT_LE(integ.steps(), m.steps_with_band * 95 / 100);
  }
}

}  // namespace
}  // namespace ptsim::simulation
