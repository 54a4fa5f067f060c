#include "control/homogeneous_flow.hpp"

#include <cmath>

#include <unsupported/Eigen/MatrixFunctions>

namespace ptsim::control {

ModalExponential::ModalExponential(const Matrix& M, double max_condition) {
  const Eigen::Index n = M.rows();
  cz_.resize(n);
  cw_.resize(n);
  Eigen::EigenSolver<Matrix> es(M);
  if (es.info() == Eigen::Success) {
    V_ = es.eigenvectors();
    mu_ = es.eigenvalues();
    Eigen::JacobiSVD<Eigen::MatrixXcd> svd(V_);
    const auto& sv = svd.singularValues();
    const double cond = sv(sv.size() - 1) > 0 ? sv(0) / sv(sv.size() - 1) : INFINITY;
    eigenbasis_condition_ = cond;
    if (cond <= max_condition) {
      V_inv_ = V_.inverse();
      eigen_path_ = true;
    }
  }
}

Matrix ModalExponential::matrix(double s) const {
  const Eigen::VectorXcd e = (s * mu_).array().exp().matrix();
  return (V_ * e.asDiagonal() * V_inv_).real();
}

void ModalExponential::rotate(double s, const Eigen::Ref<const Vector>& z,
                              Eigen::Ref<Vector> out) const {
  // e^{s M} z = Re(V (e^{s mu} .* (V^{-1} z))): O(n^2), no matrix product. Work vectors and
  // coefficient-wise products: no temporaries (called every sample and every right-hand side).
  cw_ = z.cast<std::complex<double>>();
  cz_.noalias() = V_inv_.lazyProduct(cw_);
  cz_.array() *= (s * mu_).array().exp();
  cw_.noalias() = V_.lazyProduct(cz_);
  out = cw_.real();
}

void ModalExponential::apply_generator(const Eigen::Ref<const Vector>& z,
                                       Eigen::Ref<Vector> out) const {
  cw_ = z.cast<std::complex<double>>();
  cz_.noalias() = V_inv_.lazyProduct(cw_);
  cz_.array() *= mu_.array();
  cw_.noalias() = V_.lazyProduct(cz_);
  out = cw_.real();
}

HomogeneousFlow::HomogeneousFlow(const Matrix& A, const Matrix& B, const FeedbackGains& g)
    : T_(g.T), d_(g.Gd) {
  const Eigen::Index n = A.rows();
  math::require_shape(A, n, n, "HomogeneousFlow: A");
  math::require_shape(B, n, -1, "HomogeneousFlow: B");
  math::require_shape(g.K0, B.cols(), n, "HomogeneousFlow: K0");
  math::require_shape(g.KT, B.cols(), n, "HomogeneousFlow: KT");
  math::require_shape(g.Gd, n, n, "HomogeneousFlow: Gd");
  const Matrix A0 = A + B * g.K0;
  MT_ = g.T * (A0 + B * g.KT) + g.Gd;
  A_lin_ = A + B * (g.K0 + g.KT);
  z_.resize(n);
  w_.resize(n);
  modes_ = ModalExponential(MT_, kMaxEigenbasisCondition);
}

Matrix HomogeneousFlow::exp_MT(double s) const {
  if (!modes_.has_eigenbasis()) return (s * MT_).exp();
  return modes_.matrix(s);
}

void HomogeneousFlow::advance(const Eigen::Ref<const Vector>& x, double rho, double delta,
                              Eigen::Ref<Vector> out) const {
  const double r = 1.0 - delta / (rho * T_);
  if (!(r > 0)) {  // the remaining time rho T has elapsed: the state is at the origin
    out.setZero();
    return;
  }
  const double s = -std::log(r);
  d_.apply(-std::log(rho), x, z_);
  if (modes_.has_eigenbasis()) {
    rotate(s, z_, w_);
  } else {
    w_.noalias() = (s * MT_).exp() * z_;
  }
  d_.apply(std::log(rho) + std::log(r), w_, out);
}

void HomogeneousFlow::advance_linear(const Eigen::Ref<const Vector>& x, double delta,
                                     Eigen::Ref<Vector> out) const {
  if (!(delta == linear_delta_)) {
    linear_exp_ = (delta * A_lin_).exp();
    linear_delta_ = delta;
  }
  out.noalias() = linear_exp_.lazyProduct(x);
}

}  // namespace ptsim::control
