#include "math/dilation.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

namespace ptsim::math {

namespace {

// The eigenbasis is accepted only if it reproduces G_d: ||G_d V - V Lambda||_F <= this *
// max(1, ||G_d||_F). A backward-stable eigensolver leaves a residual of a few eps * ||G_d||; the
// realification of a column whose eigenvalue has |Im| <= kRealSpectrumTolerance*|lambda| adds at
// most ~1e-12 relative. 1e-9 keeps a wide margin over both and still rejects a basis that is not an
// eigenbasis (which would make the fast path silently wrong rather than merely inaccurate).
constexpr double kEigenResidualTolerance = 1e-9;

// P is accepted as symmetric if max|P - P^T| <= this * max|P|. A P that comes from an SDP solver or
// from inverting X is symmetric only up to ~cond * eps (1e-14..1e-12 for the designs of ptsim);
// 1e-10 accepts those and rejects a genuinely non-symmetric matrix. The symmetric part is used.
constexpr double kSymmetryTolerance = 1e-10;

std::string format_complex(std::complex<double> z) {
  std::ostringstream s;
  s.precision(6);
  s << z.real();
  if (z.imag() != 0.0) s << (z.imag() < 0 ? " - " : " + ") << std::abs(z.imag()) << "i";
  return s.str();
}

// Turns an eigenvector of a (numerically) real eigenvalue into a real unit vector: divide out the
// phase of its largest entry, then drop the (rounding-level) imaginary part. Eigen returns real
// eigenvectors for 1x1 Schur blocks already; this matters only for a 2x2 block whose pair is real
// to within kRealSpectrumTolerance. Returns false for a vanishing column.
bool realify_column(const Eigen::VectorXcd& v, Eigen::Ref<Vector> out) {
  Eigen::Index k = 0;
  v.cwiseAbs().maxCoeff(&k);
  const double mag = std::abs(v(k));
  if (!(mag > 0.0)) return false;
  const std::complex<double> phase = std::conj(v(k)) / mag;
  out = (v * phase).real();
  const double norm = out.norm();
  if (!(norm > 0.0)) return false;
  out /= norm;  // unit columns: cond(V) then measures only the angles between eigenvectors
  return true;
}

// Validates the weight P of ||x|| = sqrt(x^T P x) and returns its symmetric part.
Matrix checked_symmetric_P(const Matrix& P, Eigen::Index n) {
  require_shape(P, n, n, "P");
  require_finite(P, "P");
  const double scale = P.cwiseAbs().maxCoeff();
  const double asym = (P - P.transpose()).cwiseAbs().maxCoeff();
  if (asym > kSymmetryTolerance * scale) {
    std::ostringstream msg;
    msg << "P: expected a symmetric matrix, got max|P - P^T| = " << asym << " (max|P| = " << scale
        << ")";
    throw InputError(msg.str());
  }
  return 0.5 * (P + P.transpose());
}

}  // namespace

Dilation::Dilation(const Matrix& generator) : generator_(generator) {
  const Eigen::Index n = generator.rows();
  if (n == 0) throw InputError("G_d: expected a non-empty square matrix, got 0x" +
                               std::to_string(generator.cols()));
  require_shape(generator, n, n, "G_d");
  require_finite(generator, "G_d");

  Eigen::EigenSolver<Matrix> es(generator, /*computeEigenvectors=*/true);
  if (es.info() != Eigen::Success)
    throw InputError("G_d: the eigenvalue computation (real Schur form) did not converge");
  const Eigen::VectorXcd& lambda = es.eigenvalues();

  // Anti-Hurwitz test (the group exp(s G_d) is a dilation iff every Re(lambda) > 0). No tolerance:
  // an eigenvalue on the imaginary axis gives a group that does not dilate, and a margin would be
  // arbitrary; a strictly monotone d (what the norm needs) has min Re(lambda) >= alpha > 0 anyway.
  Eigen::Index worst = 0;
  lambda.real().minCoeff(&worst);
  min_re_ = lambda.real().minCoeff();
  max_re_ = lambda.real().maxCoeff();
  if (!(min_re_ > 0.0)) {
    std::ostringstream msg;
    msg << "G_d: expected an anti-Hurwitz matrix (every eigenvalue with positive real part) so "
           "that exp(s G_d) is a dilation, got eigenvalue "
        << format_complex(lambda(worst));
    throw InputError(msg.str());
  }

  eigenvalues_ = lambda.real();

  bool real_spectrum = true;
  for (Eigen::Index i = 0; i < n; ++i)
    if (std::abs(lambda(i).imag()) > kRealSpectrumTolerance * std::max(1.0, std::abs(lambda(i))))
      real_spectrum = false;
  if (!real_spectrum) return;  // general path; V and V^{-1} stay empty

  const Eigen::MatrixXcd vectors = es.eigenvectors();
  Matrix V(n, n);
  for (Eigen::Index k = 0; k < n; ++k)
    if (!realify_column(vectors.col(k), V.col(k))) return;

  const double residual = (generator * V - V * eigenvalues_.asDiagonal()).norm();
  if (!(residual <= kEigenResidualTolerance * std::max(1.0, generator.norm()))) return;
  // A defective G_d (e.g. a Jordan block) yields (numerically) parallel eigenvectors, i.e. a
  // huge cond(V); such generators take the general path.
  if (!(condition_number(V) <= kMaxEigenbasisCondition)) return;

  V_inv_ = V.fullPivLu().inverse();
  V_ = std::move(V);
  diagonal_ = true;
}

void Dilation::matrix(double s, Eigen::Ref<Matrix> out) const {
  const Eigen::Index n = dimension();
  if (out.rows() != n || out.cols() != n) {
    std::ostringstream msg;
    msg << "Dilation::matrix: expected a " << n << "x" << n << " output, got " << out.rows() << "x"
        << out.cols();
    throw InputError(msg.str());
  }
  if (!diagonal_) {
    out = (s * generator_).exp();  // scaling and squaring with Pade approximants (allocates)
    return;
  }
  // out = sum_k e^{s lambda_k} V(:,k) V^{-1}(k,:): n rank-one updates written as column axpys, so
  // that Eigen creates no temporary (a product with a diagonal-scaled operand would).
  out.setZero();
  for (Eigen::Index k = 0; k < n; ++k) {
    const double ek = std::exp(s * eigenvalues_(k));
    for (Eigen::Index j = 0; j < n; ++j) out.col(j) += (ek * V_inv_(k, j)) * V_.col(k);
  }
}

Matrix Dilation::matrix(double s) const {
  Matrix out(dimension(), dimension());
  matrix(s, out);
  return out;
}

void Dilation::apply(double s, const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> out) const {
  const Eigen::Index n = dimension();
  if (x.size() != n || out.size() != n) {
    std::ostringstream msg;
    msg << "Dilation::apply: expected vectors of size " << n << ", got x of size " << x.size()
        << " and out of size " << out.size();
    throw InputError(msg.str());
  }
  if (!diagonal_) {
    const Vector tmp = (s * generator_).exp() * x;  // tmp: `out` may alias `x`
    out = tmp;
    return;
  }
  // c = e^{s lambda} .* (V^{-1} x) is kept on the stack (no allocation for n <= kStackSize) and
  // computed completely before `out` is written, so `out` may alias `x`.
  constexpr int kStackSize = 64;
  using StackVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kStackSize, 1>;
  auto scatter = [&](auto& c) {
    c.setZero();
    for (Eigen::Index j = 0; j < n; ++j) c += x(j) * V_inv_.col(j);
    for (Eigen::Index k = 0; k < n; ++k) c(k) *= std::exp(s * eigenvalues_(k));
    out.setZero();
    for (Eigen::Index k = 0; k < n; ++k) out += c(k) * V_.col(k);
  };
  if (n <= kStackSize) {
    StackVector c(n);
    scatter(c);
  } else {
    Vector c(n);
    scatter(c);
  }
}

Dilation::MonotonicityRates Dilation::monotonicity_rates(const Matrix& P) const {
  const Matrix Ps = checked_symmetric_P(P, dimension());
  Eigen::LLT<Matrix> llt(Ps);
  if (llt.info() != Eigen::Success)
    throw InputError("P: expected a symmetric positive definite matrix (the weight of ||x|| = "
                     "sqrt(x^T P x)), but its Cholesky factorisation failed");
  // With z = d(s)x and P = L L^T, w = L^T z:
  //   d/ds ln||z|| = z^T (P G + G^T P) z / (2 z^T P z) = w^T S w / w^T w,
  //   S = L^{-1}(P G + G^T P)L^{-T} / 2 = sym(L^T G L^{-T})   (since L^{-1} P = L^T).
  // Hence alpha = lambda_min(S), beta = lambda_max(S) bound the logarithmic growth rate, and
  // S is orthogonally similar to P^{-1/2}(P G + G^T P)P^{-1/2}/2 (L = P^{1/2} U, U orthogonal).
  const Matrix L = llt.matrixL();
  const Matrix C = llt.matrixL().solve(generator_.transpose());  // L^{-1} G^T = (G L^{-T})^T
  const Matrix A = L.transpose() * C.transpose();                  // L^T G L^{-T}
  Eigen::SelfAdjointEigenSolver<Matrix> es(0.5 * (A + A.transpose()), Eigen::EigenvaluesOnly);
  return {es.eigenvalues().minCoeff(), es.eigenvalues().maxCoeff()};
}

}  // namespace ptsim::math
