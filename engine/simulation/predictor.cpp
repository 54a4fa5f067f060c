#include "simulation/predictor.hpp"

#include <cmath>
#include <sstream>
#include <string>

#include <Eigen/Eigenvalues>

#include <unsupported/Eigen/MatrixFunctions>

#include "math/zero_order_hold.hpp"

namespace ptsim::simulation {
namespace {


// Gauss-Legendre nodes and weights on [-1, 1]: Newton's method on P_G from the Chebyshev guess
// (converges to rounding in a few iterations for G <= 32).
void gauss_legendre(int G, Vector& x, Vector& w) {
  x.resize(G);
  w.resize(G);
  for (int i = 0; i < G; ++i) {
    double z = std::cos(math::kPi * (i + 0.75) / (G + 0.5)), dp = 1.0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0, p1 = z;  // P_0, P_1; recurrence up to P_G
      for (int k = 2; k <= G; ++k) {
        const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = G * (z * p1 - p0) / (z * z - 1.0);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) <= 1e-16) break;
    }
    x[i] = z;
    w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
  }
}

}  // namespace

Predictor::Predictor(const Matrix& A, const Matrix& B, double tau, int gauss_points)
    : A_(A), B_(B), tau_(tau) {
  math::require_shape(A, A.rows(), A.rows(), "predictor: A");
  math::require_shape(B, A.rows(), -1, "predictor: B");
  math::require_finite(A, "predictor: A");
  math::require_finite(B, "predictor: B");
  if (!(std::isfinite(tau) && tau >= 0))
    throw math::InputError("predictor: tau: expected a finite number >= 0, got " + std::to_string(tau));
  if (gauss_points < 1 || gauss_points > 32)
    throw math::InputError("predictor: gauss_points: expected 1..32, got " + std::to_string(gauss_points));
  eAtau_ = (A_ * tau_).exp();
  if (!eAtau_.allFinite()) {
    // The free response e^{A tau} of eq. predictor grows as e^{alpha tau}, alpha = max Re eig(A):
    // beyond e^{709} (the largest double, 1.8e308) the predictor cannot be formed, and the
    // feedback loop's disturbance map e^{A tau} q2 (eq. system_y_pert) is not a number either.
    const double alpha = Eigen::EigenSolver<Matrix>(A_, false).eigenvalues().real().maxCoeff();
    std::ostringstream msg;
    msg.precision(4);
    msg << "delay.tau: the predictor's e^{A tau} (eq. predictor) overflows double precision for "
           "tau = " << tau_ << ": plant.A has an eigenvalue with real part " << alpha
        << ", which grows by e^{" << alpha * tau_ << "} over the delay (the largest double is "
           "e^{709.8}); expected tau * max Re eig(A) < 709.8, i.e. tau < " << 709.78 / alpha;
    throw math::InputError(msg.str());
  }
  gauss_legendre(gauss_points, gl_nodes_, gl_weights_);
}

Vector Predictor::integral(const ControlHistory& h, double lo, double hi) const {
  const Eigen::Index n = A_.rows(), m = B_.cols();
  if (h.input_dimension() != m)
    throw math::InputError("predictor: the history has " + std::to_string(h.input_dimension()) +
                           " inputs, B has " + std::to_string(m));
  if (h.empty() || !(lo <= hi) || h.begin() > lo || h.end() < hi)
    throw math::InputError("predictor: the history [" + std::to_string(h.begin()) + ", " +
                           std::to_string(h.end()) + "] does not cover the window [" +
                           std::to_string(lo) + ", " + std::to_string(hi) + "]");
  Vector acc = Vector::Zero(n), u(m), sum(n);
  Matrix Phi = Matrix::Identity(n, n);  // e^{A (hi - b')}, b' the upper end of the current overlap
  for (std::size_t k = h.size(); k-- > 0;) {
    const double a = std::max(h.piece_begin(k), lo), b = std::min(h.piece_end(k), hi);
    if (h.piece_begin(k) >= hi) continue;  // newer than the window
    if (b <= a) {
      if (h.piece_end(k) <= lo) break;     // older than the window: done
      continue;
    }
    const double len = b - a;
    if (h.piece_constant(k)) {
      h.piece_value(k, a, u);
      const auto zoh = math::zero_order_hold(A_, B_, len);
      acc.noalias() += Phi * (zoh.Bd * u);
      Phi = Phi * zoh.Ad;
    } else {
      sum.setZero();
      for (Eigen::Index i = 0; i < gl_nodes_.size(); ++i) {
        const double s = 0.5 * (a + b) + 0.5 * len * gl_nodes_[i];
        h.piece_value(k, s, u);
        const Matrix E = (A_ * (b - s)).exp();
        sum.noalias() += (0.5 * len * gl_weights_[i]) * (E * (B_ * u));
      }
      acc.noalias() += Phi * sum;
      Phi = Phi * Matrix((A_ * len).exp());
    }
    if (a <= lo) break;
  }
  return acc;
}

Vector Predictor::apply(const Eigen::Ref<const Vector>& x, const ControlHistory& h, double t) const {
  math::require_shape(x, A_.rows(), 1, "predictor: x");
  return eAtau_ * x + integral(h, t - tau_, t);
}

}  // namespace ptsim::simulation
