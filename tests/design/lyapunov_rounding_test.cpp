// Tests of round_for_settling_rate (lyapunov_rounding.hpp) on synthetic exact solutions: with
// P = L L^T and any skew-symmetric Omega, M = L^{-T} Omega L^T satisfies P M + M^T P =
// L (Omega + Omega^T) L^T = 0, so the whitened residual of a rounding of P is that rounding's
// alone. Ground truth: that residual recomputed here from its definition, against nearest
// rounding.
#include "design/lyapunov_rounding.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

namespace ptsim::design {
namespace {

using math::Matrix;

struct Case {
  ExtendedMatrix P, M;
};

// P with a unit diagonal and cond(P) ~ 10^decades (a random orthogonal U, eigenvalues
// 10^(-decades i / (n-1)), then diagonal scaling to a unit diagonal): the situation of P_T in the
// simulator's coordinates xi, whose Jacobi scaling has removed every grading a diagonal can, and
// an M of norm ~ `rate` (the closed loop's rotation per T).
Case unit_diagonal_case(int n, double decades, double rate, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  ExtendedMatrix R(n, n), Omega(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) R(i, j) = g(rng), Omega(i, j) = g(rng);
  const ExtendedMatrix U = Eigen::HouseholderQR<ExtendedMatrix>(R).householderQ();
  ExtendedMatrix ev = ExtendedMatrix::Zero(n, n);
  for (int i = 0; i < n; ++i) ev(i, i) = std::pow(10.0L, -decades * i / (n - 1.0L));
  Case c;
  c.P = U * ev * U.transpose();
  const Eigen::Matrix<long double, Eigen::Dynamic, 1> s = c.P.diagonal().cwiseSqrt().cwiseInverse();
  c.P = s.asDiagonal() * c.P * s.asDiagonal();
  c.P = ExtendedMatrix(0.5L * (c.P + c.P.transpose()));
  const ExtendedMatrix L = Eigen::LLT<ExtendedMatrix>(c.P).matrixL();
  const ExtendedMatrix skew = static_cast<long double>(rate / n) * (Omega - Omega.transpose());
  c.M = L.transpose().triangularView<Eigen::Upper>().solve(ExtendedMatrix(skew * L.transpose()));
  return c;
}

// ||L^{-1} (Pd M + M^T Pd) L^{-T}||_F with P = L L^T (the quantity minimised).
long double whitened_residual(const Case& c, const Matrix& Pd) {
  const ExtendedMatrix Pl = Pd.cast<long double>();
  const Eigen::LLT<ExtendedMatrix> llt(c.P);
  const ExtendedMatrix half = llt.matrixL().solve(ExtendedMatrix(Pl * c.M + c.M.transpose() * Pl));
  return llt.matrixL().solve(ExtendedMatrix(half.transpose())).norm();
}

TEST(LyapunovRounding, StaysNearNearestAndReducesTheResidual) {
  constexpr int kMaxUlps = 1 << 16;
  long double sum_before = 0, sum_after = 0;
  for (unsigned seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const Case c = unit_diagonal_case(8, 6.0, 300.0, seed);
    const Matrix nearest = ExtendedMatrix(c.P).cast<double>();
    const Matrix Pd = round_for_settling_rate(c.P, c.M, kMaxUlps);
    // Exactly symmetric, diagonal as rounded to nearest, off-diagonal within kMaxUlps ulps.
    EXPECT_EQ((Pd - Pd.transpose()).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((Pd.diagonal() - nearest.diagonal()).cwiseAbs().maxCoeff(), 0.0);
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < j; ++i) {
        const double v = std::abs(nearest(i, j));
        const double ulp = std::nextafter(v, std::numeric_limits<double>::infinity()) - v;
        EXPECT_LE(std::abs(Pd(i, j) - nearest(i, j)), kMaxUlps * ulp);
      }
    const long double before = whitened_residual(c, nearest), after = whitened_residual(c, Pd);
    std::printf("  seed %u: whitened residual %.3Le nearest, %.3Le chosen\n", seed, before, after);
    // Never worse than nearest rounding (the result is kept only if its residual, evaluated
    // afresh, is smaller).
    EXPECT_LE(after, before);
    sum_before += before;
    sum_after += after;
  }
  // On these dense cases (cond P 1e6, no structure) the search gains 2.1x..21x per seed (measured;
  // 4.4x over the five); on the integrator chains 100x (prescribed_time_design_test.cpp). 2x.
  EXPECT_LE(sum_after, sum_before / 2.0L);
}

// A well-conditioned P has nothing to gain: the result is nearest rounding or within rounding of
// it in residual (both at ~eps ||M||).
TEST(LyapunovRounding, WellConditionedStaysAtRoundingLevel) {
  const Case c = unit_diagonal_case(6, 0.5, 1.0, 7);
  const Matrix Pd = round_for_settling_rate(c.P, c.M);
  const long double scale = c.M.norm();
  EXPECT_LE(whitened_residual(c, Pd), 1e-14L * scale);
}

}  // namespace
}  // namespace ptsim::design
