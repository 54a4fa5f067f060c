// zero_order_hold against closed forms (the ground truth): the harmonic oscillator, whose
// e^{A s} is a rotation, and the double integrator, whose A is singular (no A^{-1} form exists).
// Tolerance 1e-14: a few ulps of the O(1) entries; Eigen's Pade/scaling-and-squaring exponential
// is accurate to ~1e-15 relative for these well-conditioned 3x3 augmented matrices.

#include <gtest/gtest.h>

#include <cmath>

#include "math/zero_order_hold.hpp"

namespace ptsim::math {
namespace {

TEST(ZeroOrderHold, OscillatorMatchesRotationClosedForm) {
  Matrix A(2, 2), B(2, 1);
  A << 0, 1, -1, 0;
  B << 0, 1;
  for (double h : {1e-3, 0.01, 0.5, 3.0}) {
    const auto zoh = zero_order_hold(A, B, h);
    Matrix Ad(2, 2), Bd(2, 1);
    Ad << std::cos(h), std::sin(h), -std::sin(h), std::cos(h);
    Bd << 1 - std::cos(h), std::sin(h);  // integral_0^h (sin s, cos s) ds
    EXPECT_LT((zoh.Ad - Ad).cwiseAbs().maxCoeff(), 1e-14) << "h = " << h;
    EXPECT_LT((zoh.Bd - Bd).cwiseAbs().maxCoeff(), 1e-14) << "h = " << h;
  }
}

TEST(ZeroOrderHold, SingularDoubleIntegratorMatchesPolynomialClosedForm) {
  Matrix A(2, 2), B(2, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  const double h = 0.01;
  const auto zoh = zero_order_hold(A, B, h);
  Matrix Ad(2, 2), Bd(2, 1);
  Ad << 1, h, 0, 1;
  Bd << h * h / 2, h;
  EXPECT_LT((zoh.Ad - Ad).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((zoh.Bd - Bd).cwiseAbs().maxCoeff(), 1e-17);
}

TEST(ZeroOrderHold, HoldsComposeLikeTheFlow) {
  // Two holds of h with the same input equal one hold of 2h: Ad2 = Ad^2, Bd2 = Ad Bd + Bd.
  Matrix A(3, 3), B(3, 2);
  A << 0.1, 1, -0.3, -2, 0.4, 0.5, 0.7, 0, -1;
  B << 1, 0, 0.5, 1, 0, 2;
  const auto one = zero_order_hold(A, B, 0.05), two = zero_order_hold(A, B, 0.1);
  EXPECT_LT((two.Ad - one.Ad * one.Ad).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((two.Bd - (one.Ad * one.Bd + one.Bd)).cwiseAbs().maxCoeff(), 1e-14);
}

TEST(ZeroOrderHold, BadInputIsRejected) {
  Matrix A(2, 2), B(3, 1);
  A << 0, 1, -1, 0;
  B << 0, 1, 0;
  EXPECT_THROW(zero_order_hold(A, B, 0.1), InputError);
  EXPECT_THROW(zero_order_hold(A, Matrix::Zero(2, 1), -0.1), InputError);
  EXPECT_THROW(zero_order_hold(A, Matrix::Zero(2, 1), std::nan("")), InputError);
}

}  // namespace
}  // namespace ptsim::math
