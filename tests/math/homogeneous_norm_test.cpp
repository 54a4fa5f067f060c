// Tests of math::HomogeneousNorm (paper, Definition def:hom_norm_Rn, eqs. hom_norm_Rn,
// hom_norm_der).
//
// Ground truths, none of which uses the code under test:
//  - closed forms: G_d = k I gives ||x||_d = ||x||^{1/k}; G_d = diag(2, 1), P = I gives
//    ||x||_d^2 = (x2^2 + sqrt(x2^4 + 4 x1^2)) / 2 (the root of x1^2/N^4 + x2^2/N^2 = 1);
//    G_d = [[1,-2],[2,1]], P = I gives ||x||_d = ||x|| (d(-s) is e^{-s} times a rotation);
//  - a bisection in long double (64-bit mantissa, exponent range 1e+-4932) on ln||d(-s)x|| with
//    d(-s) in closed form (diagonal, similarity-diagonal, Jordan, rotation generators; for the
//    design-like generator from a long-double eigendecomposition); its root is accurate to
//    ~1e-18 and it cannot overflow for ||x|| in [1e-300, 1e300];
//  - a bisection in double on ||d(-s)x|| with d(-s) from Eigen's matrix exponential (the
//    definition, eq. hom_norm_Rn, evaluated the slow and obvious way);
//  - the homogeneity ||d(s)x||_d = e^s ||x||_d, the unit-sphere equivalences stated after
//    Definition def:hom_norm_Rn, the Euler identity grad ||x||_d . G_d x = ||x||_d, and central
//    finite differences for eq. hom_norm_der.

#include "math/homogeneous_norm.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <unsupported/Eigen/KroneckerProduct>
#include <unsupported/Eigen/MatrixFunctions>
#include <vector>

#include "test_matrices.hpp"

namespace ptsim::test {  // dilation_test.cpp, over tests/support/allocation_counter.hpp
bool allocation_counting_available();
void start_counting_allocations();
long stop_counting_allocations();
}  // namespace ptsim::test

namespace ptsim::math {
namespace {

using LD = long double;
using MatrixLD = Eigen::Matrix<LD, Eigen::Dynamic, Eigen::Dynamic>;
using VectorLD = Eigen::Matrix<LD, Eigen::Dynamic, 1>;
using namespace test_matrices;  // kEps, mat2, basis3

// P solving P G + G^T P = Q (Q > 0): then P > 0 (G anti-Hurwitz) and eq. mon_d_P holds by
// construction. Solved through vec(P G + G^T P) = (G^T (x) I + I (x) G^T) vec(P).
Matrix lyapunov_weight(const Matrix& G, const Matrix& Q) {
  const Eigen::Index n = G.rows();
  const Matrix I = Matrix::Identity(n, n);
  const Matrix K = Eigen::kroneckerProduct(G.transpose(), I).eval() +
                   Eigen::kroneckerProduct(I, G.transpose()).eval();
  const Vector q = Eigen::Map<const Vector>(Q.data(), n * n);
  const Vector p = K.fullPivLu().solve(q);
  const Matrix P = Eigen::Map<const Matrix>(p.data(), n, n);
  return 0.5 * (P + P.transpose());
}

// A test case: a generator, a weight, and ln||d(-s)x|| in long double in closed form (empty when
// no closed form is used).
struct Case {
  std::string name;
  Matrix G, P;
  std::function<LD(LD s, const Vector& x)> log_norm_ld;
};

// gtest prints parameters with this (instead of a byte dump).
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

LD log_norm_eigenbasis_ld(const MatrixLD& T, const VectorLD& lambda, const MatrixLD& P, LD s,
                          const Vector& x) {
  const MatrixLD Tinv = T.inverse();
  VectorLD y = Tinv * x.cast<LD>();
  for (Eigen::Index i = 0; i < y.size(); ++i) y(i) *= std::exp(-lambda(i) * s);
  const VectorLD z = T * y;
  return 0.5L * std::log(z.dot(P * z));
}

Case paper_oscillator() {
  // Paper, section "Numerical Example": G_d = diag(2, 1), P = X^{-1}, X = [[1, -2], [-2, 5.5]].
  Case c{"PaperOscillator", mat2(2, 0, 0, 1), mat2(1, -2, -2, 5.5).inverse(), {}};
  const MatrixLD P = c.P.cast<LD>();
  c.log_norm_ld = [P](LD s, const Vector& x) {
    VectorLD z(2);
    z << x(0) * std::exp(-2 * s), x(1) * std::exp(-s);
    return 0.5L * std::log(z.dot(P * z));
  };
  return c;
}

Case diagonal_identity() {
  Case c{"DiagonalIdentityP", mat2(2, 0, 0, 1), Matrix::Identity(2, 2), {}};
  c.log_norm_ld = [](LD s, const Vector& x) {
    const LD a = x(0) * std::exp(-2 * s), b = x(1) * std::exp(-s);
    return 0.5L * std::log(a * a + b * b);
  };
  return c;
}

Case similarity3() {
  // G = T diag(3, 2, 1) T^{-1}: non-trivial eigenbasis; P from a Lyapunov equation with a
  // non-diagonal right-hand side, so that P_eig = V^T P V is full.
  const Matrix T = basis3();
  const Vector lambda = Eigen::Vector3d(3.0, 2.0, 1.0);
  const Matrix G = T * lambda.asDiagonal() * T.inverse();
  Matrix Q(3, 3);
  Q << 2.0, 0.5, 0.2, 0.5, 1.0, -0.3, 0.2, -0.3, 1.5;
  Case c{"Similarity3", G, lyapunov_weight(G, Q), {}};
  const MatrixLD TL = T.cast<LD>(), PL = c.P.cast<LD>();
  const VectorLD lL = lambda.cast<LD>();
  c.log_norm_ld = [TL, lL, PL](LD s, const Vector& x) {
    return log_norm_eigenbasis_ld(TL, lL, PL, s, x);
  };
  return c;
}

Case non_integer3() {
  // As similarity3, with a spectrum that is not an integer multiple of its minimum, so the fast
  // path takes one exponential per eigenvalue.
  const Matrix T = basis3();
  const Vector lambda = Eigen::Vector3d(2.5, 1.3, 0.7);
  const Matrix G = T * lambda.asDiagonal() * T.inverse();
  Matrix Q(3, 3);
  Q << 1.0, 0.3, -0.2, 0.3, 2.0, 0.4, -0.2, 0.4, 1.2;
  Case c{"NonInteger3", G, lyapunov_weight(G, Q), {}};
  const MatrixLD TL = T.cast<LD>(), PL = c.P.cast<LD>();
  const VectorLD lL = lambda.cast<LD>();
  c.log_norm_ld = [TL, lL, PL](LD s, const Vector& x) {
    return log_norm_eigenbasis_ld(TL, lL, PL, s, x);
  };
  return c;
}

Case chain4() {
  // G_d = diag(4, 3, 2, 1), the dilation of a chain of four integrators; P from a Lyapunov
  // equation with Q_ij = 0.5^{|i-j|} (full P). n = 4 is the largest compile-time size.
  const Vector lambda = Eigen::Vector4d(4.0, 3.0, 2.0, 1.0);
  const Matrix G = lambda.asDiagonal();
  Matrix Q(4, 4);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) Q(i, j) = std::pow(0.5, std::abs(i - j));
  Case c{"Chain4", G, lyapunov_weight(G, Q), {}};
  const MatrixLD TL = MatrixLD::Identity(4, 4), PL = c.P.cast<LD>();
  const VectorLD lL = lambda.cast<LD>();
  c.log_norm_ld = [TL, lL, PL](LD s, const Vector& x) {
    return log_norm_eigenbasis_ld(TL, lL, PL, s, x);
  };
  return c;
}

Case design_like5_case() {
  // Block upper triangular with blocks 1*I_2, 2*I_2, 3*I_1 (the kind of generator ptsim::design
  // produces for a two-input chain): repeated eigenvalues, diagonalisable, n = 5 exercises the
  // run-time-size code path.
  Matrix T = Matrix::Zero(5, 5);
  T.diagonal() << 1, 1, 2, 2, 3;
  T(0, 2) = 0.7;
  T(1, 3) = -0.4;
  T(1, 2) = 0.3;
  T(0, 4) = 1.3;
  T(2, 4) = 0.2;
  T(3, 4) = 0.5;
  Matrix R(5, 5);
  R << 0.9, -0.1, 0.2, 0.0, 0.3,  //
      0.1, 1.1, 0.0, -0.2, 0.1,   //
      -0.3, 0.2, 1.0, 0.1, 0.0,   //
      0.0, 0.1, -0.2, 0.8, 0.2,   //
      0.2, 0.0, 0.1, 0.3, 1.2;
  // Built in long double; the test uses its rounding to double, the reference its long-double
  // eigendecomposition (Eigen's EigenSolver at 64-bit precision, ~1e-18).
  const MatrixLD G_ld = R.cast<LD>() * T.cast<LD>() * R.cast<LD>().inverse();
  const Matrix G = G_ld.cast<double>();
  Case c{"DesignLike5", G, lyapunov_weight(G, Matrix::Identity(5, 5)), {}};
  Eigen::EigenSolver<MatrixLD> es(G.cast<LD>());
  const MatrixLD V = es.eigenvectors().real();
  const VectorLD lambda = es.eigenvalues().real();
  const MatrixLD PL = c.P.cast<LD>();
  c.log_norm_ld = [V, lambda, PL](LD s, const Vector& x) {
    return log_norm_eigenbasis_ld(V, lambda, PL, s, x);
  };
  return c;
}

Case jordan() {
  // Defective generator: general path. P = I is monotone: P G + G^T P = [[2, 1], [1, 2]] > 0.
  Case c{"JordanGeneralPath", mat2(1, 1, 0, 1), Matrix::Identity(2, 2), {}};
  c.log_norm_ld = [](LD s, const Vector& x) {
    // exp(-s J) = e^{-s} [[1, -s], [0, 1]].
    const LD a = x(0) - s * x(1), b = x(1);
    return -s + 0.5L * std::log(a * a + b * b);
  };
  return c;
}

Case rotation() {
  // Complex spectrum 1 +- 2i: general path; P G + G^T P = 2 I; ||x||_d = ||x||.
  Case c{"ComplexGeneralPath", mat2(1, -2, 2, 1), Matrix::Identity(2, 2), {}};
  c.log_norm_ld = [](LD s, const Vector& x) {
    return -s + 0.5L * std::log(static_cast<LD>(x(0)) * x(0) + static_cast<LD>(x(1)) * x(1));
  };
  return c;
}

Case scalar() {
  // n = 1: G = 2, P = 3: ||x||_d = (sqrt(3)|x|)^{1/2}.
  Case c{"Scalar", Matrix::Constant(1, 1, 2.0), Matrix::Constant(1, 1, 3.0), {}};
  c.log_norm_ld = [](LD s, const Vector& x) {
    return -2 * s + 0.5L * std::log(3.0L * x(0) * x(0));
  };
  return c;
}

// Root of a decreasing function by bisection (the independent reference): expands [-1, 1] until
// it brackets the root, then halves until the bracket is at the resolution of the number type.
template <class T, class F>
T bisection_root(F f) {
  T lo = -1, hi = 1;
  while (f(lo) < 0) lo *= 2;
  while (f(hi) > 0) hi *= 2;
  for (int it = 0; it < 400; ++it) {
    const T mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    (f(mid) > 0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// s_x by long-double bisection on the closed form.
double reference_log_norm_ld(const Case& c, const Vector& x) {
  return static_cast<double>(bisection_root<LD>([&](LD s) { return c.log_norm_ld(s, x); }));
}

// s_x by double bisection on ||d(-s)x|| with d(-s) = Eigen's matrix exponential (the definition).
double reference_log_norm_expm(const Matrix& G, const Matrix& P, const Vector& x) {
  return bisection_root<double>([&](double s) {
    const Vector z = (-s * G).exp() * x;
    return 0.5 * std::log(z.dot(P * z));
  });
}

double weighted_norm(const Matrix& P, const Vector& x) { return std::sqrt(x.dot(P * x)); }

// Test points with ||x|| over six decades and all directions (fixed seed: reproducible).
std::vector<Vector> sample_points(Eigen::Index n, int count, unsigned seed = 7) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> decade(-3.0, 3.0);
  std::vector<Vector> xs;
  for (int k = 0; k < count; ++k) {
    Vector x(n);
    for (Eigen::Index i = 0; i < n; ++i) x(i) = normal(gen);
    xs.push_back(x * std::pow(10.0, decade(gen)) / x.norm());
  }
  return xs;
}

class HomogeneousNormCase : public ::testing::TestWithParam<Case> {};

TEST_P(HomogeneousNormCase, ConstructsAndIsMonotone) {
  const Case& c = GetParam();
  const Dilation d(c.G);
  ASSERT_TRUE(d.is_monotone(c.P)) << c.name;  // eq. mon_d_P
  const HomogeneousNorm norm(d, c.P);
  EXPECT_EQ(norm.dilation().dimension(), c.G.rows());
}

TEST_P(HomogeneousNormCase, AgreesWithBisectionOnMatrixExponential) {
  const Case& c = GetParam();
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  for (const Vector& x : sample_points(c.G.rows(), 25)) {
    const NormResult r = norm.evaluate(x);
    ASSERT_TRUE(r.converged) << c.name;
    const double ref = reference_log_norm_expm(c.G, c.P, x);
    // Both sides solve ln||d(-s)x|| = 0 with f evaluated to a few eps * kappa (kappa ~ 10: the
    // conditioning of the quadratic form in the eigenbasis and of the Pade exponential); the
    // root moves by that / alpha (alpha >= 0.35 here): <= 1e-14. Newton stops at |ds| <= 1e-14 and
    // the bisection at one ulp. 1e-12 on s_x (= relative error of ||x||_d) has a 50x margin.
    EXPECT_NEAR(r.log_value, ref, 1e-12) << c.name << " x = " << x.transpose();
    EXPECT_NEAR(r.value, std::exp(ref), 1e-12 * std::exp(ref));
  }
}

TEST_P(HomogeneousNormCase, AgreesWithLongDoubleClosedForm) {
  const Case& c = GetParam();
  if (!c.log_norm_ld) GTEST_SKIP() << "no closed form for " << c.name;
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  for (const Vector& x : sample_points(c.G.rows(), 25, 11)) {
    const NormResult r = norm.evaluate(x);
    ASSERT_TRUE(r.converged);
    // The long-double reference is exact to ~1e-18; the double computation is accurate to a
    // few eps * kappa / alpha (see above) plus the 1e-14 stopping tolerance: bound 1e-12.
    EXPECT_NEAR(r.log_value, reference_log_norm_ld(c, x), 1e-12) << c.name;
  }
}

TEST_P(HomogeneousNormCase, Homogeneity) {
  // ||d(t)x||_d = e^t ||x||_d, i.e. ln||d(t)x||_d = t + ln||x||_d.
  const Case& c = GetParam();
  const Dilation d(c.G);
  const HomogeneousNorm norm(d, c.P);
  Vector y(c.G.rows());
  for (const Vector& x : sample_points(c.G.rows(), 10, 3))
    for (double t : {-2.0, -0.5, 0.5, 2.0}) {
      d.apply(t, x, y);
      const NormResult rx = norm.evaluate(x), ry = norm.evaluate(y);
      ASSERT_TRUE(rx.converged && ry.converged);
      // Forming d(t)x in double costs its weakest eigen-components a relative error up to
      // ~ cond(V) n eps e^{|t| (lambda_max - lambda_min)} when V mixes them with components
      // e^{|t| gap} larger: cond(V) <= 4.1, gap <= 2 where V != I, so <= 4 * 5 * 2.2e-16 * e^4
      // ~ 2.4e-13 (measured up to 1.2e-14 at |t| = 2, 2.8e-13 at |t| = 3). That moves s by at
      // most that / alpha (alpha >= 0.35); each norm adds its 1e-14 tolerance: bound 1e-12.
      EXPECT_NEAR(ry.log_value, t + rx.log_value, 1e-12) << c.name << " t = " << t;
    }
}

TEST_P(HomogeneousNormCase, UnitSphereEquivalences) {
  // ||x||_d = 1 <=> ||x|| = 1, ||x||_d < 1 <=> ||x|| < 1, ||x||_d > 1 <=> ||x|| > 1.
  const Case& c = GetParam();
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  for (const Vector& x0 : sample_points(c.G.rows(), 20, 5)) {
    const Vector x = x0 / weighted_norm(c.P, x0);
    const NormResult on = norm.evaluate(x);
    ASSERT_TRUE(on.converged);
    // ||x|| = 1 up to a few eps, so s_x = O(eps / alpha); plus the 1e-14 stopping tolerance.
    EXPECT_NEAR(on.log_value, 0.0, 2e-14) << c.name;
    for (double scale : {0.5, 1.0 - 1e-9, 1.0 + 1e-9, 2.0}) {  // never exactly 1
      const NormResult r = norm.evaluate(scale * x);
      // 1 +- 1e-9 is far above the 1e-14 resolution, so the strict inequalities are decidable.
      if (scale < 1) {
        EXPECT_LT(r.value, 1.0) << c.name << " scale " << scale;
      } else {
        EXPECT_GT(r.value, 1.0) << c.name << " scale " << scale;
      }
    }
  }
}

TEST_P(HomogeneousNormCase, WarmStartGivesSameValueInFewerIterations) {
  const Case& c = GetParam();
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  int cold_total = 0, warm_total = 0;
  for (const Vector& x : sample_points(c.G.rows(), 20, 9)) {
    const NormResult cold = norm.evaluate(x);
    const NormResult exact = norm.evaluate(x, cold.log_value);
    const NormResult nearby = norm.evaluate(x, cold.log_value + 1e-3);
    ASSERT_TRUE(cold.converged && exact.converged && nearby.converged);
    // From the root itself the first Newton step is at rounding level (< 1e-14): one iteration.
    EXPECT_EQ(exact.iterations, 1) << c.name;
    // Same root; each solve is accurate to its 1e-14 stopping tolerance (plus rounding of f).
    EXPECT_NEAR(exact.log_value, cold.log_value, 4e-14);
    EXPECT_NEAR(nearby.log_value, cold.log_value, 4e-14);
    cold_total += cold.iterations;
    warm_total += nearby.iterations;
  }
  const auto rates = Dilation(c.G).monotonicity_rates(c.P);
  if (rates.beta > rates.alpha * (1 + 1e-3)) {
    EXPECT_LT(warm_total, cold_total) << c.name;
  } else {
    // alpha = beta (G_d = k I on the P-sphere, or a rotation with P = I): the bracket is the
    // point ln||x||/alpha, its midpoint (the cold start) is already the root, and a guess 1e-3
    // off is clipped to within 1e-6 of it. Nothing to gain, but nothing lost beyond one step.
    EXPECT_LE(warm_total, cold_total + 20) << c.name;
  }
  // A guess 1e-3 off converges quadratically: 1e-3 -> 1e-6 -> 1e-12 -> stop, i.e. <= 4 per call.
  EXPECT_LE(warm_total, 4 * 20) << c.name;
}

TEST_P(HomogeneousNormCase, AnyFiniteWarmStartIsSafe) {
  // The bracket is built around the guess from f(guess), so even absurd guesses converge to the
  // same root (in more iterations).
  const Case& c = GetParam();
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  for (const Vector& x : sample_points(c.G.rows(), 5, 37)) {
    const NormResult cold = norm.evaluate(x);
    for (double guess : {-1e6, -40.0, 40.0, 1e6}) {
      const NormResult r = norm.evaluate(x, guess);
      ASSERT_TRUE(r.converged) << c.name << " guess " << guess;
      // Two converged solves of the same equation: each within 1e-14 plus rounding of f.
      EXPECT_NEAR(r.log_value, cold.log_value, 4e-14) << c.name << " guess " << guess;
    }
  }
}

TEST_P(HomogeneousNormCase, ZeroVector) {
  const Case& c = GetParam();
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  const Vector zero = Vector::Zero(c.G.rows());
  const NormResult r = norm.evaluate(zero);
  EXPECT_EQ(r.value, 0.0);
  EXPECT_EQ(r.log_value, -std::numeric_limits<double>::infinity());
  EXPECT_EQ(r.iterations, 0);
  EXPECT_TRUE(r.converged);
  // pi(0) and the gradient at 0 are undefined: NaN, never a silent 0.
  Vector out(c.G.rows());
  EXPECT_EQ(norm.projection(zero, out).value, 0.0);
  EXPECT_TRUE(out.array().isNaN().all());
  EXPECT_EQ(norm.gradient(zero, out).value, 0.0);
  EXPECT_TRUE(out.array().isNaN().all());
}

TEST_P(HomogeneousNormCase, ExtremeMagnitudes) {
  const Case& c = GetParam();
  const Dilation d(c.G);
  const HomogeneousNorm norm(d, c.P);
  Vector xt(c.G.rows());
  for (const Vector& x0 : sample_points(c.G.rows(), 5, 13)) {
    const Vector u = x0 / x0.norm();
    for (double mag : {1e-300, 1e-150, 1e150, 1e300}) {
      const Vector x = mag * u;
      const NormResult r = norm.evaluate(x);
      ASSERT_TRUE(r.converged) << c.name << " |x| = " << mag;
      EXPECT_TRUE(std::isfinite(r.log_value));
      // ||x||_d itself is representable when |s_x| < 709 (always for eigenvalues >= 1); for
      // NonInteger3 (lambda_min = 0.7) ||1e300 u||_d ~ 1e300^{1/0.7} is not, and value is inf
      // as documented, while log_value stays exact.
      if (std::abs(r.log_value) < 709) {
        EXPECT_TRUE(std::isfinite(r.value) && r.value > 0) << c.name << " |x| = " << mag;
      } else {
        EXPECT_EQ(r.value, r.log_value > 0 ? std::numeric_limits<double>::infinity() : 0.0);
      }
      // Homogeneity at the extreme magnitude: ln||d(t)x||_d = t + ln||x||_d. (t is kept
      // moderate: for |t| ~ |s_x| some entries of d(t)x would leave the double range, so that
      // d(t)x would no longer be represented and the identity could not hold for the stored
      // vector.)
      for (double t : {-2.0, 2.0}) {
        d.apply(t, x, xt);
        const NormResult rt = norm.evaluate(xt);
        ASSERT_TRUE(rt.converged);
        // |s_x| is up to ~1000 (NonInteger3: ln(1e300)/0.7): the 4 ulp(s) floor of the stopping
        // rule is 4.5e-13 there, the rounding of lambda_i s in the exponents ~1e-13, and d(t)x
        // has a relative error ~ cond(V) n eps e^{2 gap}: bound 1e-11 (measured <= 8e-13).
        EXPECT_NEAR(rt.log_value, t + r.log_value, 1e-11) << c.name << " |x| = " << mag;
      }
      if (c.log_norm_ld) {
        // Against the long-double closed form (no overflow there): the same budget without the
        // d(t)x term.
        EXPECT_NEAR(r.log_value, reference_log_norm_ld(c, x), 1e-11)
            << c.name << " |x| = " << mag;
      }
    }
  }
}

// log_upper_bound is the upper end of the bracket [ln||x||/beta, ln||x||/alpha] (ordered by the
// sign of ln||x||) that the paper's monotonicity (eq. mon_d_P) gives; ground truth: the matrix-
// exponential bisection (the definition) for ||x|| over six decades, and the long-double closed
// form at the extreme magnitudes. The bound must never be below s_x (margin 1e-12: the
// references' own accuracy, see AgreesWithBisectionOnMatrixExponential) and is at most the
// bracket's width above it (|ln||x||| (1/alpha - 1/beta), plus the 1e-6 widening).
TEST_P(HomogeneousNormCase, LogUpperBoundIsTheBracketEndAboveTheNorm) {
  const Case& c = GetParam();
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  const auto rates = Dilation(c.G).monotonicity_rates(c.P);
  auto check = [&](const Vector& x, double ref) {
    const double bound = norm.log_upper_bound(x);
    const double f = std::log(weighted_norm(c.P, x / x.cwiseAbs().maxCoeff())) +
                     std::log(x.cwiseAbs().maxCoeff());
    const double width = std::abs(f) * (1 / rates.alpha - 1 / rates.beta);
    EXPECT_GE(bound, ref - 1e-12) << c.name << " x = " << x.transpose();
    EXPECT_LE(bound, ref + width + 1e-6 * std::abs(f / rates.alpha) + 1e-12) << c.name;
  };
  for (const Vector& x : sample_points(c.G.rows(), 25, 17))
    check(x, reference_log_norm_expm(c.G, c.P, x));
  if (c.log_norm_ld)
    for (const Vector& x0 : sample_points(c.G.rows(), 3, 19))
      for (double mag : {1e-300, 1e300}) {
        const Vector x = mag * x0 / x0.norm();
        check(x, reference_log_norm_ld(c, x));
      }
  const Eigen::Index n = c.G.rows();
  EXPECT_EQ(norm.log_upper_bound(Vector::Zero(n)), -std::numeric_limits<double>::infinity());
  Vector bad = Vector::Ones(n);
  bad(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_TRUE(std::isnan(norm.log_upper_bound(bad)));
  EXPECT_THROW(norm.log_upper_bound(Vector::Ones(n + 1)), InputError);
}

TEST_P(HomogeneousNormCase, GradientMatchesFiniteDifferencesAndEulerIdentity) {
  const Case& c = GetParam();
  const Eigen::Index n = c.G.rows();
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  Vector grad(n);
  for (const Vector& x : sample_points(n, 10, 17)) {
    const NormResult r = norm.gradient(x, grad);
    ASSERT_TRUE(r.converged);
    // Euler identity: d/dt ||d(t)x||_d at t = 0 is ||x||_d, i.e. grad . G_d x = ||x||_d. Exact;
    // both sides computed to ~kappa n eps relative: bound 1e-12.
    EXPECT_NEAR(grad.dot(c.G * x), r.value, 1e-12 * r.value) << c.name;
    // Central differences with step h = 1e-6 ||x||: truncation ~ C (h/||x||)^2 relative, where
    // the relative curvature C reaches ~1e3 for the Jordan generator (its d(-s) has polynomial
    // factors in s; measured: the error falls as h^2 from 9e-2 at h/||x|| = 1e-2), i.e. <= 1e-9;
    // the 1e-14 accuracy of each norm value divided by h/||x|| gives <= 1e-8. 1e-6 relative to
    // ||grad|| bounds both with margin, and is far below the O(1) error of a wrong formula.
    const double h = 1e-6 * x.norm();
    Vector fd(n);
    for (Eigen::Index i = 0; i < n; ++i) {
      Vector xp = x, xm = x;
      xp(i) += h;
      xm(i) -= h;
      fd(i) = (norm.evaluate(xp).value - norm.evaluate(xm).value) / (2 * h);
    }
    EXPECT_LT((grad - fd).norm(), 1e-6 * grad.norm()) << c.name << " x = " << x.transpose();
  }
}

TEST_P(HomogeneousNormCase, ProjectionLiesOnUnitSphere) {
  const Case& c = GetParam();
  const Eigen::Index n = c.G.rows();
  const Dilation d(c.G);
  const HomogeneousNorm norm(d, c.P);
  Vector p(n), pt(n), ref(n), xt(n);
  for (const Vector& x : sample_points(n, 10, 19)) {
    const NormResult r = norm.projection(x, p);
    ASSERT_TRUE(r.converged);
    // ||pi(x)|| = e^{f(s)} with |s - s_x| <= 1e-14 and |f'| <= beta (<= 4.1 here): 4.1e-14, plus
    // rounding: bound 1e-13.
    EXPECT_NEAR(weighted_norm(c.P, p), 1.0, 1e-13) << c.name;
    // pi(x) = d(-s_x) x (same point as the dilation applied directly, up to rounding).
    d.apply(-r.log_value, x, ref);
    EXPECT_LT((p - ref).norm(), 1e-13 * ref.norm()) << c.name;
    // pi is d-invariant: pi(d(t)x) = pi(x). x' = d(t)x carries ~1e-14 relative error, as does
    // each projection: bound 1e-12.
    d.apply(1.7, x, xt);
    norm.projection(xt, pt);
    EXPECT_LT((pt - p).norm(), 1e-12) << c.name;
  }
}

TEST_P(HomogeneousNormCase, NearUnitStepAgreesWithLongDoubleReference) {
  // log_near_unit against the long-double bisection (root to ~1e-18) at points ratio * theta,
  // theta on the unit sphere (x / ||x||, to rounding): what the polar loop's theta is, off the
  // sphere by the integrator's error (ratio - 1 <= 1e-9), and a point far off it (1e-3).
  const Case& c = GetParam();
  const Eigen::Index n = c.G.rows();
  const Dilation d(c.G);
  const HomogeneousNorm norm(d, c.P);
  const double alpha = d.monotonicity_rates(c.P).alpha;
  constexpr double kLargerBound = 1e-9;
  Vector step_projection(n), full_projection(n);
  for (const Vector& x : sample_points(n, 10, 37)) {
    const Vector theta = x / weighted_norm(c.P, x);
    for (double offset : {0.0, 1e-14, -3e-13, 1e-12, -1e-11}) {
      const Vector y = (1.0 + offset) * theta;
      const double s = norm.log_near_unit(y);
      // Accepted this close to the sphere (the factor 2 ||H||^2 / alpha^3 is <= 1e3 here, so the
      // bound 1e-17 admits |ln||y||| up to 1e-10).
      ASSERT_TRUE(std::isfinite(s)) << c.name << " offset " << offset;
      // Its error: the Newton step's <= kNearUnitError, and the rounding of ln(y^T P y) / 2
      // (n + 2 eps relative in y^T P y) divided by |f'| >= alpha.
      EXPECT_NEAR(s, reference_log_norm_ld(c, y),
                  HomogeneousNorm::kNearUnitError + (n + 2) * kEps / alpha)
          << c.name << " offset " << offset;
    }
    // Far from the sphere the step is refused: the caller solves.
    EXPECT_TRUE(std::isnan(norm.log_near_unit(1.001 * theta))) << c.name;
    EXPECT_TRUE(std::isnan(norm.log_near_unit(0.2 * theta))) << c.name;
    // With the larger bound the graded polar loop may pass (up to
    // PolarClosedLoop::kMaxNearUnitError = 1e-9): off the sphere by 5e-7 and 8e-7 (theta's drift
    // in a disturbed run's tail) the rounding-level bound refuses the step, the larger one takes
    // it (bound <= 1e3 * 6.4e-13) and the result is within that bound (plus rounding) of the root;
    // 1e-3 off it is still refused. Then pi from the step (small_dilation, whose Taylor remainder
    // at |s| <~ 1e-6 is ~1e-18) against the full projection: within the bound's effect
    // |s error| ||G_d|| plus 1e-14.
    for (double offset : {5e-7, -8e-7}) {
      const Vector y = (1.0 + offset) * theta;
      EXPECT_TRUE(std::isnan(norm.log_near_unit(y))) << c.name << " offset " << offset;
      const double s = norm.log_near_unit(y, kLargerBound);
      ASSERT_TRUE(std::isfinite(s)) << c.name << " offset " << offset;
      EXPECT_NEAR(s, reference_log_norm_ld(c, y), kLargerBound + (n + 2) * kEps / alpha)
          << c.name << " offset " << offset;
      norm.small_dilation(s, y, step_projection);
      norm.projection(y, full_projection);
      EXPECT_LT((step_projection - full_projection).norm(),
                (kLargerBound + (n + 2) * kEps / alpha) * c.G.norm() * y.norm() + 1e-14)
          << c.name << " offset " << offset;
    }
    EXPECT_TRUE(std::isnan(norm.log_near_unit(1.001 * theta, kLargerBound))) << c.name;
  }
  EXPECT_TRUE(std::isnan(norm.log_near_unit(Vector::Zero(n))));
}

TEST_P(HomogeneousNormCase, SmallDilationAgreesWithMatrixExponential) {
  // small_dilation(s, x) = d(-s) x by its Taylor polynomial, against Eigen's matrix exponential
  // of -s G_d (accurate to a few eps for ||s G_d|| << 1): both are rounding-level apart.
  const Case& c = GetParam();
  const Eigen::Index n = c.G.rows();
  const HomogeneousNorm norm(Dilation(c.G), c.P);
  Vector out(n);
  const double g = c.G.norm();
  for (const Vector& x : sample_points(n, 5, 41)) {
    for (double s : {1e-8, -3e-10, 1e-12, 0.0}) {
      norm.small_dilation(s, x, out);
      const Vector ref = (-s * c.G).exp() * x;
      EXPECT_LT((out - ref).norm(), 4 * kEps * (1 + g) * x.norm()) << c.name << " s " << s;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Generators, HomogeneousNormCase,
                         ::testing::Values(paper_oscillator(), diagonal_identity(), similarity3(),
                                           non_integer3(), chain4(), design_like5_case(), jordan(),
                                           rotation(), scalar()),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return info.param.name;
                         });

TEST(HomogeneousNorm, ClosedFormDiagonalGenerator) {
  // G = diag(2, 1), P = I: ||x||_d^2 = (x2^2 + sqrt(x2^4 + 4 x1^2)) / 2.
  const HomogeneousNorm norm(Dilation(mat2(2, 0, 0, 1)), Matrix::Identity(2, 2));
  for (const Vector& x : sample_points(2, 30, 23)) {
    const double x1 = x(0), x2 = x(1);
    const double expected = std::sqrt(0.5 * (x2 * x2 + std::sqrt(x2 * x2 * x2 * x2 + 4 * x1 * x1)));
    // The closed form has no cancellation (a sum of positive terms): a few eps. Newton: 1e-14.
    EXPECT_NEAR(norm.evaluate(x).value, expected, 1e-13 * expected) << x.transpose();
  }
}

TEST(HomogeneousNorm, StandardDilationGivesPowerOfWeightedNorm) {
  // G = k I: d(-s)x = e^{-ks}x, so ||x||_d = ||x||^{1/k}; alpha = beta = k makes the bracket a
  // point (up to its 1e-6 widening).
  Matrix Q(3, 3);
  Q << 2.0, 0.3, 0.1, 0.3, 1.0, -0.2, 0.1, -0.2, 0.7;
  for (double k : {0.5, 1.0, 3.0}) {
    const HomogeneousNorm norm(Dilation(k * Matrix::Identity(3, 3)), Q);
    for (const Vector& x : sample_points(3, 10, 29)) {
      const double expected = std::pow(weighted_norm(Q, x), 1.0 / k);
      // ln of the expected value is accurate to a few eps; the Newton result to 1e-14.
      EXPECT_NEAR(norm.evaluate(x).value, expected, 1e-13 * expected) << "k = " << k;
    }
  }
}

TEST(HomogeneousNorm, PaperOscillatorExample) {
  // Paper, section "Numerical Example": G_d = diag(2, 1), X = [[1, -2], [-2, 5.5]], P = X^{-1};
  // the initial conditions of its figures are x0 = (0.2, 0) and (0.7, 0), and ||x0|| up to 1e5.
  const Matrix G = mat2(2, 0, 0, 1);
  const Matrix P = mat2(1, -2, -2, 5.5).inverse();
  const Dilation d(G);
  ASSERT_TRUE(d.is_monotone(P));  // eq. mon_d_P
  const HomogeneousNorm norm(d, P);
  // On the first axis d(-s)x = e^{-2s}x, so ||(a, 0)||_d = (a sqrt(P_11))^{1/2} exactly.
  for (double a : {0.2, 0.7, 1e5}) {
    Vector x(2);
    x << a, 0.0;
    const double expected = std::sqrt(a * std::sqrt(P(0, 0)));
    const NormResult r = norm.evaluate(x);
    ASSERT_TRUE(r.converged);
    // Closed form to a few eps; Newton to 1e-14.
    EXPECT_NEAR(r.value, expected, 1e-13 * expected) << "a = " << a;
  }
}

TEST(HomogeneousNorm, ConvergesWithinFewIterationsCold) {
  // Not a contract, a regression guard on the safeguarded Newton: far below kMaxIterations.
  const HomogeneousNorm norm(Dilation(mat2(2, 0, 0, 1)), mat2(1, -2, -2, 5.5).inverse());
  for (const Vector& x : sample_points(2, 50, 31)) {
    const NormResult r = norm.evaluate(x);
    EXPECT_TRUE(r.converged);
    EXPECT_LE(r.iterations, 12) << x.transpose();
  }
}

TEST(HomogeneousNorm, SubnormalAndHugeComponents) {
  const HomogeneousNorm norm(Dilation(mat2(2, 0, 0, 1)), mat2(1, -2, -2, 5.5).inverse());
  const Case c = paper_oscillator();
  for (const Vector& x :
       {Vector(Eigen::Vector2d(4e-320, 0.0)), Vector(Eigen::Vector2d(0.0, 1e-310)),
        Vector(Eigen::Vector2d(1e300, -1e-300)), Vector(Eigen::Vector2d(1e-300, 1e300))}) {
    const NormResult r = norm.evaluate(x);
    ASSERT_TRUE(r.converged) << x.transpose();
    // Subnormal inputs carry only a few significant bits themselves, but the reference uses the
    // same (exact) input: |s_x| <= ~740 gives a 4 ulp floor ~4.5e-13 (and the exponents' rounding
    // ~1e-13); bound 1e-11 as above.
    EXPECT_NEAR(r.log_value, reference_log_norm_ld(c, x), 1e-11) << x.transpose();
  }
}

TEST(HomogeneousNorm, NonFiniteStateIsReportedNotThrown) {
  const HomogeneousNorm norm(Dilation(mat2(2, 0, 0, 1)), Matrix::Identity(2, 2));
  const Vector x = Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(), 1.0);
  const NormResult r = norm.evaluate(x);
  EXPECT_FALSE(r.converged);
  EXPECT_TRUE(std::isnan(r.value));
}

TEST(HomogeneousNorm, RejectsInvalidInput) {
  const Dilation d(mat2(2, 0, 0, 1));
  EXPECT_THROW(HomogeneousNorm(d, mat2(1, 2, 2, 1)), InputError);    // indefinite P
  EXPECT_THROW(HomogeneousNorm(d, mat2(1, 0.5, 0, 1)), InputError);  // non-symmetric P
  EXPECT_THROW(HomogeneousNorm(d, Matrix::Identity(3, 3)), InputError);
  // A dilation that is not monotone with respect to P = I (P G + G^T P indefinite).
  try {
    HomogeneousNorm(Dilation(mat2(1, 3, 0, 1)), Matrix::Identity(2, 2));
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not strictly monotone"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("mon_d_P"), std::string::npos) << e.what();
  }
  const HomogeneousNorm norm(d, Matrix::Identity(2, 2));
  EXPECT_THROW(norm.evaluate(Vector::Ones(3)), InputError);
  Vector out(3);
  EXPECT_THROW(norm.projection(Vector::Ones(2), out), InputError);
  EXPECT_THROW(norm.gradient(Vector::Ones(2), out), InputError);
}

TEST(HomogeneousNorm, FastPathDoesNotAllocate) {
  if (!test::allocation_counting_available()) GTEST_SKIP() << "allocation counting unavailable";
  for (const Case& c : {paper_oscillator(), design_like5_case()}) {
    const HomogeneousNorm norm(Dilation(c.G), c.P);
    ASSERT_TRUE(norm.dilation().diagonalizable());
    const Eigen::Index n = c.G.rows();
    const Vector x = Vector::LinSpaced(n, -0.7, 1.3);
    const Vector huge = 1e300 * x;  // exercises the log-domain recomputation as well
    const Vector unit = x / std::sqrt(x.dot(c.P * x));  // log_near_unit's domain
    Vector out(n);
    double sum = 0.0;
    test::start_counting_allocations();
    sum += norm.evaluate(x).value;
    sum += norm.evaluate(x, 0.1).value;
    sum += norm.evaluate(huge).value;
    sum += norm.projection(x, out).value;
    sum += norm.gradient(x, out).value;
    sum += norm.log_near_unit(unit);
    norm.small_dilation(1e-10, x, out);
    const long allocations = test::stop_counting_allocations();
    EXPECT_EQ(allocations, 0) << c.name;
    EXPECT_TRUE(std::isfinite(sum));
  }
}

TEST(HomogeneousNorm, CopiesAreIndependent) {
  // One object per thread: copies must carry their own work space and give identical results.
  const HomogeneousNorm a(Dilation(mat2(2, 0, 0, 1)), mat2(1, -2, -2, 5.5).inverse());
  const HomogeneousNorm b = a;
  const Vector x = Eigen::Vector2d(0.3, -0.8);
  EXPECT_EQ(a.evaluate(x).log_value, b.evaluate(x).log_value);  // same arithmetic, bitwise
}

}  // namespace
}  // namespace ptsim::math
