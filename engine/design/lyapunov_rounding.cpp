#include "design/lyapunov_rounding.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace ptsim::design {

namespace {

using VectorL = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
using MatrixL = ExtendedMatrix;

// Lenstra-Lenstra-Lovasz reduction (parameter 0.99) of the lattice spanned by the columns of
// `basis`, in floating point with the incremental Gram-Schmidt updates (Cohen, A Course in
// Computational Algebraic Number Theory, alg. 2.6.3). On return basis = basis_in * U with U
// unimodular (returned). Floating-point LLL can lose track of the Gram-Schmidt data on hard
// lattices; the caller only uses the result through an integer vector whose residual it
// recomputes directly, so a poor reduction costs accuracy of the search, never correctness.
MatrixL lll_reduce(MatrixL& basis) {
  const Eigen::Index d = basis.cols();
  MatrixL U = MatrixL::Identity(d, d);
  MatrixL mu = MatrixL::Zero(d, d);
  VectorL Bn(d);
  MatrixL star = basis;
  for (Eigen::Index i = 0; i < d; ++i) {
    for (Eigen::Index j = 0; j < i; ++j) {
      mu(i, j) = basis.col(i).dot(star.col(j)) / Bn(j);
      star.col(i) -= mu(i, j) * star.col(j);
    }
    Bn(i) = star.col(i).squaredNorm();
  }
  const auto reduce = [&](Eigen::Index k, Eigen::Index l) {
    const long double q = std::round(mu(k, l));
    if (q == 0.0L) return;
    basis.col(k) -= q * basis.col(l);
    U.col(k) -= q * U.col(l);
    mu(k, l) -= q;
    for (Eigen::Index j = 0; j < l; ++j) mu(k, j) -= q * mu(l, j);
  };
  constexpr long double kDelta = 0.99L;
  // Each swap decreases a positive potential by a factor <= 0.99; the cap only guards against a
  // floating-point cycle.
  const long long max_iterations = 200000;
  Eigen::Index k = 1;
  for (long long it = 0; k < d && it < max_iterations; ++it) {
    reduce(k, k - 1);
    if (Bn(k) < (kDelta - mu(k, k - 1) * mu(k, k - 1)) * Bn(k - 1)) {
      const long double m = mu(k, k - 1);
      const long double Bk = Bn(k) + m * m * Bn(k - 1);
      if (!(Bk > 0.0L)) break;
      basis.col(k).swap(basis.col(k - 1));
      U.col(k).swap(U.col(k - 1));
      for (Eigen::Index j = 0; j + 1 < k; ++j) std::swap(mu(k, j), mu(k - 1, j));
      mu(k, k - 1) = m * Bn(k - 1) / Bk;
      Bn(k) = Bn(k - 1) * Bn(k) / Bk;
      Bn(k - 1) = Bk;
      for (Eigen::Index i = k + 1; i < d; ++i) {
        const long double t = mu(i, k);
        mu(i, k) = mu(i, k - 1) - m * t;
        mu(i, k - 1) = t + mu(k, k - 1) * mu(i, k);
      }
      k = std::max<Eigen::Index>(1, k - 1);
    } else {
      for (Eigen::Index l = k - 2; l >= 0; --l) reduce(k, l);
      ++k;
    }
  }
  return U;
}

// Babai's nearest-plane approximation of the lattice vector (columns of `basis`, reduced)
// closest to `target`: its integer coefficients.
VectorL nearest_plane(const MatrixL& basis, const VectorL& target) {
  const Eigen::HouseholderQR<MatrixL> qr(basis);
  const Eigen::Index d = basis.cols();
  const MatrixL R = qr.matrixQR().topRows(d).triangularView<Eigen::Upper>();
  const VectorL y = (qr.householderQ().transpose() * target).head(d);
  VectorL z = VectorL::Zero(d);
  for (Eigen::Index j = d - 1; j >= 0; --j) {
    long double s = y(j);
    for (Eigen::Index l = j + 1; l < d; ++l) s -= R(j, l) * z(l);
    z(j) = R(j, j) != 0.0L ? std::round(s / R(j, j)) : 0.0L;
  }
  return z;
}

}  // namespace

math::Matrix round_for_settling_rate(const ExtendedMatrix& P, const ExtendedMatrix& M,
                                     int max_ulps) {
  const Eigen::Index n = P.rows();
  const math::Matrix nearest = MatrixL(0.5L * (P + P.transpose())).cast<double>();
  const Eigen::LLT<MatrixL> llt(P);
  if (n < 2 || llt.info() != Eigen::Success) return nearest;
  // Whitening with the refined P (the rounded one differs by ~eps relative: a negligible change
  // of the measure, not of the residual).
  const auto whitened = [&](const MatrixL& Pm) {
    const MatrixL S = Pm * M + M.transpose() * Pm;
    const MatrixL half = llt.matrixL().solve(S);
    const MatrixL full = llt.matrixL().solve(half.transpose());
    return VectorL(Eigen::Map<const VectorL>(full.data(), n * n));
  };
  // The off-diagonal pairs (i, j), their ulps at nearest rounding, and the whitened residual of a
  // one-ulp change of each: columns of the lattice basis (S is linear in P).
  std::vector<std::pair<Eigen::Index, Eigen::Index>> pairs;
  std::vector<double> ulps;
  for (Eigen::Index j = 1; j < n; ++j)
    for (Eigen::Index i = 0; i < j; ++i) {
      const double v = std::abs(nearest(i, j));
      const double ulp = v > 0.0 ? std::nextafter(v, std::numeric_limits<double>::infinity()) - v
                                 : std::numeric_limits<double>::denorm_min();
      pairs.emplace_back(i, j);
      ulps.push_back(ulp);
    }
  const Eigen::Index d = static_cast<Eigen::Index>(pairs.size());
  MatrixL basis(n * n, d);
  for (Eigen::Index p = 0; p < d; ++p) {
    MatrixL E = MatrixL::Zero(n, n);
    const auto [i, j] = pairs[static_cast<std::size_t>(p)];
    E(i, j) = E(j, i) = static_cast<long double>(ulps[static_cast<std::size_t>(p)]);
    basis.col(p) = whitened(E);
  }
  const VectorL r0 = whitened(nearest.cast<long double>());

  // Candidate from the integer coefficients delta (in ulps): the doubles nearest + delta ulp,
  // rejected if any entry would move by more than max_ulps (a faithful rounding stays close).
  const auto candidate = [&](const VectorL& delta, math::Matrix& out) {
    out = nearest;
    for (Eigen::Index p = 0; p < d; ++p) {
      if (std::abs(delta(p)) > max_ulps) return false;
      const auto [i, j] = pairs[static_cast<std::size_t>(p)];
      const double w = nearest(i, j) + static_cast<double>(delta(p)) * ulps[static_cast<std::size_t>(p)];
      out(i, j) = out(j, i) = w;
    }
    return true;
  };
  math::Matrix best = nearest;
  long double best_norm = r0.norm();
  // 1. Integer least squares min ||r0 + basis delta|| by LLL reduction and Babai's nearest plane.
  {
    MatrixL reduced = basis;
    const MatrixL U = lll_reduce(reduced);
    const VectorL z = nearest_plane(reduced, VectorL(-r0));
    const VectorL delta = (U * z).array().round().matrix();
    math::Matrix trial;
    if (candidate(delta, trial)) {
      const long double norm = whitened(trial.cast<long double>()).norm();
      if (norm < best_norm) {
        best_norm = norm;
        best = trial;
      }
    }
  }
  // 2. Coordinate descent from there on the actual doubles: along each pair the real minimiser of
  // ||r + t J||^2 is t = -<J, r> / <J, J>; the doubles next to it are tried. Every accepted move
  // strictly decreases ||r||, so the loop ends (200 sweeps: a cap, not reached on the chains).
  VectorL r = whitened(best.cast<long double>());
  for (int sweep = 0; sweep < 200; ++sweep) {
    bool moved = false;
    for (Eigen::Index p = 0; p < d; ++p) {
      const auto [i, j] = pairs[static_cast<std::size_t>(p)];
      const long double ulp = ulps[static_cast<std::size_t>(p)];
      const VectorL J = basis.col(p) / ulp;  // per unit change of the entry
      const long double JJ = J.squaredNorm();
      if (!(JJ > 0.0L)) continue;
      const double v = best(i, j);
      const long double steps = std::round(-J.dot(r) / JJ / ulp);
      if (steps == 0.0L) continue;
      long double best_gain = 0.0L;
      double chosen = v;
      for (const long double k : {steps, steps - 1.0L, steps + 1.0L}) {
        if (k == 0.0L) continue;
        const double w = v + static_cast<double>(k * ulp);  // rounded to a double
        if (std::abs(w - nearest(i, j)) > max_ulps * static_cast<double>(ulp)) continue;
        const long double dt = static_cast<long double>(w) - static_cast<long double>(v);
        const long double gain = -(2.0L * dt * J.dot(r) + dt * dt * JJ);  // ||r||^2 - ||r + dt J||^2
        if (gain > best_gain) {
          best_gain = gain;
          chosen = w;
        }
      }
      if (chosen == v) continue;
      r += (static_cast<long double>(chosen) - static_cast<long double>(v)) * J;
      best(i, j) = best(j, i) = chosen;
      moved = true;
    }
    if (!moved) break;
  }
  // The search follows the linear model r + dt J; its result is kept only if the residual
  // evaluated afresh is below nearest rounding's (the long-double evaluation has its own rounding,
  // ~1e-19 |P| |M| amplified by up to cond(P), which the model's many small steps do not see).
  if (!(whitened(best.cast<long double>()).norm() < r0.norm())) return nearest;
  return best;
}

}  // namespace ptsim::design
