#include "design/certificate.hpp"

#include <cmath>
#include <complex>
#include <cstdio>
#include <limits>
#include <sstream>
#include <string>

#include "math/constants.hpp"

namespace ptsim::design {

namespace {

using math::Matrix;
using math::relative_residual;

// Eigenvalues of a general real matrix; empty on non-convergence (the caller reports infinity).
Eigen::VectorXcd eigenvalues(const Matrix& M) {
  Eigen::EigenSolver<Matrix> es(M, /*computeEigenvectors=*/false);
  if (es.info() != Eigen::Success) return {};
  return es.eigenvalues();
}

// cond(V) for G = V diag(lambda) V^{-1}, with V made of an orthonormal basis of each eigenspace.
// Eigen's EigenSolver back-substitutes eigenvectors from the Schur form, which is unreliable for
// repeated eigenvalues, and repeated eigenvalues are the rule here (the spectrum of a designed
// G_d is {1, .., k} with multiplicities r_i). So eigenvalues are grouped into clusters and each
// eigenspace is taken as the trailing right singular vectors of G - lambda I; a cluster of size p
// whose p-th smallest singular value is not at rounding level means a Jordan block: infinity.
double eigenbasis_condition(const Matrix& G) {
  using CMatrix = Eigen::MatrixXcd;
  const Eigen::Index n = G.rows();
  if (n == 0) return 1.0;
  const Eigen::VectorXcd lambda = eigenvalues(G);
  if (lambda.size() != n) return kInf;
  const double scale = std::max(1.0, G.norm());
  // Eigenvalues of a semisimple multiple eigenvalue are computed to O(eps cond) and those of a
  // Jordan block of size p to O(eps^(1/p)); 1e-6 relative groups the former and (for p <= 2)
  // also the latter, whose defect is then caught by the singular-value test.
  const double cluster_tol = 1e-6 * scale;
  const double null_tol = 1e-8 * scale;  // eigenspace singular values: rounding level is ~1e-15
  std::vector<bool> used(static_cast<std::size_t>(n), false);
  CMatrix V(n, n);
  Eigen::Index filled = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    if (used[static_cast<std::size_t>(i)]) continue;
    std::complex<double> centre = 0;
    Eigen::Index p = 0;
    for (Eigen::Index j = i; j < n; ++j)
      if (!used[static_cast<std::size_t>(j)] && std::abs(lambda(j) - lambda(i)) <= cluster_tol) {
        used[static_cast<std::size_t>(j)] = true;
        centre += lambda(j);
        ++p;
      }
    centre /= static_cast<double>(p);
    const CMatrix S = G.cast<std::complex<double>>() - centre * CMatrix::Identity(n, n);
    Eigen::JacobiSVD<CMatrix> svd(S, Eigen::ComputeFullV);
    const auto& s = svd.singularValues();
    if (s(n - p) > null_tol) return kInf;  // fewer than p independent eigenvectors
    V.middleCols(filled, p) = svd.matrixV().rightCols(p);
    filled += p;
  }
  Eigen::JacobiSVD<CMatrix> svd(V);
  const auto& s = svd.singularValues();
  return s(n - 1) > 0 ? s(0) / s(n - 1) : kInf;
}

using LMatrix = ExtendedMatrix;

// max |lambda(S, W)| / min lambda(D, W) for symmetric S, D and W > 0, with W = L L^T:
// lambda(., W) are the eigenvalues of L^{-1} . L^{-T}. Infinity unless W is positive definite and
// min lambda(D, W) > 0.
double generalised_eigenvalue_ratio(const LMatrix& S, const LMatrix& D, const LMatrix& W) {
  const Eigen::LLT<LMatrix> llt(W);
  if (llt.info() != Eigen::Success) return kInf;
  const auto whiten = [&](const LMatrix& M) {
    const LMatrix half = llt.matrixL().solve(M);
    const LMatrix full = llt.matrixL().solve(half.transpose());
    return LMatrix(0.5L * (full + full.transpose()));  // a temporary: no aliasing
  };
  const Eigen::SelfAdjointEigenSolver<LMatrix> es_s(whiten(S), Eigen::EigenvaluesOnly);
  const Eigen::SelfAdjointEigenSolver<LMatrix> es_d(whiten(D), Eigen::EigenvaluesOnly);
  if (es_s.info() != Eigen::Success || es_d.info() != Eigen::Success) return kInf;
  const long double den = es_d.eigenvalues().minCoeff();
  if (!(den > 0.0L)) return kInf;
  return static_cast<double>(es_s.eigenvalues().cwiseAbs().maxCoeff() / den);
}

// Smallest eigenvalue of a symmetric M, accurate also for the graded matrices of long chains
// (cond up to ~1e20, far beyond 1/eps: a plain eigensolver there returns lambda_min to an absolute
// error eps ||M||, i.e. with a random sign). With D = diag(M)^{-1/2}, M~ = D M D has a unit diagonal;
// when its Cholesky factorisation (long double) exists, M > 0 and lambda_min(M) = 1 / lambda_max(M^{-1})
// with M^{-1} = D M~^{-1} D: the largest eigenvalue of a symmetric matrix is computed to a small
// relative error. Otherwise M is not numerically positive definite and the plain value is returned.
double lambda_min_graded(const Matrix& M) {
  const double plain = math::lambda_min_sym(M);
  if (!(M.diagonal().minCoeff() > 0.0)) return plain;
  const LMatrix d = M.diagonal().cast<long double>().cwiseSqrt().cwiseInverse().asDiagonal();
  const LMatrix scaled = d * M.cast<long double>() * d;
  const Eigen::LLT<LMatrix> llt(LMatrix(0.5L * (scaled + scaled.transpose())));
  if (llt.info() != Eigen::Success) return plain;
  const LMatrix inv = d * llt.solve(LMatrix::Identity(M.rows(), M.cols())) * d;
  const Eigen::SelfAdjointEigenSolver<LMatrix> es(LMatrix(0.5L * (inv + inv.transpose())),
                                                  Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success) return plain;
  const long double top = es.eigenvalues().maxCoeff();
  return top > 0.0L ? static_cast<double>(1.0L / top) : plain;
}

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", x);
  return buf;
}

}  // namespace

Certificate certify(const math::Matrix& A, const math::Matrix& B, const math::Matrix& G0,
                    const math::Matrix& Y0, const math::Matrix& Gd, const math::Matrix& K0,
                    const math::Matrix& X, const math::Matrix& Y, const math::Matrix& K) {
  const Eigen::Index n = A.rows(), m = B.cols();
  math::require_shape(A, n, n, "A");
  math::require_shape(B, n, m, "B");
  math::require_shape(G0, n, n, "G0");
  math::require_shape(Y0, m, n, "Y0");
  math::require_shape(Gd, n, n, "Gd");
  math::require_shape(K0, m, n, "K0");
  math::require_shape(X, n, n, "X");
  math::require_shape(Y, m, n, "Y");
  math::require_shape(K, m, n, "K");
  for (const auto& [M, name] : {std::pair<const Matrix&, const char*>{A, "A"}, {B, "B"},
                                {G0, "G0"}, {Y0, "Y0"}, {Gd, "Gd"}, {K0, "K0"}, {X, "X"},
                                {Y, "Y"}, {K, "K"}})
    math::require_finite(M, name);

  const Matrix I = Matrix::Identity(n, n);
  const Matrix A0 = A + B * K0;
  Certificate c;
  // eq. Y_0G_0. Note: the certificate recomputes A0 from K0; it does not trust a stored A0.
  c.residual_sylvester = relative_residual(A * G0 - G0 * A + B * Y0 - A, A.norm());
  c.residual_G0B = relative_residual(G0 * B, B.norm());
  // eq. hom_A0 with mu = -1.
  c.residual_homogeneity = relative_residual(A0 * Gd - (Gd - I) * A0, A0.norm() * Gd.norm());
  c.residual_GdB = relative_residual(Gd * B - B, B.norm());
  // eq. LMI_Rn, equality part.
  const Matrix BY = B * Y;
  const Matrix L = A0 * X + X * A0.transpose() + BY + BY.transpose() + Gd * X + X * Gd.transpose();
  const double lmi_scale =
      2.0 * (A0.norm() * X.norm() + B.norm() * Y.norm() + Gd.norm() * X.norm());
  c.residual_lmi = relative_residual(L, lmi_scale);
  c.residual_K = relative_residual(K * X - Y, Y.norm());
  c.residual_symmetry_X = relative_residual(X - X.transpose(), X.norm());
  // Inequalities of eq. LMI_Rn and eq. gen_Gd.
  c.lambda_min_X = lambda_min_graded(X);
  c.lambda_min_GdX = lambda_min_graded(Gd * X + X * Gd.transpose());
  {
    const Eigen::VectorXcd ev = eigenvalues(Gd);
    c.min_real_eig_Gd = ev.size() == n ? ev.real().minCoeff() : -kInf;
  }
  {
    // M X + X M^T = 0 with X > 0 makes X^{-1/2} M X^{1/2} skew-symmetric.
    const Matrix M = A0 + B * K + Gd;
    const Eigen::VectorXcd ev = eigenvalues(M);
    c.max_abs_real_eig_M =
        ev.size() == n ? ev.real().cwiseAbs().maxCoeff() / std::max(1.0, M.norm()) : kInf;
  }
  {
    // X-form of settling_rate_error (S = P L P with P = X^{-1}, L = M X + X M^T, and
    // lambda(P L P, P) = lambda(L, X); likewise for the denominator), evaluated without forming
    // X^{-1}: the unit-time X of a long chain is too ill-conditioned to be inverted in double.
    const LMatrix Xl = X.cast<long double>();
    const LMatrix Ml = A0.cast<long double>() + B.cast<long double>() * K.cast<long double>() +
                       Gd.cast<long double>();
    const LMatrix Gl = Gd.cast<long double>();
    c.settling_rate_error = generalised_eigenvalue_ratio(
        Ml * Xl + Xl * Ml.transpose(), Gl * Xl + Xl * Gl.transpose(), Xl);
  }
  c.cond_X = math::condition_number(X);
  c.cond_G0_minus_I = math::condition_number(G0 - I);
  c.cond_eigenbasis_Gd = eigenbasis_condition(Gd);
  return c;
}

std::vector<std::string> Certificate::failures(double residual_tolerance) const {
  std::vector<std::string> out;
  // Written as !(x <= bound) so that a NaN fails every check.
  const auto residual = [&](double value, const char* name) {
    if (!(value <= residual_tolerance))
      out.push_back(std::string(name) + " = " + fmt(value) + " > " + fmt(residual_tolerance));
  };
  const auto positive = [&](double value, const char* name) {
    if (!(value > 0.0)) out.push_back(std::string(name) + " = " + fmt(value) + " <= 0");
  };
  residual(residual_sylvester, "residual_sylvester");
  residual(residual_G0B, "residual_G0B");
  residual(residual_homogeneity, "residual_homogeneity");
  residual(residual_GdB, "residual_GdB");
  residual(residual_lmi, "residual_lmi");
  residual(residual_K, "residual_K");
  residual(residual_symmetry_X, "residual_symmetry_X");
  residual(settling_rate_error, "settling_rate_error");
  if (settling_rate_error_integrated)
    residual(*settling_rate_error_integrated, "settling_rate_error_integrated");
  positive(lambda_min_X, "lambda_min_X");
  positive(lambda_min_GdX, "lambda_min_GdX");
  positive(min_real_eig_Gd, "min_real_eig_Gd");
  if (!std::isfinite(cond_G0_minus_I))
    out.push_back("cond_G0_minus_I = " + fmt(cond_G0_minus_I) + " (G0 - I singular)");
  // Spectrum of M. This is a consequence of the residual checks (given X > 0) re-derived from a
  // different computation, so its threshold is set by the accuracy of that computation, not by
  // residual_tolerance itself:
  //  * M X + X M^T = E moves the real parts of eig(M) by at most ||E||_2 / (2 lambda_min(X))
  //    (field of values of X^{-1/2} M X^{1/2}, whose symmetric part is X^{-1/2} E X^{-1/2} / 2);
  //  * the computed eigenvalues of M (QR algorithm, backward error ~ n eps ||M||) are off by at
  //    most cond(V) n eps ||M|| (Bauer-Fike), with V = X^{1/2} U, cond(V) = sqrt(cond(X)).
  // The second is below sqrt(tol) = 3e-5 (relative to ||M||, tol = 1e-9) for any cond(X) up to
  // ~1e20. The first is ~ residual_lmi * cond(X) relative to ||M||: with the residuals designs
  // attain (<= 1e-13) that is below sqrt(tol) for cond(X) up to ~1e8, and a residual at tol
  // itself passes for cond(X) up to 1/sqrt(tol). A gain that does not solve eq. LMI_Rn leaves
  // real parts of order 0.1-1 relative to ||M|| (see the certificate tests), far above.
  const double eig_bound = std::sqrt(residual_tolerance);
  if (!(max_abs_real_eig_M <= eig_bound))
    out.push_back("max_abs_real_eig_M = " + fmt(max_abs_real_eig_M) + " > " + fmt(eig_bound));
  return out;
}

std::string failure_summary(const Certificate& c) {
  std::ostringstream out;
  for (const auto& f : c.failures()) out << f << "; ";
  out << "achieved settling-rate error " << c.settling_rate_error << " (exported P_T, K_T)";
  if (c.settling_rate_error_integrated)
    out << ", " << *c.settling_rate_error_integrated << " (simulator coordinates)";
  out << " against " << Certificate::kResidualTolerance
      << "; conditioning: cond(P_T^-1) = " << c.cond_X
      << ", cond(eigenbasis of Gd) = " << c.cond_eigenbasis_Gd;
  return out.str();
}

bool Certificate::valid(double residual_tolerance) const {
  return failures(residual_tolerance).empty();
}

double settling_rate_error(const math::Matrix& A0, const math::Matrix& B, const math::Matrix& KT,
                           const math::Matrix& Gd, const math::Matrix& P, double T) {
  const Eigen::Index n = A0.rows();
  math::require_shape(A0, n, n, "A0");
  math::require_shape(B, n, -1, "B");
  math::require_shape(KT, B.cols(), n, "KT");
  math::require_shape(Gd, n, n, "Gd");
  math::require_shape(P, n, n, "P");
  // Multiplied through by T: S T = P M + M^T P with M = T (A0 + B K_T) + G_d; the ratio is the
  // same.
  const long double Tl = T;
  const LMatrix Pl = P.cast<long double>();
  const LMatrix Gl = Gd.cast<long double>();
  const LMatrix Ml =
      Tl * (A0.cast<long double>() + B.cast<long double>() * KT.cast<long double>()) + Gl;
  return generalised_eigenvalue_ratio(Pl * Ml + Ml.transpose() * Pl,
                                      Pl * Gl + Gl.transpose() * Pl, Pl);
}

}  // namespace ptsim::design
