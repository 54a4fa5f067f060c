// Tests of math::Dilation (paper, section "Linear dilations": eq. Gd, eq. mon_d_P).
//
// Ground truths, none of which uses the code under test:
//  - closed forms: exp(s diag(g)) = diag(e^{s g_i}); exp(s [[1,1],[0,1]]) = e^s [[1, s], [0, 1]];
//    exp(s [[a,-b],[b,a]]) = e^{a s} [[cos bs, -sin bs], [sin bs, cos bs]];
//  - Eigen's scaling-and-squaring matrix exponential (unsupported/Eigen/MatrixFunctions), which
//    never looks at an eigenbasis, for the fast path;
//  - the group law d(s) d(t) = d(s + t), an identity the implementation does not use;
//  - monotonicity rates from the symmetric square root P^{-1/2} (the header's formula) instead of
//    the implementation's Cholesky factor.

#include "math/dilation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <unsupported/Eigen/MatrixFunctions>

// The shared allocation counter (it defines malloc, so exactly one source file of math_tests
// includes it: this one; homogeneous_norm_test.cpp reaches it through the functions below).
#include "../support/allocation_counter.hpp"
#include "test_matrices.hpp"

namespace ptsim::test {
bool allocation_counting_available() {
#ifdef PTSIM_NO_MALLOC_COUNTER
  return false;
#else
  return true;
#endif
}
void start_counting_allocations() { ptsim::testing::start_counting(); }
long stop_counting_allocations() { return ptsim::testing::stop_counting(); }
}  // namespace ptsim::test

namespace ptsim::math {
namespace {

using namespace test_matrices;  // kEps, mat2, basis3

Matrix diagonalizable3() {
  const Matrix T = basis3();
  return T * Eigen::Vector3d(3.0, 2.0, 1.0).asDiagonal() * T.inverse();
}
// A generator of the kind ptsim::design produces for a 2-input chain: block upper triangular with
// blocks 1*I_2, 2*I_2, 3*I_1 (repeated eigenvalues, still diagonalisable), in a rotated basis.
Matrix design_like5() {
  Matrix T = Matrix::Zero(5, 5);
  T.diagonal() << 1, 1, 2, 2, 3;
  T(0, 2) = 0.7;
  T(1, 3) = -0.4;
  T(1, 2) = 0.3;
  T(0, 4) = 1.3;
  T(2, 4) = 0.2;
  T(3, 4) = 0.5;
  Matrix R(5, 5);
  R << 0.9, -0.1, 0.2, 0.0, 0.3,  //
      0.1, 1.1, 0.0, -0.2, 0.1,   //
      -0.3, 0.2, 1.0, 0.1, 0.0,   //
      0.0, 0.1, -0.2, 0.8, 0.2,   //
      0.2, 0.0, 0.1, 0.3, 1.2;
  return R * T * R.inverse();
}

// Relative Frobenius distance.
double rel_diff(const Matrix& A, const Matrix& B) { return (A - B).norm() / B.norm(); }

TEST(Dilation, DiagonalGeneratorMatchesClosedForm) {
  const Dilation d(mat2(2.0, 0.0, 0.0, 1.0));
  ASSERT_TRUE(d.diagonalizable());
  EXPECT_DOUBLE_EQ(d.min_real_eigenvalue(), 1.0);
  EXPECT_DOUBLE_EQ(d.max_real_eigenvalue(), 2.0);
  for (double s : {-3.0, -0.5, 0.0, 0.7, 4.0}) {
    const Matrix M = d.matrix(s);
    // For a diagonal G_d the eigenbasis is the identity (up to order), so each entry is one
    // std::exp (<= 1 ulp) times exact 0/1 factors: 4 eps relative is a safe bound.
    EXPECT_NEAR(M(0, 0), std::exp(2 * s), 4 * kEps * std::exp(2 * s)) << "s = " << s;
    EXPECT_NEAR(M(1, 1), std::exp(s), 4 * kEps * std::exp(s)) << "s = " << s;
    EXPECT_EQ(M(0, 1), 0.0);
    EXPECT_EQ(M(1, 0), 0.0);
  }
}

TEST(Dilation, FastPathAgreesWithMatrixExponential) {
  for (const Matrix& G : {diagonalizable3(), design_like5()}) {
    const Dilation d(G);
    ASSERT_TRUE(d.diagonalizable());
    // Columns are normalised.
    for (Eigen::Index k = 0; k < G.rows(); ++k)
      EXPECT_NEAR(d.eigenvectors().col(k).norm(), 1.0, 8 * kEps);
    EXPECT_LT(condition_number(d.eigenvectors()), Dilation::kMaxEigenbasisCondition);
    for (double s : {-2.0, -0.3, 0.0, 0.25, 1.0, 2.5}) {
      const Matrix expected = (s * G).exp();
      // Fast path error ~ cond(V) * n * eps relative to ||d(s)|| (cond(V) < 20 here); the Pade
      // approximant is accurate to ~||sG|| * eps. Both are < 1e-13; 1e-12 keeps a margin and is
      // ten orders of magnitude below the O(1) error of a wrong eigenvector.
      EXPECT_LT(rel_diff(d.matrix(s), expected), 1e-12) << "s = " << s;
    }
  }
}

TEST(Dilation, GroupLawFastPath) {
  const Dilation d(diagonalizable3());
  const Matrix I = Matrix::Identity(3, 3);
  // d(0) = V V^{-1}: one product of a matrix and its computed inverse, error ~ cond(V) n eps
  // ~ 1e-14 (cond(V) < 20); bound 1e-12.
  EXPECT_LT((d.matrix(0.0) - I).norm(), 1e-12);
  for (double s : {-1.5, -0.2, 0.4, 1.1})
    for (double t : {-0.7, 0.3, 2.0}) {
      // Three evaluations and one product, each with relative error ~ cond(V) n eps; ||d(s)||
      // ||d(t)|| / ||d(s+t)|| <= cond(V)^2 e^{...} stays below ~1e2 for these s, t, so 1e-12 is
      // a bound with margin.
      EXPECT_LT(rel_diff(d.matrix(s) * d.matrix(t), d.matrix(s + t)), 1e-12)
          << "s = " << s << ", t = " << t;
    }
  for (double s : {-2.0, 1.0, 3.0})
    EXPECT_LT((d.matrix(s) * d.matrix(-s) - I).norm(), 1e-11) << "s = " << s;
}

TEST(Dilation, GeneralPathJordanBlock) {
  // [[1,1],[0,1]] is defective: no eigenbasis, so the general path must be used.
  const Matrix J = mat2(1.0, 1.0, 0.0, 1.0);
  const Dilation d(J);
  EXPECT_FALSE(d.diagonalizable());
  EXPECT_EQ(d.eigenvectors().size(), 0);
  EXPECT_NEAR(d.min_real_eigenvalue(), 1.0, 1e-15);
  for (double s : {-3.0, -0.4, 0.0, 0.9, 3.0}) {
    const Matrix expected = std::exp(s) * mat2(1.0, s, 0.0, 1.0);
    // Scaling and squaring: relative error ~ ||sJ|| eps < 1e-14; 1e-13 is a safe bound.
    EXPECT_LT(rel_diff(d.matrix(s), expected), 1e-13) << "s = " << s;
  }
  for (double s : {-1.0, 0.5, 2.0})
    for (double t : {-0.3, 1.7}) {
      // Same accuracy argument as above, for three exponentials and one product.
      EXPECT_LT(rel_diff(d.matrix(s) * d.matrix(t), d.matrix(s + t)), 1e-13)
          << "s = " << s << ", t = " << t;
    }
}

TEST(Dilation, GeneralPathComplexSpectrum) {
  // Eigenvalues 1 +- 2i: a dilation (positive real part) without a real eigenbasis.
  const Dilation d(mat2(1.0, -2.0, 2.0, 1.0));
  EXPECT_FALSE(d.diagonalizable());
  EXPECT_NEAR(d.min_real_eigenvalue(), 1.0, 1e-14);
  EXPECT_NEAR(d.max_real_eigenvalue(), 1.0, 1e-14);
  for (double s : {-1.0, 0.3, 1.5}) {
    const Matrix expected = std::exp(s) * mat2(std::cos(2 * s), -std::sin(2 * s),
                                               std::sin(2 * s), std::cos(2 * s));
    // As for the Jordan block: ||sG|| eps < 1e-14, bound 1e-13.
    EXPECT_LT(rel_diff(d.matrix(s), expected), 1e-13) << "s = " << s;
  }
}

TEST(Dilation, ApplyMatchesMatrixOnBothPaths) {
  const Vector x = Eigen::Vector3d(0.3, -1.2, 0.8);
  const Matrix J3 = (Matrix(3, 3) << 1, 1, 0, 0, 1, 1, 0, 0, 1).finished();
  for (const Matrix& G : {diagonalizable3(), J3}) {
    const Dilation d(G);
    for (double s : {-1.0, 0.0, 0.6}) {
      Vector out(3);
      d.apply(s, x, out);
      const Vector expected = (s * G).exp() * x;  // independent of both code paths
      // Vector version of the fast-path/Pade accuracy argument above.
      EXPECT_LT((out - expected).norm(), 1e-12 * expected.norm()) << "s = " << s;
      // out may alias x.
      Vector y = x;
      d.apply(s, y, y);
      EXPECT_LT((y - expected).norm(), 1e-12 * expected.norm()) << "aliased, s = " << s;
    }
  }
}

TEST(Dilation, FastPathDoesNotAllocate) {
  PTSIM_REQUIRE_COUNTER();
  const Dilation d(design_like5());
  ASSERT_TRUE(d.diagonalizable());
  const Vector x = Vector::LinSpaced(5, -1.0, 1.0);
  Vector out(5);
  Matrix M(5, 5);
  ptsim::testing::start_counting();
  d.apply(0.7, x, out);
  d.matrix(-0.4, M);
  const long allocations = ptsim::testing::stop_counting();
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(out.allFinite() && M.allFinite());
}

TEST(Dilation, RejectsGeneratorsThatAreNotAntiHurwitz) {
  const auto message = [](const Matrix& G) {
    try {
      Dilation d(G);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  // Saddle: eigenvalue -1.
  std::string m = message(mat2(1.0, 0.0, 0.0, -1.0));
  EXPECT_NE(m.find("G_d"), std::string::npos) << m;
  EXPECT_NE(m.find("anti-Hurwitz"), std::string::npos) << m;
  EXPECT_NE(m.find("eigenvalue -1"), std::string::npos) << m;
  // Eigenvalue 0 (nilpotent): not a dilation either.
  m = message(mat2(0.0, 1.0, 0.0, 0.0));
  EXPECT_NE(m.find("eigenvalue 0"), std::string::npos) << m;
  // A stable focus: -1 +- 2i.
  m = message(mat2(-1.0, 2.0, -2.0, -1.0));
  EXPECT_NE(m.find("eigenvalue -1 "), std::string::npos) << m;
  EXPECT_NE(m.find("2i"), std::string::npos) << m;
  // Shape and finiteness.
  m = message(Matrix::Ones(2, 3));
  EXPECT_NE(m.find("G_d: expected 2x2, got 2x3"), std::string::npos) << m;
  m = message(Matrix(0, 0));
  EXPECT_NE(m.find("G_d"), std::string::npos) << m;
  m = message(mat2(1.0, std::numeric_limits<double>::quiet_NaN(), 0.0, 1.0));
  EXPECT_NE(m.find("G_d: entry (1, 2)"), std::string::npos) << m;
}

TEST(Dilation, MonotonicityOfDiagonalGenerator) {
  // G = diag(2, 1), P = I: d/ds ln||d(s)x|| ranges over [1, 2]; alpha = 1, beta = 2 exactly.
  const Dilation d(mat2(2.0, 0.0, 0.0, 1.0));
  const auto rates = d.monotonicity_rates(Matrix::Identity(2, 2));
  // A 2x2 symmetric eigenproblem of a diagonal matrix: a few ulp.
  EXPECT_NEAR(rates.alpha, 1.0, 4 * kEps);
  EXPECT_NEAR(rates.beta, 2.0, 8 * kEps);
  EXPECT_TRUE(d.is_monotone(Matrix::Identity(2, 2)));
}

TEST(Dilation, PaperOscillatorIsMonotone) {
  // Paper, section "Numerical Example": G_d = diag(2, 1), X = [[1, -2], [-2, 5.5]], P = X^{-1}.
  // Eq. mon_d_P: P G + G^T P > 0 <=> X (P G + G^T P) X = G X + X G^T = [[4, -6], [-6, 11]] > 0
  // (trace 15, det 8), so the example is strictly monotone; alpha is the smallest generalized
  // eigenvalue of (G X + X G^T, 2 X), computed here independently in closed form.
  const Matrix G = mat2(2.0, 0.0, 0.0, 1.0);
  const Matrix X = mat2(1.0, -2.0, -2.0, 5.5);
  const Dilation d(G);
  const Matrix P = X.inverse();
  ASSERT_TRUE(d.is_monotone(P));
  // det(M - mu 2X) = 0 with M = [[4,-6],[-6,11]], 2X = [[2,-4],[-4,11]]:
  // (4 - 2mu)(11 - 11mu) - (-6 + 4mu)^2 = 6mu^2 - 18mu + 8 = 0.
  const double disc = std::sqrt(18.0 * 18.0 - 4 * 6 * 8);
  const double alpha = (18.0 - disc) / 12.0, beta = (18.0 + disc) / 12.0;
  const auto rates = d.monotonicity_rates(P);
  // P = X^{-1} is computed (cond(X) ~ 50) and the rates come from a Cholesky factor: error
  // ~ cond * eps ~ 1e-14; bound 1e-13.
  EXPECT_NEAR(rates.alpha, alpha, 1e-13);
  EXPECT_NEAR(rates.beta, beta, 1e-13);
  EXPECT_GT(rates.alpha, 0.0);
}

TEST(Dilation, MonotonicityDependsOnTheWeight) {
  // G = [[1, 3], [0, 1]] is a dilation, but P G + G^T P = [[2, 3], [3, 2]] (eigenvalues -1, 5) is
  // indefinite for P = I: alpha = -1/2, not monotone. With P = diag(1, 4) it is [[2, 3], [3, 8]]
  // (det 7 > 0): monotone.
  const Dilation d(mat2(1.0, 3.0, 0.0, 1.0));
  const auto rates = d.monotonicity_rates(Matrix::Identity(2, 2));
  EXPECT_NEAR(rates.alpha, -0.5, 1e-14);  // 2x2 symmetric eigenproblem, entries O(1)
  EXPECT_NEAR(rates.beta, 2.5, 1e-14);
  EXPECT_FALSE(d.is_monotone(Matrix::Identity(2, 2)));
  EXPECT_TRUE(d.is_monotone(mat2(1.0, 0.0, 0.0, 4.0)));
}

TEST(Dilation, RatesMatchSymmetricSquareRootFormula) {
  const Matrix G = design_like5();
  Matrix Q(5, 5);
  Q << 2.0, 0.3, -0.2, 0.1, 0.0,  //
      0.3, 1.5, 0.4, 0.0, -0.1,   //
      -0.2, 0.4, 1.8, 0.2, 0.3,   //
      0.1, 0.0, 0.2, 1.2, -0.4,   //
      0.0, -0.1, 0.3, -0.4, 2.2;
  const Matrix P = Q * Q.transpose();
  const Dilation d(G);
  // Header formula: alpha/beta = extreme eigenvalues of P^{-1/2}(P G + G^T P)P^{-1/2} / 2.
  Eigen::SelfAdjointEigenSolver<Matrix> sp(P);
  const Matrix Pmh = sp.operatorInverseSqrt();
  Eigen::SelfAdjointEigenSolver<Matrix> es(0.5 * Pmh * (P * G + G.transpose() * P) * Pmh);
  const auto rates = d.monotonicity_rates(P);
  // Two different factorizations of a P with cond(P) ~ 10: the rates agree to ~cond * ||G|| eps;
  // 1e-12 is a safe bound.
  EXPECT_NEAR(rates.alpha, es.eigenvalues().minCoeff(), 1e-12);
  EXPECT_NEAR(rates.beta, es.eigenvalues().maxCoeff(), 1e-12);

  // And the rates bound the growth: e^{alpha s}||x|| <= ||d(s)x|| <= e^{beta s}||x||, s >= 0.
  const auto wnorm = [&](const Vector& v) { return std::sqrt(v.dot(P * v)); };
  for (int k = 0; k < 20; ++k) {
    const Vector x = Vector::Random(5);
    for (double s : {0.1, 0.5, 2.0}) {
      const Vector z = (s * G).exp() * x;
      const double ratio = wnorm(z) / wnorm(x);
      // Rounding slack 1e-12 relative (the bounds are attained for extremal directions).
      EXPECT_GE(ratio, std::exp(rates.alpha * s) * (1 - 1e-12));
      EXPECT_LE(ratio, std::exp(rates.beta * s) * (1 + 1e-12));
    }
  }
}

TEST(Dilation, MonotonicityRejectsInvalidWeights) {
  const Dilation d(mat2(2.0, 0.0, 0.0, 1.0));
  EXPECT_THROW(d.monotonicity_rates(mat2(1.0, 2.0, 2.0, 1.0)), InputError);  // indefinite
  EXPECT_THROW(d.monotonicity_rates(mat2(1.0, 0.5, 0.0, 1.0)), InputError);  // not symmetric
  EXPECT_THROW(d.monotonicity_rates(Matrix::Identity(3, 3)), InputError);   // wrong size
  try {
    d.monotonicity_rates(mat2(1.0, 2.0, 2.0, 1.0));
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("P: expected a symmetric positive definite"),
              std::string::npos)
        << e.what();
  }
  try {
    d.monotonicity_rates(Matrix::Identity(3, 3));
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("P: expected 2x2, got 3x3"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace ptsim::math
