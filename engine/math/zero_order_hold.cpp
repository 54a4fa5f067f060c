#include "math/zero_order_hold.hpp"

#include <cmath>
#include <string>

#include <unsupported/Eigen/MatrixFunctions>

namespace ptsim::math {

ZeroOrderHold zero_order_hold(const Matrix& A, const Matrix& B, double h) {
  require_shape(A, A.rows(), A.rows(), "zero_order_hold: A");
  require_shape(B, A.rows(), -1, "zero_order_hold: B");
  require_finite(A, "zero_order_hold: A");
  require_finite(B, "zero_order_hold: B");
  if (!(std::isfinite(h) && h >= 0))
    throw InputError("zero_order_hold: expected a hold h >= 0, got " + std::to_string(h));
  const Eigen::Index n = A.rows(), m = B.cols();
  Matrix augmented = Matrix::Zero(n + m, n + m);
  augmented.topLeftCorner(n, n) = A * h;
  augmented.topRightCorner(n, m) = B * h;
  const Matrix E = augmented.exp();
  return {E.topLeftCorner(n, n), E.topRightCorner(n, m)};
}

}  // namespace ptsim::math
