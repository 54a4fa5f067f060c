// Tests of control::HomogeneousFlow, the closed-form flow of the nominal homogeneous loop.
// Ground truths:
//  - the unit-time form of the proof of Theorem thm:PT_hom_control,
//    x(t) = d(ln(rT)) e^{s M} d(-ln T) x0, M = A0 + B K + G_d, evaluated here with Eigen's
//    matrix exponential from the unit-time gains (the flow uses the T-scaled M_T and an
//    eigendecomposition: a different formula and a different evaluation);
//  - the design certificate's consequence ||x(t)/c||_d = rho - t/T (linear decrease of the
//    homogeneous norm), measured by a separate math::HomogeneousNorm;
//  - the semigroup property F(F(x, a), b) = F(x, a + b).
// Tolerances: 1e-12 relative to ||x0||: the matrix exponentials are accurate to ~1e-15 and the
// dilations d(+-ln rho) amplify rounding by at most e^{|ln rho| (lambda_max - lambda_min)}
// ~ 1e2 for the rho >= 0.1 used here.

#include "control/homogeneous_flow.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <unsupported/Eigen/MatrixFunctions>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "design_gains.hpp"
#include "math/homogeneous_norm.hpp"

namespace ptsim::control {
namespace {

using testing::gains_of;

Vector unit_time_form(const design::PrescribedTimeDesign& d, const Vector& x0, double t) {
  const double r = 1.0 - t / d.T, s = -std::log(r);
  const Matrix M = d.A0 + d.B * d.K + d.Gd;
  return (std::log(r * d.T) * d.Gd).exp() * (s * M).exp() * (-std::log(d.T) * d.Gd).exp() * x0;
}

std::vector<design::PrescribedTimeDesign> designs() {
  std::vector<design::PrescribedTimeDesign> out{design::paper_oscillator_design(1.0),
                                                design::paper_oscillator_design(2.5)};
  Matrix A(3, 3), B(3, 2);  // a MIMO pair (controllability index 2)
  A << 0.2, 1, 0, -1, 0, 0.5, 0.3, 0, -0.4;
  B << 0, 0, 1, 0, 0, 1;
  out.push_back(design::design_prescribed_time(A, B, 3.0));
  return out;
}

TEST(HomogeneousFlow, FromTheUnitSphereEqualsTheUnitTimeClosedForm) {
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  for (const auto& d : designs()) {
    const HomogeneousFlow flow(d.A, d.B, gains_of(d));
    for (int trial = 0; trial < 5; ++trial) {
      Vector x0(d.A.rows());
      for (auto& v : x0) v = g(rng);
      for (double f : {0.0, 0.1, 0.5, 0.9, 0.99}) {
        Vector x(x0.size());
        flow.advance(x0, 1.0, f * d.T, x);
        const Vector ref = unit_time_form(d, x0, f * d.T);
        EXPECT_LT((x - ref).norm(), 1e-12 * x0.norm()) << "T = " << d.T << ", t/T = " << f;
      }
    }
  }
}

TEST(HomogeneousFlow, HomogeneousNormDecreasesLinearlyFromAnyState) {
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  for (const auto& d : designs()) {
    const HomogeneousFlow flow(d.A, d.B, gains_of(d));
    const math::HomogeneousNorm norm(math::Dilation(d.Gd), d.PT);
    for (int trial = 0; trial < 5; ++trial) {
      Vector x(d.A.rows());
      for (auto& v : x) v = g(rng);
      const double c = 2.0;  // the reference ||x0||: rho = ||x/c||_d
      const double rho = norm.evaluate(x / c).value;
      for (double f : {0.05, 0.3, 0.6}) {
        const double delta = f * rho * d.T;
        Vector z(x.size());
        flow.advance(x, rho, delta, z);
        EXPECT_NEAR(norm.evaluate(z / c).value, rho - delta / d.T, 1e-12 * rho);
      }
      Vector zero(x.size());
      flow.advance(x, rho, rho * d.T, zero);
      EXPECT_EQ(zero.norm(), 0.0) << "the remaining time rho T has elapsed";
    }
  }
}

TEST(HomogeneousFlow, IsASemigroup) {
  const auto d = design::paper_oscillator_design(1.0);
  const HomogeneousFlow flow(d.A, d.B, gains_of(d));
  const math::HomogeneousNorm norm(math::Dilation(d.Gd), d.PT);
  Vector x(2);
  x << 0.3, -0.4;
  const double c = 1.0, rho = norm.evaluate(x / c).value;
  Vector mid(2), end_two(2), end_one(2);
  flow.advance(x, rho, 0.2 * rho, mid);
  flow.advance(mid, norm.evaluate(mid / c).value, 0.3 * rho, end_two);
  flow.advance(x, rho, 0.5 * rho, end_one);
  EXPECT_LT((end_two - end_one).norm(), 1e-13 * x.norm());
}

TEST(HomogeneousFlow, LinearRegionIsTheMatrixExponentialOfTheLinearLoop) {
  const auto d = design::paper_oscillator_design(1.0);
  const HomogeneousFlow flow(d.A, d.B, gains_of(d));
  Vector x(2), z(2);
  x << 3, 1;
  flow.advance_linear(x, 0.1, z);
  // Second method: 1000 RK4 steps of x' = (A + B (K0 + K_T)) x (error ~ (1e-4)^4: negligible).
  const Matrix L = d.A + d.B * (d.K0 + d.KT);
  Vector y = x;
  const double h = 1e-4;
  for (int i = 0; i < 1000; ++i) {
    const Vector k1 = L * y, k2 = L * (y + h / 2 * k1), k3 = L * (y + h / 2 * k2),
                 k4 = L * (y + h * k3);
    y += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  EXPECT_LT((z - y).norm(), 1e-12 * x.norm());
}

}  // namespace
}  // namespace ptsim::control
