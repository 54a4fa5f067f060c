#include "math/linalg.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace ptsim::math {

void require_shape(const Matrix& M, Eigen::Index rows, Eigen::Index cols, const std::string& name) {
  const bool rows_ok = rows < 0 || M.rows() == rows;
  const bool cols_ok = cols < 0 || M.cols() == cols;
  if (rows_ok && cols_ok) return;
  std::ostringstream msg;
  msg << name << ": expected " << (rows < 0 ? std::string("any") : std::to_string(rows)) << "x"
      << (cols < 0 ? std::string("any") : std::to_string(cols)) << ", got " << M.rows() << "x"
      << M.cols();
  throw InputError(msg.str());
}

void require_finite(const Matrix& M, const std::string& name) {
  for (Eigen::Index j = 0; j < M.cols(); ++j)
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      if (!std::isfinite(M(i, j))) {
        std::ostringstream msg;
        msg << name << ": entry (" << i + 1 << ", " << j + 1 << ") is " << M(i, j)
            << ", expected a finite number";
        throw InputError(msg.str());
      }
}

double lambda_min_sym(const Matrix& M) {
  if (M.size() == 0) return std::numeric_limits<double>::infinity();
  Eigen::SelfAdjointEigenSolver<Matrix> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
  return es.eigenvalues().minCoeff();
}

double lambda_max_sym(const Matrix& M) {
  if (M.size() == 0) return -std::numeric_limits<double>::infinity();
  Eigen::SelfAdjointEigenSolver<Matrix> es(0.5 * (M + M.transpose()), Eigen::EigenvaluesOnly);
  return es.eigenvalues().maxCoeff();
}

double spectral_radius(const Matrix& M) {
  if (M.size() == 0) return 0.0;
  Eigen::EigenSolver<Matrix> es(M, /*computeEigenvectors=*/false);
  if (es.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

double condition_number(const Matrix& M) {
  if (M.size() == 0) return 1.0;
  Eigen::JacobiSVD<Matrix> svd(M);
  const auto& s = svd.singularValues();
  const double smin = s(s.size() - 1);
  return smin > 0 ? s(0) / smin : std::numeric_limits<double>::infinity();
}

double relative_residual(const Matrix& M, double scale) {
  return M.norm() / std::max(1.0, scale);
}

double quadratic_norm(const Matrix& P, const Eigen::Ref<const Vector>& x) {
  // Outside this range the square has lost digits to underflow or is about to overflow.
  constexpr double kPlainLow = 1e-280, kPlainHigh = 1e280;
  const double q = x.dot(P * x);
  if (q >= kPlainLow && q <= kPlainHigh) return std::sqrt(q);
  const double s = x.cwiseAbs().maxCoeff();
  if (!(s > 0) || !std::isfinite(s)) return std::sqrt(q);
  const Vector y = x / s;
  return s * std::sqrt(y.dot(P * y));
}

}  // namespace ptsim::math
