#pragma once
// The history buffer of the control signal u(s) of an input-delay loop (eq. mainsystem: the plant
// reads u(t - tau)), holding only the window the plant and the predictor (eq. predictor) still
// need: [t - tau, t_now] with t the plant's time.
//
// u is stored as a sequence of contiguous pieces [a_k, b_k] (a_{k+1} = b_k, no gaps):
//   * constant pieces: u = c exactly (the initial control phi, the equivalent control at the
//     origin, the explicit exit step). Values read back are bitwise the stored ones.
//   * smooth pieces: one accepted CVODE step of the feedback loop (or a stretch of a smooth
//     equivalent control), stored as the Chebyshev interpolant of degree p (default 8, i.e. 9
//     nodes; the Adams methods of CVODE run at orders up to 12 and the nominal loop at 8-12, so the
//     interpolant is of the integrator's order) at the Chebyshev points of the first kind
//       t_j = (a+b)/2 + (b-a)/2 cos(pi (j + 1/2)/(p + 1)),  j = 0..p,
//     which lie strictly inside (a, b): the source is never evaluated on a discontinuity, and the
//     one-sided limits u(a+), u(b-) are the interpolant's values at the ends. Error (the
//     classical bound for interpolation at Chebyshev nodes):
//       |u(s) - p(s)| <= ((b - a)/2)^{p+1} / (2^p (p+1)!) sup |u^{(p+1)}|   on [a, b],
//     on top of the error of the source itself (CVODE's dense output, ~rtol). Measured on the
//     paper's oscillator loop (T = 1, x0 = (0.2, 0), delayed_simulator_test) against u evaluated
//     directly on the dense output at 15000 times before arrival: 1.3e-14 (|u| <= 1.42) at
//     degree 8; 2.3e-13 at degree 6, 1.3e-9 at degree 4, 7.6e-6 at degree 2.
// A piece may start with a breakpoint: u or one of its derivatives may jump at a_k (events of
// the feedback loop: the min{1,.} switch, arrival at the origin, jumps of noise and
// disturbance, the end of phi at s = 0). Both limits are kept: value(s, Side::left) at s = a_k is
// u(a_k-), the end of piece k-1; value(s, Side::right) is u(a_k+). The plant's integrator stops at
// every breakpoint + tau (a known time, not a root) and reads the limit of its side.
//
// Memory: a ring buffer of pieces whose capacity grows (doubling) only when the window needs more
// pieces than it holds; drop_before(s) frees the pieces that end before s. A run whose window
// [t - tau, t_now] holds at most N pieces never holds more than 2N slots, whatever the horizon.
// Consecutive constant pieces with bitwise equal values and no breakpoint are merged (a long
// stay at the origin is one piece). value() never allocates.

#include <limits>
#include <vector>

#include "math/linalg.hpp"

namespace ptsim::simulation {

using math::Matrix;
using math::Vector;

// A control signal that can be evaluated anywhere on one piece (no allocation).
class ControlSource {
 public:
  virtual void value(double t, Eigen::Ref<Vector> u) const = 0;

 protected:
  ~ControlSource() = default;
};

class ControlHistory {
 public:
  static constexpr int kDefaultDegree = 8;
  enum class Side { left, right };

  // m: input dimension (>= 1); degree: of the Chebyshev interpolant of smooth pieces (1..30).
  // Throws math::InputError for other values.
  explicit ControlHistory(Eigen::Index m = 1, int degree = kDefaultDegree);

  Eigen::Index input_dimension() const { return m_; }
  int degree() const { return degree_; }
  // Forgets every piece; the next piece may start anywhere.
  void clear();

  // Appends u = c on [a, b]. a must equal end() (unless the history is empty); b >= a. A piece of
  // zero length is not stored, but its breakpoint flag passes to the next piece. Throws
  // math::InputError for a size mismatch, std::logic_error for a gap or overlap.
  void append_constant(double a, double b, bool breakpoint, const Eigen::Ref<const Vector>& c);
  // Appends the Chebyshev interpolant of `source` on [a, b] (evaluated at the p + 1 nodes).
  void append_smooth(double a, double b, bool breakpoint, const ControlSource& source);

  bool empty() const { return count_ == 0; }
  double begin() const;  // a of the oldest piece (NaN if empty)
  double end() const;    // b of the newest piece (NaN if empty)

  // u(s) for s in [begin(), end()]: inside a piece its value; at a boundary a_k the limit from
  // `side` (left: piece k-1, right: piece k); at begin() and end() the only piece there.
  // Throws std::out_of_range outside [begin(), end()].
  void value(double s, Side side, Eigen::Ref<Vector> u) const;
  // The index of the piece that serves value(s, side) (s in [begin(), end()], unchecked).
  std::size_t piece_at(double s, Side side) const { return find(s, side); }
  // The first breakpoint strictly after s among the stored pieces (+inf if none).
  double next_breakpoint(double s) const;
  // Frees the pieces with b_k <= s (the piece containing s, if any, and the newest piece are kept).
  void drop_before(double s);

  // Pieces, oldest first (i = 0 .. size() - 1).
  std::size_t size() const { return count_; }
  std::size_t capacity() const { return a_.size(); }
  double piece_begin(std::size_t i) const { return a_[slot(i)]; }
  double piece_end(std::size_t i) const { return b_[slot(i)]; }
  bool piece_constant(std::size_t i) const { return constant_[slot(i)] != 0; }
  bool piece_breakpoint(std::size_t i) const { return breakpoint_[slot(i)] != 0; }
  // u on piece i at s (s in [a_i, b_i]; the polynomial is also defined outside, unchecked).
  void piece_value(std::size_t i, double s, Eigen::Ref<Vector> u) const;

 private:
  std::size_t slot(std::size_t i) const { return (head_ + i) % a_.size(); }
  std::size_t push(double a, double b, bool breakpoint, bool constant);  // returns the slot
  double* coefficients(std::size_t s) { return coef_.data() + s * stride_; }
  const double* coefficients(std::size_t s) const { return coef_.data() + s * stride_; }
  void check_start(double a, double b) const;
  std::size_t find(double s, Side side) const;  // logical index of the piece for (s, side)

  Eigen::Index m_;
  int degree_;
  std::size_t stride_;  // m (p + 1) coefficients per slot: coefficient k of component i at i (p+1) + k
  std::vector<double> a_, b_, coef_;
  std::vector<unsigned char> constant_, breakpoint_;
  std::size_t head_ = 0, count_ = 0;
  bool pending_breakpoint_ = false;
  mutable std::size_t cursor_ = 0;  // logical index of the last piece found (consecutive reads are O(1))
  Matrix cheb_;        // (p+1) x (p+1): values at the nodes -> Chebyshev coefficients
  Vector nodes_;       // the p + 1 first-kind nodes in [-1, 1]
  mutable Vector work_, values_;
};

}  // namespace ptsim::simulation
