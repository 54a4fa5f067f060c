// Tests of plant::Signal and plant::MappedSignal. Ground truths: closed-form values (zero,
// constant, sinusoid at points where sin is known), the products k * h themselves for the
// breakpoints, an independent replay of the documented sampling order with the standard library,
// and the moments of the uniform and Gaussian laws for the statistics.

#include "plant/signal.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ptsim::plant {
namespace {

using ::testing::HasSubstr;

constexpr double kInf = std::numeric_limits<double>::infinity();

SignalSpec random_spec(Vector a, double h, std::uint64_t seed,
                       RandomDistribution dist = RandomDistribution::uniform) {
  SignalSpec s;
  s.kind = SignalKind::random;
  s.amplitude = std::move(a);
  s.period = h;
  s.seed = seed;
  s.distribution = dist;
  return s;
}

TEST(Signal, ZeroIsZeroEverywhereAndNeverJumps) {
  const Signal q(SignalSpec{}, 3);  // default spec: kind zero, empty amplitude accepted
  EXPECT_TRUE(q.is_zero());
  EXPECT_TRUE(q.piecewise_constant());
  Vector out = Vector::Constant(3, 7.0);
  q.value(0.3, out);
  EXPECT_EQ(out, Vector::Zero(3));
  EXPECT_EQ(q.next_breakpoint(0.3), kInf);
  EXPECT_EQ(q.sup_norm(), 0.0);
}

TEST(Signal, ConstantReturnsItsValue) {
  SignalSpec s;
  s.kind = SignalKind::constant;
  s.amplitude = Vector::Zero(2);
  s.amplitude << 3.0, -4.0;
  const Signal q(s, 2);
  Vector out(2);
  q.value(12.5, out);
  EXPECT_EQ(out, s.amplitude);  // a copy: exact
  EXPECT_EQ(q.next_breakpoint(12.5), kInf);
  EXPECT_TRUE(q.piecewise_constant());
  EXPECT_DOUBLE_EQ(q.sup_norm(), 5.0);  // ||(3, -4)|| = 5; sqrt is correctly rounded
}

TEST(Signal, SinusoidMatchesClosedFormValues) {
  SignalSpec s;
  s.kind = SignalKind::sinusoid;
  s.amplitude = Vector::Zero(2);
  s.amplitude << 2.0, -0.5;
  s.frequency = 5.0;
  s.phase = 0.25;
  const Signal q(s, 2);
  EXPECT_FALSE(q.piecewise_constant());
  EXPECT_EQ(q.next_breakpoint(0.0), kInf);
  Vector out(2);
  // At omega t + phi = pi/2 the value is a; at omega t + phi = pi/6 it is a / 2. The argument
  // pi/2 is itself rounded (~1e-16 relative), and sin near its maximum is flat, so the value is a
  // to ~1e-16; at pi/6 sin has slope cos(pi/6) ~ 0.87 and the argument error ~ 5 t eps: a
  // relative tolerance of 1e-14 leaves a factor > 10 above both.
  const double pi = std::acos(-1.0);
  q.value((pi / 2 - 0.25) / 5.0, out);
  EXPECT_NEAR(out(0), 2.0, 1e-14);
  EXPECT_NEAR(out(1), -0.5, 1e-14);
  q.value((pi / 6 - 0.25) / 5.0, out);
  EXPECT_NEAR(out(0), 1.0, 1e-14);
  EXPECT_NEAR(out(1), -0.25, 1e-14);
  EXPECT_DOUBLE_EQ(q.sup_norm(), std::sqrt(4.25));

  // omega = 0: the constant a sin(phi), whose sup is ||a|| |sin(phi)|.
  s.frequency = 0.0;
  const Signal c(s, 2);
  EXPECT_DOUBLE_EQ(c.sup_norm(), std::sqrt(4.25) * std::sin(0.25));
}

TEST(Signal, RandomBreakpointsAreTheIntegerProducts) {
  const double h = 0.01;
  Signal q(random_spec(Vector::Ones(2), h, 42), 2);
  q.prepare(10.0);
  // Stepping from breakpoint to breakpoint reproduces k * h exactly (==, not near): the jump
  // times come from the integer index, never from accumulated sums (0.01 added 100 times is
  // 1.0000000000000007, 100 * 0.01 is 1).
  double t = 0.0;
  for (int k = 1; k <= 1000; ++k) {
    t = q.next_breakpoint(t);
    ASSERT_EQ(t, k * h) << "k = " << k;
  }
  EXPECT_EQ(q.next_breakpoint(99 * h), 1.0);
  // Mid-interval points give the same breakpoint, and a breakpoint is strictly after t.
  for (int k = 0; k < 1000; ++k) {
    ASSERT_EQ(q.next_breakpoint((k + 0.5) * h), (k + 1) * h) << "k = " << k;
    ASSERT_GT(q.next_breakpoint(k * h), k * h);
  }
}

TEST(Signal, RandomValueJumpsExactlyAtTheBreakpoints) {
  const double h = 0.01;
  Signal q(random_spec(Vector::Ones(1), h, 7), 1);
  q.prepare(10.0);
  Vector at(1), mid(1), before(1), prev_mid(1);
  for (int k = 1; k < 1000; ++k) {
    // The sample held on [k h, (k+1) h) is the same at its left end k * h (where the integrator
    // restarts) and at its middle; the last double below k * h still sees sample k - 1. This
    // includes the k where (k h) / h rounds below k (e.g. k = 29).
    q.value(k * h, at);
    q.value((k + 0.5) * h, mid);
    q.value(std::nextafter(k * h, -kInf), before);
    q.value((k - 0.5) * h, prev_mid);
    ASSERT_EQ(at(0), mid(0)) << "k = " << k;
    ASSERT_EQ(before(0), prev_mid(0)) << "k = " << k;
  }
}

TEST(Signal, RandomSamplesReplayTheDocumentedSequence) {
  // Independent replay of the contract in signal.hpp: xi_k drawn column by column, component by
  // component, from mt19937_64(seed) with uniform(-a_i, a_i), resp. a_i * N(0, 1) from one
  // normal_distribution. Exact equality: the same operations on the same engine output.
  Vector a(3);
  a << 0.5, 2.0, 0.0;
  const double h = 0.1;
  for (auto dist : {RandomDistribution::uniform, RandomDistribution::gaussian}) {
    Signal q(random_spec(a, h, 2024, dist), 3);
    q.prepare(5.0);
    std::mt19937_64 engine(2024);
    std::uniform_real_distribution<double> uniform;
    std::normal_distribution<double> normal;
    Vector out(3);
    for (int k = 0; k <= 50; ++k) {
      q.value((k + 0.5) * h, out);
      for (int i = 0; i < 3; ++i) {
        const double expected =
            dist == RandomDistribution::uniform
                ? uniform(engine, std::uniform_real_distribution<double>::param_type(-a(i), a(i)))
                : a(i) * normal(engine);
        ASSERT_EQ(out(i), expected) << "k = " << k << ", i = " << i;
      }
    }
  }
}

TEST(Signal, SameSeedSameSamplesDifferentSeedDifferent) {
  const Vector a = Vector::Constant(2, 1.5);
  Signal q1(random_spec(a, 0.01, 11), 2), q2(random_spec(a, 0.01, 11), 2),
      q3(random_spec(a, 0.01, 12), 2), q_long(random_spec(a, 0.01, 11), 2);
  q1.prepare(1.0);
  q2.prepare(1.0);
  q3.prepare(1.0);
  q_long.prepare(3.0);  // a longer horizon replays the shorter one's samples (prefix-stable)
  Vector v1(2), v2(2), v3(2), vl(2);
  int differing = 0;
  for (int k = 0; k <= 100; ++k) {
    const double t = (k + 0.5) * 0.01;
    q1.value(t, v1);
    q2.value(t, v2);
    q3.value(t, v3);
    q_long.value(t, vl);
    ASSERT_EQ(v1, v2);
    ASSERT_EQ(v1, vl);
    differing += (v1 != v3);
  }
  // Two independent streams agree on a 64-bit-derived double pair with probability ~2^-106:
  // every one of the 101 samples differs.
  EXPECT_EQ(differing, 101);
}

TEST(Signal, UniformSamplesLieInTheBoxWithTheRightMoments) {
  const double a = 2.0;
  Signal q(random_spec(Vector::Constant(1, a), 0.01, 99), 1);
  q.prepare(1000.0);  // N = 100001 samples on [0, 1000]
  const int N = 100001;
  Vector v(1);
  double sum = 0, sum2 = 0;
  for (int k = 0; k < N; ++k) {
    q.value((k + 0.5) * 0.01, v);
    ASSERT_GE(v(0), -a);
    ASSERT_LE(v(0), a);
    sum += v(0);
    sum2 += v(0) * v(0);
  }
  const double mean = sum / N, var = sum2 / N - mean * mean;
  // U(-a, a): mean 0 with standard error a / sqrt(3 N) = 3.7e-3; variance a^2 / 3 with standard
  // error a^2 sqrt((1/5 - 1/9) / N) = 3.8e-3 (fourth moment a^4 / 5). Tolerances of 5 standard
  // errors: a correct generator fails with probability < 1e-6 over the choice of seed.
  EXPECT_NEAR(mean, 0.0, 5 * a / std::sqrt(3.0 * N));
  EXPECT_NEAR(var, a * a / 3, 5 * a * a * std::sqrt((1.0 / 5 - 1.0 / 9) / N));
  EXPECT_DOUBLE_EQ(q.sup_norm(), a);
}

TEST(Signal, GaussianSamplesHaveTheRightMoments) {
  const double a = 0.3;
  Signal q(random_spec(Vector::Constant(1, a), 0.01, 5, RandomDistribution::gaussian), 1);
  q.prepare(1000.0);
  const int N = 100001;
  Vector v(1);
  double sum = 0, sum2 = 0;
  for (int k = 0; k < N; ++k) {
    q.value((k + 0.5) * 0.01, v);
    sum += v(0);
    sum2 += v(0) * v(0);
  }
  const double mean = sum / N, var = sum2 / N - mean * mean;
  // N(0, a^2): standard errors a / sqrt(N) for the mean and a^2 sqrt(2 / N) for the variance;
  // 5 standard errors as above.
  EXPECT_NEAR(mean, 0.0, 5 * a / std::sqrt(double(N)));
  EXPECT_NEAR(var, a * a, 5 * a * a * std::sqrt(2.0 / N));
  EXPECT_EQ(q.sup_norm(), kInf);
}

TEST(Signal, RandomValueClampsOutsideThePreparedRange) {
  Signal q(random_spec(Vector::Ones(1), 0.5, 3), 1);
  q.prepare(1.0);  // K = floor(1 / 0.5) + 2 = 4 samples
  Vector first(1), last(1), v(1);
  q.value(0.25, first);
  q.value(1.75, last);  // index 3, the last column
  q.value(-1e-9, v);    // an integrator's trial point before 0
  EXPECT_EQ(v, first);
  q.value(100.0, v);
  EXPECT_EQ(v, last);
}

TEST(Signal, RejectsBadSpecs) {
  SignalSpec s;
  s.kind = SignalKind::constant;
  s.amplitude = Vector::Ones(3);
  try {
    Signal q(s, 2);
    FAIL() << "no exception";
  } catch (const math::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("amplitude: expected 2 entries, got 3"));
  }
  s.amplitude = Vector::Ones(2);
  s.amplitude(1) = std::nan("");
  EXPECT_THROW(Signal(s, 2), math::InputError);

  SignalSpec r = random_spec(Vector::Ones(2), 0.0, 1);
  try {
    Signal q(r, 2);
    FAIL() << "no exception";
  } catch (const math::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("period"));
  }
  r.period = kInf;
  EXPECT_THROW(Signal(r, 2), math::InputError);
  r.period = 0.1;
  r.amplitude(0) = -1.0;
  EXPECT_THROW(Signal(r, 2), math::InputError);

  SignalSpec w;
  w.kind = SignalKind::sinusoid;
  w.amplitude = Vector::Ones(1);
  w.frequency = kInf;
  EXPECT_THROW(Signal(w, 1), math::InputError);
  w.frequency = 1.0;
  w.phase = std::nan("");
  EXPECT_THROW(Signal(w, 1), math::InputError);
}

TEST(Signal, RandomNeedsPrepareAndAFiniteHorizon) {
  Signal q(random_spec(Vector::Ones(1), 0.1, 1), 1);
  Vector v(1);
  EXPECT_THROW(q.value(0.0, v), std::logic_error);
  EXPECT_THROW(q.prepare(-1.0), math::InputError);
  EXPECT_THROW(q.prepare(kInf), math::InputError);
  Vector wrong(2);
  q.prepare(1.0);
  EXPECT_THROW(q.value(0.0, wrong), math::InputError);
}

TEST(MappedSignal, MapsValuesAndKeepsBreakpoints) {
  SignalSpec s = random_spec(Vector::Constant(2, 1.0), 0.01, 8);
  Matrix M(2, 2);
  M << 0.0, 0.0, 2.0, 1.0;
  MappedSignal q(M, Signal(s, 2));
  EXPECT_EQ(q.dimension(), 2);
  q.prepare(1.0);
  Signal raw(s, 2);
  raw.prepare(1.0);
  // Sized from q.dimension(), not a literal: GCC 12 otherwise propagates the constant size into
  // Eigen's vectorised tail loop and emits a bogus -Wstringop-overflow.
  Vector v(q.dimension()), g(2);
  q.value(0.123, v);
  raw.value(0.123, g);
  EXPECT_EQ(v(0), 0.0);
  EXPECT_DOUBLE_EQ(v(1), 2.0 * g(0) + g(1));  // one rounding in the sum
  EXPECT_EQ(q.next_breakpoint(0.123), 13 * 0.01);
}

}  // namespace
}  // namespace ptsim::plant
