// Tests of the linear-algebra helpers (engine/math/linalg.hpp).
// Ground truths: the exact message formats documented in the header, and closed-form singular
// values / eigenvalues of small matrices.

#include "math/linalg.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "test_matrices.hpp"

namespace ptsim::math {
namespace {

using namespace test_matrices;  // kEps, mat2, basis3

std::string message_of_shape(const Matrix& M, Eigen::Index r, Eigen::Index c,
                             const std::string& name) {
  try {
    require_shape(M, r, c, name);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no exception";
}

std::string message_of_finite(const Matrix& M, const std::string& name) {
  try {
    require_finite(M, name);
  } catch (const InputError& e) {
    return e.what();
  }
  return "no exception";
}

TEST(Linalg, RequireShapeAcceptsMatchingAndWildcardShapes) {
  const Matrix M = Matrix::Zero(2, 3);
  EXPECT_NO_THROW(require_shape(M, 2, 3, "K"));
  EXPECT_NO_THROW(require_shape(M, -1, 3, "K"));
  EXPECT_NO_THROW(require_shape(M, 2, -1, "K"));
  EXPECT_NO_THROW(require_shape(M, -1, -1, "K"));
}

TEST(Linalg, RequireShapeNamesFieldAndSizes) {
  const Matrix M = Matrix::Zero(2, 2);
  EXPECT_EQ(message_of_shape(M, 1, 2, "K"), "K: expected 1x2, got 2x2");
  EXPECT_EQ(message_of_shape(M, -1, 3, "B"), "B: expected anyx3, got 2x2");
  EXPECT_EQ(message_of_shape(M, 3, -1, "A"), "A: expected 3xany, got 2x2");
  EXPECT_THROW(require_shape(M, 2, 3, "X"), std::invalid_argument);  // InputError is-a
}

TEST(Linalg, RequireFiniteNamesFirstBadEntry) {
  Matrix M = Matrix::Ones(3, 2);
  EXPECT_NO_THROW(require_finite(M, "A"));
  EXPECT_NO_THROW(require_finite(Matrix(0, 0), "A"));
  M(2, 0) = std::numeric_limits<double>::infinity();
  M(1, 1) = std::numeric_limits<double>::quiet_NaN();
  // Column-major scan: (3, 1) comes before (2, 2). Indices are 1-based in messages.
  const std::string m = message_of_finite(M, "A");
  EXPECT_EQ(m, "A: entry (3, 1) is inf, expected a finite number");
  M(2, 0) = 1.0;
  const std::string m2 = message_of_finite(M, "B");
  EXPECT_EQ(m2.rfind("B: entry (2, 2) is ", 0), 0u) << m2;
  EXPECT_NE(m2.find("nan"), std::string::npos) << m2;
}

TEST(Linalg, ConditionNumberOfKnownMatrices) {
  // diag(1, 1e-3): singular values are the diagonal; the SVD of a diagonal matrix is exact up to
  // rounding of one division.
  Matrix D = Matrix::Zero(2, 2);
  D.diagonal() << 1.0, 1e-3;
  EXPECT_NEAR(condition_number(D), 1e3, 1e3 * 4 * kEps);
  // A rotation is orthogonal: cond = 1 (Jacobi SVD of a 2x2 rotation, a few ulp).
  const double t = 0.7;
  Matrix R(2, 2);
  R << std::cos(t), -std::sin(t), std::sin(t), std::cos(t);
  EXPECT_NEAR(condition_number(R), 1.0, 8 * kEps);
  // [[1, 1], [0, 1]]: singular values (sqrt5 +- 1)/2, cond = (3 + sqrt5)/2 (golden ratio
  // squared). Closed form; the two-sided Jacobi SVD is accurate to a few ulp here.
  Matrix J(2, 2);
  J << 1, 1, 0, 1;
  EXPECT_NEAR(condition_number(J), (3.0 + std::sqrt(5.0)) / 2.0, 16 * kEps);
  // Singular: infinity, exactly (sigma_min = 0 for a matrix with a zero column).
  Matrix S(2, 2);
  S << 1, 0, 2, 0;
  EXPECT_EQ(condition_number(S), std::numeric_limits<double>::infinity());
  EXPECT_EQ(condition_number(Matrix(0, 0)), 1.0);
}

TEST(Linalg, SymmetricEigenvalueBounds) {
  // Symmetric part of [[2, 1], [0, 3]] is [[2, 0.5], [0.5, 3]]: eigenvalues 2.5 -+ sqrt(0.5).
  Matrix M(2, 2);
  M << 2, 1, 0, 3;
  // 2x2 symmetric eigenproblem with O(1) entries: a few ulp of the largest eigenvalue.
  EXPECT_NEAR(lambda_min_sym(M), 2.5 - std::sqrt(0.5), 16 * kEps);
  EXPECT_NEAR(lambda_max_sym(M), 2.5 + std::sqrt(0.5), 16 * kEps);
  EXPECT_EQ(lambda_min_sym(Matrix(0, 0)), std::numeric_limits<double>::infinity());
  EXPECT_EQ(lambda_max_sym(Matrix(0, 0)), -std::numeric_limits<double>::infinity());
}

TEST(Linalg, RelativeResidualUsesScaleFloorOfOne) {
  Matrix M(1, 2);
  M << 3, 4;  // Frobenius norm 5, exactly representable
  EXPECT_DOUBLE_EQ(relative_residual(M, 10.0), 0.5);
  EXPECT_DOUBLE_EQ(relative_residual(M, 0.1), 5.0);  // scale floored at 1
}

}  // namespace
}  // namespace ptsim::math
