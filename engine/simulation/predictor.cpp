#include "simulation/predictor.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include <Eigen/Eigenvalues>

#include <unsupported/Eigen/MatrixFunctions>

#include "math/constants.hpp"

namespace ptsim::simulation {

Predictor::Predictor(const Matrix& A, const Matrix& B, double tau) : A_(A), B_(B), tau_(tau) {
  math::require_shape(A, A.rows(), A.rows(), "predictor: A");
  math::require_shape(B, A.rows(), -1, "predictor: B");
  math::require_finite(A, "predictor: A");
  math::require_finite(B, "predictor: B");
  if (!(std::isfinite(tau) && tau >= 0))
    throw math::InputError("predictor: tau: expected a finite number >= 0, got " + std::to_string(tau));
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
  Vector acc = Vector::Zero(n), f(n);
  Matrix Phi = Matrix::Identity(n, n), E(n, n);  // e^{A (hi - b')}, b' the upper end of the overlap
  for (std::size_t k = h.size(); k-- > 0;) {
    const double a = std::max(h.piece_begin(k), lo), b = std::min(h.piece_end(k), hi);
    if (h.piece_begin(k) >= hi) continue;  // newer than the window
    if (b <= a) {
      if (h.piece_end(k) <= lo) break;     // older than the window: done
      continue;
    }
    fit(h, a, b, h.piece_constant(k) ? 0 : h.degree(), G_);
    response(b - a, G_, E, f);
    acc.noalias() += Phi * f;
    Phi = Phi * E;
    if (a <= lo) break;
  }
  return acc;
}

const Predictor::Fit& Predictor::fit_of(int d) const {
  if (fits_.size() <= static_cast<std::size_t>(d)) fits_.resize(static_cast<std::size_t>(d) + 1);
  Fit& f = fits_[static_cast<std::size_t>(d)];
  if (f.nodes.size() == 0) {
    f.nodes.resize(d + 1);
    Matrix V(d + 1, d + 1);
    for (int i = 0; i <= d; ++i) {
      f.nodes[i] = std::cos(math::kPi * (i + 0.5) / (d + 1));
      for (int j = 0; j <= d; ++j) V(i, j) = std::pow(f.nodes[i], j);
    }
    f.vandermonde_inv = V.fullPivLu().inverse();
  }
  return f;
}

void Predictor::polynomial(const Matrix& G, double sigma, Eigen::Ref<Vector> out) {
  out = G.col(G.cols() - 1);
  for (Eigen::Index j = G.cols() - 1; j-- > 0;) out = G.col(j) + sigma * out;
}

double Predictor::fit(const ControlHistory& h, double lo, double hi, int d, Matrix& G,
                      Vector* componentwise) const {
  const Eigen::Index n = A_.rows();
  const Fit& fd = fit_of(d);
  const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo);
  u_.resize(B_.cols());
  values_.resize(n, d + 1);
  for (int i = 0; i <= d; ++i) {
    h.value(mid + half * fd.nodes[i], ControlHistory::Side::right, u_);
    values_.col(i).noalias() = B_ * u_;
  }
  // From the differences to node 0's value: the rows j >= 1 of V^{-1} sum to 0, so their rounding
  // is relative to u's variation over [lo, hi], not to u (LinearSegmentPropagator::polynomial_forcing).
  const Matrix differences = values_.colwise() - values_.col(0);
  G.noalias() = differences * fd.vandermonde_inv.transpose();
  G.col(0) += values_.col(0);
  if (componentwise) componentwise->setZero(n);
  if (d == 0) return 0.0;
  double worst = 0;
  bu_.resize(n);
  p_.resize(n);
  auto check = [&](double sigma, double s, ControlHistory::Side side) {
    h.value(s, side, u_);
    bu_.noalias() = B_ * u_;
    polynomial(G, sigma, p_);
    worst = std::max(worst, (bu_ - p_).cwiseAbs().maxCoeff());
    if (componentwise) *componentwise = componentwise->cwiseMax((bu_ - p_).cwiseAbs());
  };
  check(-1.0, lo, ControlHistory::Side::right);
  check(1.0, hi, ControlHistory::Side::left);
  for (int i = 0; i < d; ++i) {
    const double sigma = 0.5 * (fd.nodes[i] + fd.nodes[i + 1]);
    check(sigma, mid + half * sigma, ControlHistory::Side::right);
  }
  return worst;
}

void Predictor::response(double len, const Matrix& G, Matrix& E, Vector& f) const {
  const Eigen::Index n = A_.rows(), d = G.cols() - 1, N = n + d + 1;
  augmented_.setZero(N, N);
  augmented_.topLeftCorner(n, n) = A_ * len;
  // f is linear in G: the exponential is taken of G / gamma (gamma = max |g|), so that the
  // forcing's size does not enter the scaling and squaring (Eigen scales by the whole matrix's
  // norm: the cart-pole's u ~ 1e52 at T = 100, tau = 25 meant ~170 squarings of A len / 2^170,
  // and x came out 0).
  const double g = G.cwiseAbs().maxCoeff(), gamma = g > 0 && std::isfinite(g) ? g : 1.0;
  augmented_.topRightCorner(n, d + 1) = (len / gamma) * G;
  // (sigma^j)' = j sigma^{j-1}, over sigma in [-1, 1] (length 2) for one unit of the matrix.
  for (Eigen::Index j = 1; j <= d; ++j) augmented_(n + j, n + j - 1) = 2.0 * j;
  const Matrix X = augmented_.exp();
  E = X.topLeftCorner(n, n);
  f = X.col(n).head(n);
  for (Eigen::Index j = 1; j <= d; ++j) f += (j % 2 ? -1.0 : 1.0) * X.col(n + j).head(n);  // w(-1)
  f *= gamma;
}

Vector Predictor::apply(const Eigen::Ref<const Vector>& x, const ControlHistory& h, double t) const {
  math::require_shape(x, A_.rows(), 1, "predictor: x");
  return eAtau_ * x + integral(h, t - tau_, t);
}

}  // namespace ptsim::simulation
