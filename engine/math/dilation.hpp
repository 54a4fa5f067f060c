#pragma once
// Linear dilation d(s) = exp(s G_d) in R^n (paper, eq. Gd).
//
// A continuous linear group is a dilation iff its generator G_d is anti-Hurwitz (all eigenvalues
// have positive real part). It is strictly monotone with respect to ||x|| = sqrt(x^T P x) iff
// P G_d + G_d^T P > 0 (eq. mon_d_P, Corollary cor:monotonicity).
//
// Evaluation: when G_d is diagonalisable with a real spectrum, G_d = V diag(lambda) V^{-1} and
// d(s) = V diag(e^{s lambda_i}) V^{-1}, which costs O(n^2) per application and no matrix
// exponential (the fast path; every generator produced by ptsim::design is of this kind).
// Otherwise d(s) is computed by Eigen's scaling-and-squaring matrix exponential (general path).
// The fast path is used only when the eigenvector matrix is well conditioned
// (cond(V) <= kMaxEigenbasisCondition), so that V^{-1} loses at most ~8 digits.

#include "math/linalg.hpp"

namespace ptsim::math {

class Dilation {
 public:
  // Largest cond(V) accepted for the eigenbasis fast path.
  static constexpr double kMaxEigenbasisCondition = 1e8;
  // Imaginary parts below this (relative to |lambda|) count as a real spectrum.
  static constexpr double kRealSpectrumTolerance = 1e-12;

  // Throws InputError if G_d is not square, not finite, or not anti-Hurwitz.
  explicit Dilation(const Matrix& generator);

  Eigen::Index dimension() const { return generator_.rows(); }
  const Matrix& generator() const { return generator_; }
  // True when the eigenbasis fast path is in use.
  bool diagonalizable() const { return diagonal_; }
  // Eigenvalues (real parts when diagonalizable) and eigenvector matrix V with V^{-1}.
  // On the general path eigenvalues() holds the real parts and V, V^{-1} are empty (0 x 0).
  const Vector& eigenvalues() const { return eigenvalues_; }
  const Matrix& eigenvectors() const { return V_; }
  const Matrix& eigenvectors_inverse() const { return V_inv_; }
  // min Re(eig(G_d)) and max Re(eig(G_d)); the former is > 0 for a dilation.
  double min_real_eigenvalue() const { return min_re_; }
  double max_real_eigenvalue() const { return max_re_; }

  // d(s) as a matrix. `out` must be n x n (no allocation when it is).
  void matrix(double s, Eigen::Ref<Matrix> out) const;
  Matrix matrix(double s) const;
  // out = d(s) x (fast path: V (e^{s lambda} .* (V^{-1} x)), no allocation).
  void apply(double s, const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> out) const;

  // Monotonicity margin lambda_min(P^{-1/2}(P G_d + G_d^T P)P^{-1/2}) / 2 =: alpha and the
  // matching upper rate beta: e^{alpha s}||x|| <= ||d(s)x|| <= e^{beta s}||x|| for s >= 0.
  // The dilation is strictly monotone w.r.t. P iff alpha > 0 (eq. mon_d_P).
  // Throws InputError unless P is n x n, finite, symmetric and positive definite.
  struct MonotonicityRates {
    double alpha;
    double beta;
  };
  MonotonicityRates monotonicity_rates(const Matrix& P) const;
  bool is_monotone(const Matrix& P) const { return monotonicity_rates(P).alpha > 0.0; }

 private:
  Matrix generator_;
  bool diagonal_ = false;
  Vector eigenvalues_;
  Matrix V_, V_inv_;
  double min_re_ = 0.0, max_re_ = 0.0;
};

}  // namespace ptsim::math
