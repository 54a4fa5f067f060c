#include "simulation/linear_segment_propagator.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "math/constants.hpp"
#include "math/zero_order_hold.hpp"

namespace ptsim::simulation {
namespace {

// A cached pair serves a dt within this relative distance: the stretches between known times are
// differences of absolute times (k h - t), equal in exact arithmetic from hold to hold but not in
// their last bits; a relative difference of 8 ulp is a shift of the known time below its own
// rounding.
constexpr double kSameStep = 8 * std::numeric_limits<double>::epsilon();

// Parlett-Reinsch balancing (Numerical Recipes' balanc, without permutations): a diagonal D of
// powers of 2 with the rows and columns of D^{-1} A D of similar norms, so D and D^{-1} scale
// without rounding.
Vector balancing(const Matrix& A) {
  constexpr double kRadix = 2.0;
  const Eigen::Index n = A.rows();
  Matrix a = A;
  Vector d = Vector::Ones(n);
  for (bool done = false; !done;) {
    done = true;
    for (Eigen::Index i = 0; i < n; ++i) {
      double c = 0, r = 0;
      for (Eigen::Index j = 0; j < n; ++j)
        if (j != i) {
          c += std::abs(a(j, i));
          r += std::abs(a(i, j));
        }
      if (c == 0 || r == 0) continue;
      const double s = c + r;
      double f = 1;
      for (double g = r / kRadix; c < g; c *= kRadix * kRadix) f *= kRadix;
      for (double g = r * kRadix; c > g; c /= kRadix * kRadix) f /= kRadix;
      if ((c + r) / f < 0.95 * s) {
        done = false;
        d[i] *= f;
        a.row(i) /= f;
        a.col(i) *= f;
      }
    }
  }
  return d;
}

}  // namespace

LinearSegmentPropagator::LinearSegmentPropagator(Matrix A_cl, std::vector<Sinusoid> sinusoids)
    : A_cl_(std::move(A_cl)), sinusoids_(std::move(sinusoids)) {
  math::require_shape(A_cl_, A_cl_.rows(), A_cl_.rows(), "LinearSegmentPropagator: A_cl");
  math::require_finite(A_cl_, "LinearSegmentPropagator: A_cl");
  const Eigen::Index n = A_cl_.rows();
  for (const Sinusoid& s : sinusoids_) {
    math::require_shape(s.g, n, 1, "LinearSegmentPropagator: sinusoid g");
    math::require_finite(s.g, "LinearSegmentPropagator: sinusoid g");
    if (!std::isfinite(s.omega) || !std::isfinite(s.phi))
      throw math::InputError("LinearSegmentPropagator: expected a finite sinusoid omega and phi");
  }
  D_ = balancing(A_cl_);
  A_balanced_ = D_.cwiseInverse().asDiagonal() * A_cl_ * D_.asDiagonal();
  lu_.compute(A_balanced_);
  // Invertible when the LU's pivots are not negligible against the matrix's size (a rest point
  // from a nearly singular matrix would not be trusted as a shortcut anyway).
  const double scale = A_balanced_.cwiseAbs().maxCoeff();
  double smallest_pivot = kInf;
  for (Eigen::Index i = 0; i < n; ++i)
    smallest_pivot = std::min(smallest_pivot, std::abs(lu_.matrixLU()(i, i)));
  invertible_ = n > 0 && smallest_pivot > 1e-12 * scale;
  // The periodic response of each sinusoid: x_p = Im((i omega - A_cl)^{-1} g e^{i(omega t + phi)})
  // = Re(R) S + Im(R) C, R = (i omega - A_cl)^{-1} = D (i omega - A_b)^{-1} D^{-1}; the same
  // pivot test for i omega - A_b (a resonance has no periodic rest point).
  h_forcing_ = kInf;
  for (const Sinusoid& s : sinusoids_) {
    const Eigen::MatrixXcd M =
        std::complex<double>(0.0, s.omega) * Eigen::MatrixXcd::Identity(n, n) -
        A_balanced_.cast<std::complex<double>>();
    const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(M);
    double pivot = kInf;
    for (Eigen::Index i = 0; i < n; ++i) pivot = std::min(pivot, std::abs(lu.matrixLU()(i, i)));
    invertible_ = invertible_ && pivot > 1e-12 * std::max(scale, std::abs(s.omega));
    const Eigen::MatrixXcd R = lu.inverse();
    Matrix response(n, 2 * n);
    response.leftCols(n) = D_.asDiagonal() * R.real() * D_.cwiseInverse().asDiagonal();
    response.rightCols(n) = D_.asDiagonal() * R.imag() * D_.cwiseInverse().asDiagonal();
    periodic_response_.push_back(std::move(response));
    if (s.omega != 0)
      h_forcing_ = std::min(h_forcing_, 2 * math::kPi / (kSubstepsPerTurn * std::abs(s.omega)));
  }
  // The cap 1 / decay_ is the slowest decay time (a mode's envelope e^{Re lambda t} changes by at
  // most e per sub-step, so the statistics at sub-step ends follow the transient), its rotation
  // capped apart at 1/kSubstepsPerTurn turn; min |lambda| (as before) took a lightly damped
  // mode's rotation for its decay. With 64 sub-steps per turn the two caps differ only where
  // every eigenvalue lies within asin(2 pi / 64) = 5.6 degrees of the real axis (else
  // 1 / min |lambda| is above the turn's cap), by at most 1 / cos(5.6 deg) = 1.0049. Measured
  // on the lin and tv loops of the library and of the random plants (--seed 2): h_max_ the
  // same to the bit, so no run changes. No decaying mode (Re lambda = 0 to the bit, as the
  // pre-freeze tv loop's rotation of fast_mode): decay_ = 0, no cap (the rotation's applies).
  const Eigen::VectorXcd lambda = Eigen::EigenSolver<Matrix>(A_cl_, false).eigenvalues();
  decay_ = kInf;
  for (Eigen::Index i = 0; i < lambda.size(); ++i) {
    rho_ = std::max(rho_, std::abs(lambda[i]));
    omega_ = std::max(omega_, std::abs(lambda[i].imag()));
    if (lambda[i].real() != 0) decay_ = std::min(decay_, std::abs(lambda[i].real()));
  }
  if (decay_ == kInf) decay_ = 0;
  h_min_ = rho_ > 0 ? 0.125 / rho_ : kInf;
  h_max_ = std::min({omega_ > 0 ? 2 * math::kPi / (kSubstepsPerTurn * omega_) : kInf,
                     decay_ > 0 ? 1.0 / decay_ : kInf, h_forcing_});
  cache_.reserve(kCacheSize);
  scratch_.resize(n);
}

LinearSegmentPropagator::LinearSegmentPropagator(Matrix A_cl, Vector forcing_rates, int degree)
    : LinearSegmentPropagator(std::move(A_cl)) {
  math::require_shape(forcing_rates, A_cl_.rows(), 1, "LinearSegmentPropagator: forcing rates");
  math::require_finite(forcing_rates, "LinearSegmentPropagator: forcing rates");
  if (degree < 0 || degree > kMaxDegree)
    throw math::InputError("LinearSegmentPropagator: expected a polynomial degree in [0, " +
                           std::to_string(kMaxDegree) + "], got " + std::to_string(degree));
  forcing_rates_ = std::move(forcing_rates);
  degree_ = degree;
  if (degree_ > 0) {
    nodes_.resize(degree_ + 1);
    Matrix V(degree_ + 1, degree_ + 1);
    for (int k = 0; k <= degree_; ++k) {
      nodes_[k] = 0.5 * (1.0 - std::cos(math::kPi * k / degree_));
      for (int j = 0; j <= degree_; ++j) V(k, j) = std::pow(nodes_[k], j);
    }
    nodes_[0] = 0.0;
    nodes_[degree_] = 1.0;
    vandermonde_inv_ = V.fullPivLu().inverse();
  }
  invertible_ = false;  // b moves: no rest point
  // b grows by at most e per sub-step, so that the statistics at sub-step ends follow it.
  const double mu = forcing_rates_.cwiseAbs().maxCoeff();
  if (mu > 0) h_forcing_ = std::min(h_forcing_, 1.0 / mu);
  h_max_ = std::min(h_max_, h_forcing_);
}

void LinearSegmentPropagator::forcing(double t, const Eigen::Ref<const Vector>& b,
                                      Eigen::Ref<Vector> u) const {
  const Eigen::Index n = A_cl_.rows();
  u.head(n) = b;
  for (Eigen::Index k = 0; k < sinusoids(); ++k) {
    const Sinusoid& s = sinusoids_[static_cast<std::size_t>(k)];
    const double theta = s.omega * t + s.phi;  // as plant::Signal::value
    u.segment(n * (1 + 2 * k), n) = std::sin(theta) * s.g;
    u.segment(n * (2 + 2 * k), n) = std::cos(theta) * s.g;
  }
}

// E = D e^{A_b dt} D^{-1}, F = D (integral_0^dt e^{A_b s} ds) D^{-1} for the balanced
// A_b = D^{-1} A_cl D: the same pair in exact arithmetic, and to rounding in floating point where
// the exponential of A_cl itself is not (the frozen tv loop at the default freeze, entries from 1
// to 2e12: relative error 2e-5 unbalanced, 1e-16 balanced, tests/simulation/linear_segment_test.cpp).
// The oscillators enter as states of the augmented loop (the header), their columns of F scaled
// by D^{-1} as b's: each oscillator block acts on every component alone and commutes with D.
LinearSegmentPropagator::Pair LinearSegmentPropagator::compute(double dt) const {
  const Eigen::Index n = A_cl_.rows(), m = sinusoids(), N = n * (1 + 2 * m);
  if (forcing_rates_.size() != 0) {
    // b as a state with b' = mu .* b (diagonal: commutes with D, so b is scaled by D^{-1} too),
    // under degree p the Jordan chain v_j' = mu .* v_j + v_{j+1} (identity couplings: commute too).
    const Eigen::Index K = n * (degree_ + 1);
    Matrix A = Matrix::Zero(n + K, n + K);
    A.topLeftCorner(n, n) = A_balanced_;
    A.block(0, n, n, n).setIdentity();
    for (int j = 0; j <= degree_; ++j) {
      A.block(n * (j + 1), n * (j + 1), n, n) = forcing_rates_.asDiagonal();
      if (j < degree_) A.block(n * (j + 1), n * (j + 2), n, n).setIdentity();
    }
    const auto zoh = math::zero_order_hold(A, Matrix::Zero(n + K, 1), dt);
    const auto D = D_.asDiagonal();
    const auto D_inv = D_.cwiseInverse().asDiagonal();
    Pair p{dt, D * zoh.Ad.topLeftCorner(n, n) * D_inv, Matrix(n, K)};
    for (int j = 0; j <= degree_; ++j)
      p.F.middleCols(n * j, n) = D * zoh.Ad.block(0, n * (j + 1), n, n) * D_inv;
    return p;
  }
  Matrix A = Matrix::Zero(N, N);  // the states (x, S_1, C_1, ...)
  A.topLeftCorner(n, n) = A_balanced_;
  for (Eigen::Index k = 0; k < m; ++k) {
    const double w = sinusoids_[static_cast<std::size_t>(k)].omega;
    const Eigen::Index s = n * (1 + 2 * k), c = s + n;
    A.block(0, s, n, n).setIdentity();
    A.block(s, c, n, n) = w * Matrix::Identity(n, n);
    A.block(c, s, n, n) = -w * Matrix::Identity(n, n);
  }
  Matrix B = Matrix::Zero(A.rows(), n);
  B.topRows(n).setIdentity();
  const auto zoh = math::zero_order_hold(A, B, dt);
  const auto D = D_.asDiagonal();
  const auto D_inv = D_.cwiseInverse().asDiagonal();
  Pair p{dt, D * zoh.Ad.topLeftCorner(n, n) * D_inv, Matrix(n, N)};
  p.F.leftCols(n) = D * zoh.Bd.topRows(n) * D_inv;
  for (Eigen::Index j = n; j < N; j += n)
    p.F.middleCols(j, n) = D * zoh.Ad.block(0, j, n, n) * D_inv;
  return p;
}

LinearSegmentPropagator::Pair& LinearSegmentPropagator::pair(double dt) {
  for (Pair& p : cache_)
    if (std::abs(p.dt - dt) <= kSameStep * dt) return p;
  Pair p = compute(dt);
  if (cache_.size() < kCacheSize) {
    cache_.push_back(std::move(p));
    return cache_.back();
  }
  Pair& slot = cache_[victim_];
  victim_ = (victim_ + 1) % kCacheSize;
  slot = std::move(p);
  return slot;
}

void LinearSegmentPropagator::advance(double dt, const Eigen::Ref<const Vector>& x,
                                      const Eigen::Ref<const Vector>& b, Eigen::Ref<Vector> out) {
  const Pair& p = pair(dt);
  out.noalias() = p.E * x;
  out.noalias() += p.F * b;
}

void LinearSegmentPropagator::evaluate(double dt, const Eigen::Ref<const Vector>& x,
                                       const Eigen::Ref<const Vector>& b,
                                       Eigen::Ref<Vector> out) const {
  const Pair p = compute(dt);
  out.noalias() = p.E * x;
  out.noalias() += p.F * b;
}

// The interpolant in x = tau / h: a_0 = values(:, 0) (node 0 is tau = 0), a_j = sum_k V^{-1}(j, k)
// (values(:, k) - a_0) for j >= 1, then b_j = a_j j! / h^j (the basis tau^j / j! of the Jordan
// chain). The differences first: the rows j >= 1 of V^{-1} sum to 0 with entries up to ~1e3
// (p = 5), so applied to the values themselves they leave ~1e3 ulp of |values| in every a_j
// (1e-13 of the forcing, measured: the 1e-14 check of simulator.cpp then failed at every h),
// applied to the differences ~1e3 ulp of the forcing's variation over the sub-step.
void LinearSegmentPropagator::polynomial_forcing(double h, const Matrix& values,
                                                 Eigen::Ref<Vector> u) const {
  const Eigen::Index n = A_cl_.rows();
  u.head(n) = values.col(0);
  const Matrix differences = values.colwise() - values.col(0);
  double factor = 1.0;  // j! / h^j
  for (int j = 1; j <= degree_; ++j) {
    factor *= j / h;
    auto bj = u.segment(n * j, n);
    bj.noalias() = differences * vandermonde_inv_.row(j).transpose();
    bj *= factor;
  }
}

void LinearSegmentPropagator::polynomial_value(double tau, const Eigen::Ref<const Vector>& u,
                                               Eigen::Ref<Vector> out) const {
  const Eigen::Index n = A_cl_.rows();
  out = u.segment(n * degree_, n);  // Horner in tau^j / j!: b_p, then b_{j} + tau / (j + 1) (.)
  for (int j = degree_ - 1; j >= 0; --j) out = u.segment(n * j, n) + (tau / (j + 1)) * out;
}

bool LinearSegmentPropagator::rest_point(const Eigen::Ref<const Vector>& u,
                                         Eigen::Ref<Vector> out) const {
  if (!invertible_) return false;
  const Eigen::Index n = A_cl_.rows();
  out = -(D_.asDiagonal() * lu_.solve(D_.cwiseInverse().asDiagonal() * u.head(n)));
  for (Eigen::Index k = 0; k < sinusoids(); ++k)
    out.noalias() +=
        periodic_response_[static_cast<std::size_t>(k)] * u.segment(n * (1 + 2 * k), 2 * n);
  return out.allFinite();
}

bool LinearSegmentPropagator::at_rest(const Eigen::Ref<const Vector>& x,
                                      const Eigen::Ref<const Vector>& rest, double floor) const {
  return balanced_norm(x - rest) <= std::max(kAtRest * balanced_norm(rest), floor);
}

double LinearSegmentPropagator::rest_floor(double dt, const Eigen::Ref<const Vector>& rest,
                                           const Eigen::Ref<const Vector>& u) {
  Pair& p = pair(dt);
  if (p.floor_gain < 0) {
    const Eigen::Index n = A_cl_.rows();
    const Matrix I_E = Matrix::Identity(n, n) - D_.cwiseInverse().asDiagonal() * p.E * D_.asDiagonal();
    const Vector sigma = Eigen::JacobiSVD<Matrix>(I_E).singularValues();
    const double smallest = sigma.size() > 0 ? sigma[sigma.size() - 1] : 0.0;
    p.floor_gain = smallest > 0 ? 1.0 / smallest : kInf;
  }
  scratch_.noalias() = p.E * rest;
  scratch_.noalias() += p.F * u;
  scratch_ -= rest;
  const double floor = kRestFloorMargin * p.floor_gain * balanced_norm(scratch_);
  return std::isfinite(floor) ? floor : 0.0;  // E with an eigenvalue 1: no floor, kAtRest alone
}

void LinearSegmentPropagator::advance_at_rest(double dt, const Eigen::Ref<const Vector>& x,
                                              const Eigen::Ref<const Vector>& rest,
                                              Eigen::Ref<Vector> out) {
  scratch_ = x - rest;
  out.noalias() = pair(dt).E * scratch_;
  out += rest;
}

void LinearSegmentPropagator::evaluate_at_rest(double dt, const Eigen::Ref<const Vector>& x,
                                               const Eigen::Ref<const Vector>& rest,
                                               Eigen::Ref<Vector> out) const {
  out.noalias() = compute(dt).E * (x - rest);
  out += rest;
}

double LinearSegmentPropagator::substep(double since_jump) const {
  return std::min(std::max(h_min_, since_jump), h_max_);
}

}  // namespace ptsim::simulation
