#pragma once
// The flow of the nominal continuous closed loop x' = A x + B u under the homogeneous feedback
// (eq. PT_hom_control; eqs. PT_hom_control_robust and FxT_hom_control where ||x/c||_d <= 1), in
// closed form. Model-based discretizations (sampled_feedback.hpp) use it to place the sampled
// state on the continuous trajectory; the simulator's tests use it as ground truth.
//
// Derivation (proof of Theorem thm:PT_hom_control). From a state x0 with ||x0/c||_d = 1 the
// closed loop satisfies ||x(t)/c||_d = 1 - t/T and, with r = 1 - t/T and s = -ln r,
//     x(t) = d(ln(r T)) e^{s M} d(-ln T) x0,   M = A0 + B K + G_d   (unit-time gains).
// Since A0 is d-homogeneous of degree -1 (d(a) A0 d(-a) = e^a A0, eq. hom_A0) and d(a) B = e^a B,
// d(ln T) M d(-ln T) = M_T := T (A0 + B K_T) + G_d, so x(t) = d(ln r) e^{s M_T} x0 with the gains
// the feedback uses (K_T = K d(-ln T)). The vector field is d-homogeneous of degree -1,
// f(d(a) x) = e^{-a} d(a) f(x), so the solution from any x with rho = ||x/c||_d > 0 is the
// rescaled one, z(t) = d(ln rho) Z(d(-ln rho) x, t / rho):
//     F(x, delta) = d(ln rho + ln r) e^{s M_T} d(-ln rho) x,   r = 1 - delta / (rho T),
// and F = 0 once delta >= rho T (the remaining time of x is rho T). The reference c = ||x0||
// (pt, ct) or max{||x0||, 1} (fxt) enters only through rho.
//
// In the region rho >= 1, u_ct and u_fxt are the linear u_lin = (K0 + K_T) x, whose flow is
// e^{(A + B (K0 + K_T)) delta} x (advance_linear).
//
// e^{s M_T} is evaluated from one complex eigendecomposition of M_T (computed once) when its
// eigenvectors are well conditioned, else by Eigen's scaling-and-squaring exponential.

#include <complex>
#include <limits>

#include "control/controller.hpp"
#include "math/dilation.hpp"

namespace ptsim::control {

// e^{s M} z for a real matrix M from one complex eigendecomposition M = V diag(mu) V^{-1}
// (computed once), where its eigenvectors are well conditioned (cond(V) <= max_condition).
class ModalExponential {
 public:
  ModalExponential() = default;
  ModalExponential(const Matrix& M, double max_condition);
  // Whether the eigendecomposition is used (cond(V) <= max_condition).
  bool has_eigenbasis() const { return eigen_path_; }
  // cond(V) (2-norm; +infinity when the eigensolver failed).
  double eigenbasis_condition() const { return eigenbasis_condition_; }
  // out = e^{s M} z, and out = M~ z with M~ = V diag(mu) V^{-1} the generator of the exponential
  // actually evaluated (M to ~eps cond(V)): d/ds (e^{s M} z) = M~ e^{s M} z to rounding.
  // Eigenbasis only (has_eigenbasis()); no allocation; out must not alias z.
  void rotate(double s, const Eigen::Ref<const Vector>& z, Eigen::Ref<Vector> out) const;
  void apply_generator(const Eigen::Ref<const Vector>& z, Eigen::Ref<Vector> out) const;
  // e^{s M} as a matrix (eigenbasis only).
  Matrix matrix(double s) const;
  const Eigen::VectorXcd& eigenvalues() const { return mu_; }
  const Eigen::MatrixXcd& eigenvectors() const { return V_; }
  const Eigen::MatrixXcd& inverse_eigenvectors() const { return V_inv_; }

 private:
  bool eigen_path_ = false;
  double eigenbasis_condition_ = INFINITY;
  Eigen::MatrixXcd V_, V_inv_;
  Eigen::VectorXcd mu_;
  mutable Eigen::VectorXcd cz_, cw_;
};

class HomogeneousFlow {
 public:
  // Largest cond(V) of M_T's eigenvectors for the eigendecomposition path.
  static constexpr double kMaxEigenbasisCondition = 1e6;

  // Gains as the feedback uses them (any coordinates, consistent with A and B).
  // Throws math::InputError for inconsistent sizes.
  HomogeneousFlow(const Matrix& A, const Matrix& B, const FeedbackGains& gains);

  // out = F(x, delta) for rho = ||x/c||_d > 0 and delta >= 0 (see above). No allocation on the
  // eigendecomposition path; out must not alias x.
  void advance(const Eigen::Ref<const Vector>& x, double rho, double delta,
               Eigen::Ref<Vector> out) const;
  // out = e^{(A + B (K0 + K_T)) delta} x: the flow of u_lin. The exponential is kept for the last
  // delta (a sampled loop always asks for the same one): no allocation after the first call with
  // a given delta.
  void advance_linear(const Eigen::Ref<const Vector>& x, double delta, Eigen::Ref<Vector> out) const;
  // e^{s M_T}.
  Matrix exp_MT(double s) const;
  // Whether e^{s M_T} is evaluated from the eigendecomposition (cond(V) <= kMaxEigenbasisCondition).
  bool has_eigenbasis() const { return modes_.has_eigenbasis(); }
  // cond(V) of M_T's eigenvectors (2-norm; +infinity when the eigensolver failed).
  double eigenbasis_condition() const { return modes_.eigenbasis_condition(); }
  // out = e^{s M_T} z, and out = M~ z with M~ = V diag(mu) V^{-1} the generator of the exponential
  // actually evaluated (M_T to ~eps cond(V)): d/ds (e^{s M_T} z) = M~ e^{s M_T} z to rounding, so a
  // frame rotating with e^{s M_T} and subtracting M~ is consistent whatever cond(V) is. Eigenbasis
  // path only (has_eigenbasis()); no allocation; out must not alias z.
  void rotate(double s, const Eigen::Ref<const Vector>& z, Eigen::Ref<Vector> out) const {
    modes_.rotate(s, z, out);
  }
  void apply_generator(const Eigen::Ref<const Vector>& z, Eigen::Ref<Vector> out) const {
    modes_.apply_generator(z, out);
  }
  double T() const { return T_; }
  const Matrix& MT() const { return MT_; }
  // M_T = V diag(mu) V^{-1} on the eigenbasis path (has_eigenbasis()): e^{s M_T} z is the sum
  // over the modes k of V_k e^{s mu_k} (V^{-1} z)_k. On the nominal loop M_T preserves the unit
  // sphere theta^T P_T theta = 1 (||x/c||_d falls as 1 - t/T, Theorem thm:PT_hom_control), so
  // mu is imaginary up to rounding and each mode turns at |Im mu_k| rad per unit of s.
  const Eigen::VectorXcd& eigenvalues() const { return modes_.eigenvalues(); }
  const Eigen::MatrixXcd& eigenvectors() const { return modes_.eigenvectors(); }
  const Eigen::MatrixXcd& inverse_eigenvectors() const { return modes_.inverse_eigenvectors(); }
  const ModalExponential& modes() const { return modes_; }

 private:
  double T_ = 1;
  math::Dilation d_;
  Matrix MT_, A_lin_;
  ModalExponential modes_;
  mutable Vector z_, w_;            // workspace of advance() (not thread-safe: one per loop)
  mutable double linear_delta_ = std::numeric_limits<double>::quiet_NaN();
  mutable Matrix linear_exp_;        // e^{(A + B (K0 + K_T)) linear_delta_}
};

}  // namespace ptsim::control
