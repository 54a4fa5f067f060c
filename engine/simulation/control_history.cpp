#include "simulation/control_history.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "math/constants.hpp"

namespace ptsim::simulation {
namespace {

constexpr std::size_t kInitialCapacity = 64;

}  // namespace

ControlHistory::ControlHistory(Eigen::Index m, int degree) : m_(m), degree_(degree) {
  if (m < 1) throw math::InputError("ControlHistory: input dimension m: expected >= 1, got " +
                                    std::to_string(m));
  if (degree < 1 || degree > 30)
    throw math::InputError("ControlHistory: degree: expected 1..30, got " + std::to_string(degree));
  const int N = degree + 1;
  stride_ = static_cast<std::size_t>(m) * static_cast<std::size_t>(N);
  nodes_.resize(N);
  for (int j = 0; j < N; ++j) nodes_[j] = std::cos(math::kPi * (j + 0.5) / N);
  // Discrete Chebyshev transform at first-kind nodes: c_k = (2/N) sum_j f_j T_k(x_j), c_0 halved,
  // so that p(x) = sum_k c_k T_k(x) interpolates f at the nodes.
  cheb_.resize(N, N);
  for (int k = 0; k < N; ++k)
    for (int j = 0; j < N; ++j)
      cheb_(k, j) = (k == 0 ? 1.0 : 2.0) / N * std::cos(math::kPi * k * (j + 0.5) / N);
  work_.resize(m);
  values_.resize(N);
  a_.resize(kInitialCapacity);
  b_.resize(kInitialCapacity);
  constant_.resize(kInitialCapacity);
  breakpoint_.resize(kInitialCapacity);
  coef_.resize(kInitialCapacity * stride_);
}

void ControlHistory::clear() {
  head_ = count_ = cursor_ = 0;
  pending_breakpoint_ = false;
}

double ControlHistory::begin() const { return count_ ? a_[slot(0)] : kNaN; }
double ControlHistory::end() const { return count_ ? b_[slot(count_ - 1)] : kNaN; }

void ControlHistory::check_start(double a, double b) const {
  if (!(b >= a) || !std::isfinite(a) || !std::isfinite(b))
    throw std::logic_error("ControlHistory: a piece needs finite a <= b, got [" +
                           std::to_string(a) + ", " + std::to_string(b) + "]");
  if (count_ && a != end())
    throw std::logic_error("ControlHistory: pieces must be contiguous: the history ends at " +
                           std::to_string(end()) + ", the new piece starts at " + std::to_string(a));
}

std::size_t ControlHistory::push(double a, double b, bool breakpoint, bool constant) {
  if (count_ == a_.size()) {
    // Full: grow by doubling, unrolling the ring so that the oldest piece is slot 0.
    const std::size_t cap = a_.size(), new_cap = 2 * cap;
    std::vector<double> a(new_cap), b(new_cap), coef(new_cap * stride_);
    std::vector<unsigned char> c(new_cap), bp(new_cap);
    for (std::size_t i = 0; i < count_; ++i) {
      const std::size_t s = slot(i);
      a[i] = a_[s];
      b[i] = b_[s];
      c[i] = constant_[s];
      bp[i] = breakpoint_[s];
      std::copy(coefficients(s), coefficients(s) + stride_, coef.begin() + static_cast<long>(i * stride_));
    }
    a_.swap(a);
    b_.swap(b);
    coef_.swap(coef);
    constant_.swap(c);
    breakpoint_.swap(bp);
    head_ = 0;
  }
  const std::size_t s = slot(count_);
  ++count_;
  a_[s] = a;
  b_[s] = b;
  constant_[s] = constant ? 1 : 0;
  breakpoint_[s] = (breakpoint || pending_breakpoint_) ? 1 : 0;
  pending_breakpoint_ = false;
  return s;
}

void ControlHistory::append_constant(double a, double b, bool breakpoint,
                                     const Eigen::Ref<const Vector>& c) {
  math::require_shape(c, m_, 1, "ControlHistory: constant piece");
  check_start(a, b);
  if (b == a) {
    pending_breakpoint_ = pending_breakpoint_ || breakpoint;
    return;
  }
  const int N = degree_ + 1;
  if (count_ && !breakpoint && !pending_breakpoint_) {
    // Merge with an equal constant predecessor: a long stay at the origin is one piece.
    const std::size_t last = slot(count_ - 1);
    if (constant_[last]) {
      bool equal = true;
      for (Eigen::Index i = 0; i < m_; ++i) equal = equal && coefficients(last)[i * N] == c[i];
      if (equal) {
        b_[last] = b;
        return;
      }
    }
  }
  double* k = coefficients(push(a, b, breakpoint, true));
  // The constant is the coefficient of T_0; the others are zero, so evaluation returns c exactly.
  for (Eigen::Index i = 0; i < m_; ++i)
    for (int j = 0; j < N; ++j) k[i * N + j] = j == 0 ? c[i] : 0.0;
}

void ControlHistory::append_smooth(double a, double b, bool breakpoint, const ControlSource& source) {
  check_start(a, b);
  if (b == a) {
    pending_breakpoint_ = pending_breakpoint_ || breakpoint;
    return;
  }
  const int N = degree_ + 1;
  double* k = coefficients(push(a, b, breakpoint, false));
  const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
  // k temporarily holds the node values (component-major), then their transform.
  for (int j = 0; j < N; ++j) {
    source.value(mid + half * nodes_[j], work_);
    for (Eigen::Index i = 0; i < m_; ++i) k[i * N + j] = work_[i];
  }
  for (Eigen::Index i = 0; i < m_; ++i) {
    for (int j = 0; j < N; ++j) values_[j] = k[i * N + j];
    for (int r = 0; r < N; ++r) k[i * N + r] = cheb_.row(r).dot(values_);
  }
}

void ControlHistory::piece_value(std::size_t i, double s, Eigen::Ref<Vector> u) const {
  const std::size_t sl = slot(i);
  const double* k = coefficients(sl);
  const int N = degree_ + 1;
  if (constant_[sl]) {
    for (Eigen::Index c = 0; c < m_; ++c) u[c] = k[c * N];
    return;
  }
  const double a = a_[sl], b = b_[sl];
  const double x = (2.0 * s - a - b) / (b - a);
  // Clenshaw's recurrence for sum_k c_k T_k(x).
  for (Eigen::Index c = 0; c < m_; ++c) {
    const double* ck = k + c * N;
    double b1 = 0.0, b2 = 0.0;
    for (int r = N - 1; r >= 1; --r) {
      const double b0 = ck[r] + 2.0 * x * b1 - b2;
      b2 = b1;
      b1 = b0;
    }
    u[c] = ck[0] + x * b1 - b2;
  }
}

std::size_t ControlHistory::find(double s, Side side) const {
  std::size_t i = cursor_ < count_ ? cursor_ : count_ - 1;
  // Piece i serves s if a_i < s < b_i, or s = a_i from the right, or s = b_i from the left; the
  // oldest and newest pieces also serve their outer ends.
  auto below = [&](std::size_t j) {  // s lies before piece j (for this side)
    const double a = a_[slot(j)];
    return s < a || (s == a && side == Side::left && j > 0);
  };
  auto above = [&](std::size_t j) {  // s lies after piece j
    const double b = b_[slot(j)];
    return s > b || (s == b && side == Side::right && j + 1 < count_);
  };
  while (i > 0 && below(i)) --i;
  while (i + 1 < count_ && above(i)) ++i;
  cursor_ = i;
  return i;
}

void ControlHistory::value(double s, Side side, Eigen::Ref<Vector> u) const {
  if (count_ == 0 || !(s >= begin() && s <= end()))
    throw std::out_of_range("ControlHistory: u(" + std::to_string(s) + ") is outside the stored window [" +
                            std::to_string(begin()) + ", " + std::to_string(end()) + "]");
  piece_value(find(s, side), s, u);
}

double ControlHistory::next_breakpoint(double s) const {
  if (count_ == 0) return std::numeric_limits<double>::infinity();
  std::size_t i = s < begin() ? 0 : find(std::min(s, end()), Side::right);
  for (; i < count_; ++i) {
    const std::size_t sl = slot(i);
    if (breakpoint_[sl] && a_[sl] > s) return a_[sl];
  }
  return std::numeric_limits<double>::infinity();
}

void ControlHistory::drop_before(double s) {
  // The newest piece is always kept: the history's end must stay known for contiguity.
  while (count_ > 1 && b_[head_] <= s) {
    head_ = (head_ + 1) % a_.size();
    --count_;
    cursor_ = cursor_ > 0 ? cursor_ - 1 : 0;
  }
}

}  // namespace ptsim::simulation
