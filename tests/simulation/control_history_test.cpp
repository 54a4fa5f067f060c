// Tests of the control history buffer of the input-delay loop (simulation/control_history.hpp).
// Ground truths: the stored constants themselves (bitwise), the classical error bound of
// interpolation at Chebyshev nodes for analytic signals (and its order h^{p+1}), and the window
// arithmetic of the memory bound.
#include "simulation/control_history.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace ptsim::simulation {
namespace {

using Side = ControlHistory::Side;

// u(t) = (sin(w t), cos(w t))^T truncated to m components.
class Sinusoid final : public ControlSource {
 public:
  explicit Sinusoid(double w) : w_(w) {}
  void value(double t, Eigen::Ref<Vector> u) const override {
    u[0] = std::sin(w_ * t);
    if (u.size() > 1) u[1] = std::cos(w_ * t);
  }

 private:
  double w_;
};

double factorial(int k) { return k <= 1 ? 1.0 : k * factorial(k - 1); }

// Constant pieces return the stored values bitwise, inside and at both one-sided limits of every
// jump (the plant reads u(t - tau) there from the side of its current interval).
TEST(ControlHistory, PiecewiseConstantIsBitwiseExactWithBothLimits) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-10, 10);
  ControlHistory h(2);
  std::vector<Vector> values;
  std::vector<double> knots{-0.5};
  for (int k = 0; k < 200; ++k) {
    Vector c(2);
    c << U(rng), U(rng);
    const double a = knots.back(), b = a + 0.001 + 0.01 * (k % 7);
    h.append_constant(a, b, true, c);
    values.push_back(c);
    knots.push_back(b);
  }
  Vector u(2);
  for (int k = 0; k < 200; ++k) {
    const double a = knots[k], b = knots[k + 1];
    h.value(0.5 * (a + b), Side::right, u);
    EXPECT_EQ(u, values[k]);
    h.value(a, Side::right, u);
    EXPECT_EQ(u, values[k]) << "right limit at " << a;
    h.value(b, Side::left, u);
    EXPECT_EQ(u, values[k]) << "left limit at " << b;
    if (k > 0) {
      h.value(a, Side::left, u);
      EXPECT_EQ(u, values[k - 1]) << "left limit at the jump " << a;
      EXPECT_EQ(h.next_breakpoint(0.5 * (knots[k - 1] + a)), a);
    }
  }
  EXPECT_THROW(h.value(knots.back() + 1e-9, Side::left, u), std::out_of_range);
  EXPECT_THROW(h.value(-0.5 - 1e-9, Side::right, u), std::out_of_range);
}

// A smooth piece is the Chebyshev interpolant: for u = (sin wt, cos wt) on [a, a + h] the error is
// at most (h/2)^{p+1} w^{p+1} / (2^p (p+1)!) (the classical bound, |u^{(p+1)}| <= w^{p+1}) plus
// rounding (the transform and Clenshaw's recurrence each sum p + 1 terms of size <= 1: 8e-15
// allowed, ~36 ulps). The bound is also nearly
// attained: the measured error is more than 1e-3 of it while it is above rounding, i.e. the
// order h^{p+1} is real, not an artefact.
TEST(ControlHistory, SmoothPiecesMeetTheChebyshevInterpolationBound) {
  const double w = 5.0;
  const Sinusoid src(w);
  for (int p : {2, 4, 6, 8}) {
    for (double len : {0.2, 0.05, 0.0125}) {
      ControlHistory h(2, p);
      double a = 0.3;
      for (int k = 0; k < 20; ++k, a += len) h.append_smooth(a, a + len, false, src);
      double worst = 0;
      Vector u(2), e(2);
      for (int i = 0; i <= 4000; ++i) {
        const double t = std::min(0.3 + 20 * len * i / 4000.0, h.end());
        h.value(t, Side::right, u);
        src.value(t, e);
        worst = std::max(worst, (u - e).cwiseAbs().maxCoeff());
      }
      const double bound = std::pow(0.5 * len * w, p + 1) / (std::pow(2.0, p) * factorial(p + 1));
      EXPECT_LE(worst, bound + 8e-15) << "p=" << p << " h=" << len;
      if (bound > 1e-12) {
        EXPECT_GE(worst, 1e-3 * bound) << "p=" << p << " h=" << len;
      }
    }
  }
}

// Left and right limits at a jump between smooth pieces: the interpolants' end values, each to
// the interpolation bound of its piece (degree 6, h = 0.01, w = 5: 2e-15).
TEST(ControlHistory, SmoothPiecesKeepBothLimitsAtAJump) {
  ControlHistory h(1);
  const Sinusoid s1(5.0), s2(-7.0);
  h.append_smooth(0.0, 0.01, false, s1);
  h.append_smooth(0.01, 0.02, true, s2);
  Vector u(1);
  h.value(0.01, Side::left, u);
  EXPECT_NEAR(u[0], std::sin(0.05), 1e-14);
  h.value(0.01, Side::right, u);
  EXPECT_NEAR(u[0], std::sin(-0.07), 1e-14);
  EXPECT_EQ(h.next_breakpoint(0.0), 0.01);
  EXPECT_EQ(h.next_breakpoint(0.01), std::numeric_limits<double>::infinity());
}

// Memory: with pieces older than t - tau dropped, the number of pieces is the window's
// (tau/h + 2) and the capacity the smallest power-of-two multiple of the initial 64 slots above it,
// identical for horizons 10 and 1000: bounded by tau, not by the horizon.
TEST(ControlHistory, MemoryIsBoundedByTheWindowNotTheHorizon) {
  const double tau = 0.5, h = 0.01;
  std::size_t capacity[2], pieces[2];
  int run = 0;
  for (double horizon : {10.0, 1000.0}) {
    ControlHistory hist(1);
    const Sinusoid src(1.0);
    std::size_t most = 0;
    const long K = std::lround(horizon / h);
    for (long k = 0; k < K; ++k) {
      const double a = k * h, b = (k + 1) * h;
      if (k == 0) hist.append_smooth(a, b, true, src);
      else hist.append_smooth(hist.end(), b, false, src);
      hist.drop_before(b - tau);
      most = std::max(most, hist.size());
    }
    capacity[run] = hist.capacity();
    pieces[run] = most;
    ++run;
  }
  EXPECT_EQ(pieces[0], pieces[1]);
  EXPECT_LE(pieces[0], static_cast<std::size_t>(tau / h) + 2);
  EXPECT_EQ(capacity[0], capacity[1]);
  EXPECT_EQ(capacity[0], 64u);
}

// A long stay at the origin reported in many equal constant pieces is one piece.
TEST(ControlHistory, EqualConstantPiecesMerge) {
  ControlHistory h(1);
  const Vector zero = Vector::Zero(1);
  h.append_constant(0.0, 1.0, true, zero);
  for (int k = 1; k < 1000; ++k) h.append_constant(h.end(), 1.0 + k, false, zero);
  EXPECT_EQ(h.size(), 1u);
  EXPECT_EQ(h.end(), 1000.0);
  h.append_constant(h.end(), 1001.0, true, zero);  // a breakpoint is kept
  EXPECT_EQ(h.size(), 2u);
}

TEST(ControlHistory, RejectsGapsWrongSizesAndDegrees) {
  ControlHistory h(2);
  h.append_constant(0.0, 1.0, false, Vector::Zero(2));
  EXPECT_THROW(h.append_constant(1.5, 2.0, false, Vector::Zero(2)), std::logic_error);
  EXPECT_THROW(h.append_constant(1.0, 2.0, false, Vector::Zero(3)), math::InputError);
  EXPECT_THROW(ControlHistory(0), math::InputError);
  EXPECT_THROW(ControlHistory(1, 0), math::InputError);
}

}  // namespace
}  // namespace ptsim::simulation
