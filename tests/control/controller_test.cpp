// Tests of the feedback laws on the paper's harmonic-oscillator design (Section "Prescribed-time
// stabilization of the harmonic oscillator in the delay-free case"):
//   A = [0 1; -1 0], B = [0; 1], K0 = (1 0), G_d = diag(2, 1), X = [1 -2; -2 5.5], K = (-5.5 -3),
// in the original coordinates, with K_T = K d(-ln T), P_T = d(-ln T)^T X^{-1} d(-ln T)
// (Theorem thm:PT_hom_control, part 3). Since G_d is diagonal, d(s) = diag(e^{2s}, e^s) in closed
// form: the tests build every dilation from that formula, not from math::Dilation.
//
// Independent ground truths used:
//  - the proof of Theorem thm:PT_hom_control: along x' = A x + B u_pt, d/dt ||x/||x0|| ||_d = -1/T,
//    a consequence of the LMI equality (eq. LMI_Rn) that the controller never uses;
//  - closed-form values: u at ||x/c||_d = 1 is (K0 + K_T) x; the tv gain at t = T/2 is
//    K0 + K_T diag(4, 2); the Filippov shape S = K X K^T = 13.75 by hand;
//  - invariances: pi(d(s) z) = pi(z) (homogeneity of the projection);
//  - a separate math::HomogeneousNorm instance for the norms the controller reports.

#include "control/controller.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ptsim::control {
namespace {

using ::testing::HasSubstr;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Oscillator {
  Matrix A{2, 2}, B{2, 1}, K0{1, 2}, Gd{2, 2}, X{2, 2}, K{1, 2};
  Oscillator() {
    A << 0, 1, -1, 0;
    B << 0, 1;
    K0 << 1, 0;
    Gd << 2, 0, 0, 1;
    X << 1, -2, -2, 5.5;
    K << -5.5, -3;
  }
  // d(s) = exp(s G_d) = diag(e^{2s}, e^s).
  static Matrix d(double s) {
    Matrix D = Matrix::Zero(2, 2);
    D(0, 0) = std::exp(2 * s);
    D(1, 1) = std::exp(s);
    return D;
  }
  FeedbackGains gains(double T = 1.0) const {
    const Matrix D = d(-std::log(T));
    FeedbackGains g;
    g.K0 = K0;
    g.KT = K * D;
    g.PT = D.transpose() * X.inverse() * D;
    g.Gd = Gd;
    g.T = T;
    return g;
  }
};

// A law and the workspace of one run, as a simulator pairs them: the tests below follow one run
// of a law each (law->reset(x0), law->control(...)) and read what the run's workspace holds.
struct LawRun {
  std::shared_ptr<const Controller> law;
  ControllerWorkspace ws;
  ControllerKind kind() const { return law->kind(); }
  Eigen::Index input_dimension() const { return law->input_dimension(); }
  void reset(const Vector& x0) { law->reset(x0, ws); }
  void control(double t, const Vector& x, Eigen::Ref<Vector> u) { law->control(t, x, u, ws); }
  FilippovSet filippov_set() const { return law->filippov_set(ws); }
  int switch_surface_count() const { return law->switch_surface_count(); }
  void switch_surfaces(double t, const Vector& x, double* g) { law->switch_surfaces(t, x, ws, g); }
  double last_normalized_norm() const { return ws.normalized_norm; }
  LawRun* operator->() { return this; }
};

LawRun make(ControllerKind kind, const FeedbackGains& g, double freeze = 1e-6) {
  ControllerOptions o;
  o.kind = kind;
  o.tv_freeze_fraction = freeze;
  LawRun run{make_controller(o, g), {}};
  run.ws = run.law->make_workspace();
  return run;
}

double weighted_norm(const Matrix& P, const Vector& x) { return std::sqrt(x.dot(P * x)); }

Vector vec2(double a, double b) {
  Vector v(2);
  v << a, b;
  return v;
}

Vector control_at(LawRun& c, const Vector& x, double t = 0.0) {
  Vector u(c.input_dimension());
  c.control(t, x, u);
  return u;
}

// Points with a given weighted norm ||x|| = rho, in random directions (fixed seed).
std::vector<Vector> points_with_norm(const Matrix& P, double rho, int count, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> n01;
  std::vector<Vector> pts;
  for (int i = 0; i < count; ++i) {
    Vector x = vec2(n01(gen), n01(gen));
    pts.push_back(x * (rho / weighted_norm(P, x)));
  }
  return pts;
}

TEST(ControllerKind, NamesRoundTripAndUnknownNameListsTheValidOnes) {
  for (auto k : {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt, ControllerKind::lin,
                 ControllerKind::tv, ControllerKind::linear})
    EXPECT_EQ(parse_controller_kind(to_string(k)), k);
  try {
    parse_controller_kind("hom");
    FAIL() << "no exception";
  } catch (const math::InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("\"hom\""));
    EXPECT_THAT(e.what(), HasSubstr("pt, ct, fxt, lin, tv, linear"));
  }
}

// At x = x0, ||x0 / ||x0|| ||_d = 1 (||x0/||x0|| || = 1 and d(0) = I), so pi(x0/c) = x0/c and
// u_pt(x0) = (K0 + K_T) x0. The norm is accurate to 1e-14 relative, so s = ln r ~ 1e-14 and
// d(-s) = I - s G_d + ... moves pi by ~2e-14: a tolerance of 1e-12 ||K_T|| ||x0|| covers it.
TEST(HomogeneousLaws, AtTheInitialStateEqualTheLinearLaw) {
  const Oscillator osc;
  for (double T : {1.0, 0.3}) {
    const FeedbackGains g = osc.gains(T);
    auto pt = make(ControllerKind::pt, g);
    for (const Vector& x0 : {vec2(0.2, 0), vec2(0.7, 0), vec2(-3, 40), vec2(1e5, -2e4)}) {
      pt->reset(x0);
      const Vector u = control_at(pt, x0);
      const Vector u_lin = (g.K0 + g.KT) * x0;
      EXPECT_NEAR(u(0), u_lin(0), 1e-12 * g.KT.norm() * x0.norm()) << "x0 = " << x0.transpose();
      EXPECT_NEAR(pt->last_normalized_norm(), 1.0, 1e-13);
    }
  }
}

// u_ct = u_lin whenever ||x|| >= ||x0|| (the text after eq. PT_hom_control_robust): there
// min{1, ||x/c||_d} = 1. Same product (K0 + K_T) x as the reference, so agreement to a few ulp.
TEST(HomogeneousLaws, CtEqualsLinearOutsideTheInitialBall) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  auto ct = make(ControllerKind::ct, g);
  const Vector x0 = vec2(0.7, 0.1);
  ct->reset(x0);
  const double c = weighted_norm(g.PT, x0);
  for (double factor : {1.0 + 1e-12, 1.5, 10.0, 1e6})
    for (const Vector& x : points_with_norm(g.PT, factor * c, 20, 3)) {
      const Vector u = control_at(ct, x);
      const Vector u_lin = (g.K0 + g.KT) * x;
      EXPECT_NEAR(u(0), u_lin(0), 4e-16 * (g.K0 + g.KT).norm() * x.norm());
      EXPECT_GE(ct->last_normalized_norm(), 1.0);
    }
  // Inside the ball ct is pt: the same computation, but from different Newton warm starts (the
  // two objects have different histories), so equal to the norm's 1e-14 relative accuracy times
  // the dilation factor d(-ln r) <= 4 at r = 0.5: 1e-13 relative.
  auto pt = make(ControllerKind::pt, g);
  pt->reset(x0);
  for (const Vector& x : points_with_norm(g.PT, 0.5 * c, 20, 4)) {
    const double u_pt = control_at(pt, x)(0);
    EXPECT_NEAR(control_at(ct, x)(0), u_pt, 1e-13 * std::abs(u_pt));
  }
}

// Homogeneity: pi(d(s) z) = pi(z), hence u_pt(d(s) x) - K0 d(s) x = u_pt(x) - K0 x for a fixed x0.
// Both sides are c K_T pi, of size ~c ||K_T||; the left side is a difference whose terms reach
// |K0 d(s) x| ~ e^{2s} |x|, so the tolerance is 1e-12 (c ||K_T|| + |K0 d(s) x|): the norm's 1e-14
// relative accuracy times the condition of pi (~ the spread of G_d's eigenvalues) plus rounding of
// the difference.
TEST(HomogeneousLaws, ProjectionIsInvariantAlongDilationOrbits) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  auto pt = make(ControllerKind::pt, g);
  const Vector x0 = vec2(0.7, -0.3);
  pt->reset(x0);
  const double c = weighted_norm(g.PT, x0);
  for (const Vector& x : points_with_norm(g.PT, 0.4 * c, 10, 5)) {
    const Vector base = control_at(pt, x) - g.K0 * x;
    for (double s : {-3.0, -0.5, 0.7, 2.5}) {
      const Vector xs = Oscillator::d(s) * x;
      const Vector k0x = g.K0 * xs;
      const Vector moved = control_at(pt, xs) - k0x;
      EXPECT_NEAR(moved(0), base(0), 1e-12 * (c * g.KT.norm() + std::abs(k0x(0))))
          << "s = " << s;
    }
  }
}

// The key identity of the proof of Theorem thm:PT_hom_control: along x' = A x + B u_pt(x),
//   d/dt ||x / c||_d = grad||.||_d (x/c) . (x'/c) = -1/T,   c = ||x0||,
// for every x with 0 < ||x/c||_d <= 1. It holds because of the LMI equality, which the controller
// does not use: an independent check of the law, the T-scaling of K_T and P_T, and the norm.
// The points have r = ||x/c||_d log-uniform in [e^-30, 1], where the gain d(-ln r) of the law
// reaches e^60. Tolerance 1e-10 (relative to 1/T): every quantity is formed in normalised form
// (pi(x/c) has ||pi|| = 1, the gradient is evaluated at x/c), so the error is the norm's 1e-14
// relative accuracy times the conditioning of the gradient formula, which divides by
// z^T P G_d z >= alpha (~cond(P_T) ~ 1e2): ~1e-12 worst case; the observed error over 2000 random
// points is <= 1.3e-14. 1e-10 keeps a margin and is still far below the effect of any wrong
// gain (an error in K_T or P_T changes the rate by O(1)).
TEST(HomogeneousLaws, NormDecaysAtExactlyOneOverT) {
  const Oscillator osc;
  for (double T : {1.0, 2.0, 0.25}) {
    const FeedbackGains g = osc.gains(T);
    const math::HomogeneousNorm norm(math::Dilation(g.Gd), g.PT);
    for (ControllerKind kind : {ControllerKind::pt, ControllerKind::ct}) {
      auto law = make(kind, g);
      for (const Vector& x0 : {vec2(0.2, 0), vec2(0.7, 0), vec2(-50, 300)}) {
        law->reset(x0);
        const double c = weighted_norm(g.PT, x0);
        std::mt19937 gen(17);
        std::uniform_real_distribution<double> log_r(-30.0, 0.0);
        for (const Vector& dir : points_with_norm(g.PT, 1.0, 25, 7)) {
          // A point with ||x/c||_d = r exactly: x = c d(ln r) dir, ||dir|| = 1.
          const double r = std::exp(log_r(gen));
          const Vector x = c * (Oscillator::d(std::log(r)) * dir);
          const Vector u = control_at(law, x);
          const Vector dx = osc.A * x + osc.B * u;
          // Sized from x, not a literal 2: GCC 12 otherwise propagates the size into Eigen's
          // vectorised loops and emits a bogus -Warray-bounds.
          Vector grad(x.size());
          norm.gradient(x / c, grad);
          EXPECT_NEAR(grad.dot(dx / c), -1.0 / T, 1e-10 / T)
              << to_string(kind) << ", T = " << T << ", r = " << r;
          EXPECT_NEAR(law->last_normalized_norm(), r, 1e-13 * r);
        }
      }
    }
  }
}

// Outside the ball (ct = u_lin): ||x|| = sqrt(x^T P_T x) is a Lyapunov function of the linear
// loop (proof of Theorem thm:PT_hom_control_robust; from eq. LMI_Rn, P M + M^T P =
// -P (G_d X + X G_d^T) P < 0 for M = A0 + B K, T = 1). Sign check of d/dt x^T P_T x = 2 x^T P_T x'.
// (||x/c||_d itself need not decrease there: its level sets differ from those of ||.|| off the
// unit sphere.)
TEST(HomogeneousLaws, CtDecreasesTheWeightedNormOutsideTheBall) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  auto ct = make(ControllerKind::ct, g);
  const Vector x0 = vec2(0.3, 0.3);
  ct->reset(x0);
  const double c = weighted_norm(g.PT, x0);
  for (const Vector& x : points_with_norm(g.PT, 3 * c, 25, 9)) {
    const Vector dx = osc.A * x + osc.B * control_at(ct, x);
    EXPECT_LT(x.dot(g.PT * dx), 0.0);
  }
}

// fxt: c = max{||x0||, 1} (eq. FxT_hom_control). For ||x0|| >= 1 it is ct (the same
// computation: bitwise equal); for ||x0|| < 1 (including x0 = 0, where max{0, 1} = 1 makes the
// formula well defined and it is used as written) it is K0 x + K_T pi(x) when ||x||_d < 1, i.e.
// u = K0 x + K_T d(-ln||x||_d) x with c = 1, compared with an independent norm. Tolerance
// 1e-13 (1 + |u|): K_T d(-ln r) x = c K_T pi with ||pi|| = 1, and a relative error delta = 1e-14
// of r moves pi by <= ||G_d|| delta = 2e-14, so |Delta u| <= ||K_T P_T^{-1/2}|| 2e-14 ~ 7e-14
// for both the law and the reference (same calling order: fxt and ct are also warm-started
// alike, hence the bitwise equality above).
TEST(HomogeneousLaws, FxtUsesMaxOfInitialNormAndOne) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  auto fxt = make(ControllerKind::fxt, g);
  auto ct = make(ControllerKind::ct, g);
  const Vector big = vec2(3.0, -1.0);
  ASSERT_GE(weighted_norm(g.PT, big), 1.0);
  fxt->reset(big);
  ct->reset(big);
  for (double rho : {0.1, 0.5, 2.0, 10.0})
    for (const Vector& x : points_with_norm(g.PT, rho, 10, 11))
      EXPECT_EQ(control_at(fxt, x)(0), control_at(ct, x)(0));

  const math::HomogeneousNorm norm(math::Dilation(g.Gd), g.PT);
  for (const Vector& small : {vec2(0.2, 0.0), Vector(Vector::Zero(2))}) {
    ASSERT_LT(weighted_norm(g.PT, small), 1.0);
    fxt->reset(small);
    for (double rho : {0.05, 0.3, 0.9, 1.5})
      for (const Vector& x : points_with_norm(g.PT, rho, 10, 12)) {
        const double r = norm.evaluate(x).value;
        const Vector expected =
            r >= 1.0 ? Vector((g.K0 + g.KT) * x)
                     : Vector(g.K0 * x + g.KT * (Oscillator::d(-std::log(r)) * x));
        const Vector u = control_at(fxt, x);
        EXPECT_NEAR(u(0), expected(0), 1e-13 * (1 + std::abs(expected(0))));
        EXPECT_NEAR(fxt->last_normalized_norm(), r, 1e-14 * r);
      }
    EXPECT_DOUBLE_EQ(fxt->filippov_set().radius, 1.0);
  }
}

TEST(HomogeneousLaws, ZeroInitialStateGivesThePapersLaws) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  auto pt = make(ControllerKind::pt, g);
  auto ct = make(ControllerKind::ct, g);
  pt->reset(Vector::Zero(2));
  ct->reset(Vector::Zero(2));
  const Vector x = vec2(0.3, -0.8);
  // Same products as the references: equal to rounding of a 2-term dot product.
  EXPECT_NEAR(control_at(pt, x)(0), (g.K0 * x)(0), 1e-16);
  EXPECT_NEAR(control_at(ct, x)(0), ((g.K0 + g.KT) * x)(0), 1e-15);
  EXPECT_TRUE(std::isnan(ct->last_normalized_norm()));
  EXPECT_EQ(pt->filippov_set().radius, 0.0);
  EXPECT_EQ(ct->filippov_set().radius, 0.0);
  // ct with x0 = 0 has no switch: its surface is a positive constant.
  double gval = kNaN;
  ct->switch_surfaces(0.0, x, &gval);
  EXPECT_GT(gval, 0.0);
}

TEST(HomogeneousLaws, OriginGivesZeroControl) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  for (ControllerKind kind : {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt}) {
    auto law = make(kind, g);
    law->reset(vec2(0.7, 0.0));
    const Vector u = control_at(law, Vector::Zero(2));
    EXPECT_EQ(u(0), 0.0) << to_string(kind);
    EXPECT_EQ(law->last_normalized_norm(), 0.0);
  }
}

// The Filippov set (eq. Filippov_regularization) U0 = { c K_T v : v^T P_T v <= 1 } is the
// interval |u| <= c sqrt(S), S = K_T P_T^{-1} K_T^T = K X K^T = 13.75 for T = 1 (by hand:
// K X = (0.5, -5.5), (0.5, -5.5).(-5.5, -3) = 13.75). The images of the sphere v^T P_T v = 1
// must have margin c^2 - u^2 / 13.75 >= 0 (to rounding: 1e-12 c^2 covers the ~1e-15 relative
// error of a 2x2 solve with cond(X) ~ 30) and come arbitrarily close to the end points.
TEST(FilippovSet, HomogeneousLawsHaveTheEllipsoidOfTheTheorem) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  auto ct = make(ControllerKind::ct, g);
  const Vector x0 = vec2(0.7, 0.0);
  ct->reset(x0);
  const FilippovSet U0 = ct->filippov_set();
  const double c = weighted_norm(g.PT, x0);
  EXPECT_NEAR(U0.radius, c, 1e-15 * c);
  ASSERT_EQ(U0.S_inv.rows(), 1);
  EXPECT_NEAR(U0.S_inv(0, 0), 1.0 / 13.75, 1e-14);  // cond(X) ~ 30: inverse to ~1e-14

  double max_u = 0;
  for (const Vector& v : points_with_norm(g.PT, 1.0, 200, 13)) {
    const Vector u = c * (g.KT * v);
    EXPECT_NEAR(U0.margin(u), c * c - u(0) * u(0) / 13.75, 1e-12 * c * c);
    EXPECT_GE(U0.margin(u), -1e-12 * c * c);
    max_u = std::max(max_u, std::abs(u(0)));
  }
  // 200 random directions come within ~1e-3 of the maximiser of |K_T v|.
  EXPECT_NEAR(max_u, c * std::sqrt(13.75), 1e-3 * c * std::sqrt(13.75));

  const double end = c * std::sqrt(13.75);
  EXPECT_NEAR(U0.margin(Vector::Constant(1, end)), 0.0, 1e-12 * c * c);
  EXPECT_GT(U0.margin(Vector::Constant(1, 0.5 * end)), 0.0);
  EXPECT_LT(U0.margin(Vector::Constant(1, 2 * end)), 0.0);
  EXPECT_EQ(U0.closest_point(Vector::Constant(1, 0.5 * end))(0), 0.5 * end);  // inside: itself
  EXPECT_NEAR(U0.closest_point(Vector::Constant(1, -3 * end))(0), -end, 1e-14 * end);
}

TEST(FilippovSet, ContinuousLawsHaveTheSingletonZero) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  ControllerOptions lin_opt;
  lin_opt.kind = ControllerKind::linear;
  lin_opt.linear_gain = vec2(-1, -2).transpose();
  std::vector<LawRun> laws;
  laws.push_back(make(ControllerKind::lin, g));
  laws.push_back(make(ControllerKind::tv, g));
  laws.push_back(LawRun{make_controller(lin_opt, g), {}});
  for (auto& law : laws) {
    law->reset(vec2(1, 1));
    const FilippovSet U0 = law->filippov_set();
    EXPECT_EQ(U0.radius, 0.0);
    EXPECT_EQ(U0.S_inv.size(), 0);
    EXPECT_EQ(U0.margin(Vector::Zero(1)), 0.0);
    EXPECT_EQ(U0.margin(Vector::Constant(1, 0.5)), -0.25);
    EXPECT_EQ(U0.closest_point(Vector::Constant(1, 0.5))(0), 0.0);
  }
}

// K_T without full row rank: S = K_T K_T^T (P_T = I) = v v^T, v = (1, 2), is singular and
// S_inv is its pseudo-inverse v v^T / |v|^4 = v v^T / 25. The image c K_T e_1 = c v of a unit
// vector lies on the boundary (u^T S^+ u = c^2 |v|^4 / 25 = c^2).
TEST(FilippovSet, RankDeficientGainUsesThePseudoInverse) {
  FeedbackGains g;
  g.K0 = Matrix::Zero(2, 2);
  g.KT.resize(2, 2);
  g.KT << 1, 0, 2, 0;
  g.PT = Matrix::Identity(2, 2);
  g.Gd = Oscillator().Gd;  // P G_d + G_d^T P = 2 G_d > 0: monotone
  auto pt = make(ControllerKind::pt, g);
  const Vector x0 = vec2(0, 3);
  pt->reset(x0);
  const FilippovSet U0 = pt->filippov_set();
  EXPECT_DOUBLE_EQ(U0.radius, 3.0);
  Matrix expected(2, 2);
  expected << 1, 2, 2, 4;
  expected /= 25.0;
  EXPECT_LT((U0.S_inv - expected).norm(), 1e-15);  // eigensolver of a 2x2: a few ulp of 0.2
  EXPECT_NEAR(U0.margin(3.0 * vec2(1, 2)), 0.0, 1e-13);
  EXPECT_GT(U0.margin(1.5 * vec2(1, 2)), 0.0);
}

// Switch surfaces. ct: g = ln||x_hat/c||_d changes sign on ||x|| = ||x0|| (the unit sphere of
// ||.||_d is the unit sphere of ||.||); at x_hat = 0 a finite value below g of every nonzero x.
TEST(SwitchSurfaces, CtAndFxtSurfaceIsTheLogNorm) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  const math::HomogeneousNorm norm(math::Dilation(g.Gd), g.PT);
  auto ct = make(ControllerKind::ct, g);
  auto pt = make(ControllerKind::pt, g);
  EXPECT_EQ(ct->switch_surface_count(), 1);
  EXPECT_EQ(pt->switch_surface_count(), 0);
  const Vector x0 = vec2(0.7, 0.0);
  ct->reset(x0);
  double gv = kNaN;
  ct->switch_surfaces(0.0, x0, &gv);
  EXPECT_NEAR(gv, 0.0, 1e-14);  // ln of a norm accurate to 1e-14 relative
  ct->switch_surfaces(0.0, 1.01 * x0, &gv);
  EXPECT_GT(gv, 0.0);
  ct->switch_surfaces(0.0, 0.99 * x0, &gv);
  EXPECT_LT(gv, 0.0);
  const Vector x = vec2(0.1, -0.2);
  const double c = weighted_norm(g.PT, x0);
  ct->switch_surfaces(0.0, x, &gv);
  EXPECT_NEAR(gv, norm.evaluate(x / c).log_value, 1e-14);

  double g_zero = kNaN, g_tiny = kNaN;
  ct->switch_surfaces(0.0, Vector::Zero(2), &g_zero);
  ct->switch_surfaces(0.0, vec2(1e-300, 0), &g_tiny);
  EXPECT_TRUE(std::isfinite(g_zero));
  EXPECT_LT(g_zero, g_tiny);
  EXPECT_LT(g_tiny, 0.0);
  // g at the smallest subnormal states (fxt with ||x0|| < 1 has c = 1 exactly, so x/c = x): on
  // the axis of the eigenvalue 1, g = ln(x_2 sqrt(P_22)) = ln(DBL_TRUE_MIN) + ln(P_22)/2 < -744.44
  // since P_22 = 2/3: ln of the smallest double is not a lower bound of g; g(0) is below them all.
  auto fxt0 = make(ControllerKind::fxt, g);
  fxt0->reset(vec2(0.2, 0.0));
  const double tiny = std::numeric_limits<double>::denorm_min();
  double g0 = kNaN;
  fxt0->switch_surfaces(0.0, Vector::Zero(2), &g0);
  for (const Vector& x_sub : {vec2(tiny, 0), vec2(0, tiny), vec2(tiny, -tiny)}) {
    double gs = kNaN;
    fxt0->switch_surfaces(0.0, x_sub, &gs);
    EXPECT_TRUE(std::isfinite(gs));
    EXPECT_LT(g0, gs) << x_sub.transpose();
  }
  double g_axis = kNaN;
  fxt0->switch_surfaces(0.0, vec2(0, tiny), &g_axis);
  EXPECT_LT(g_axis, std::log(tiny));

  auto fxt = make(ControllerKind::fxt, g);
  EXPECT_EQ(fxt->switch_surface_count(), 1);
  fxt->reset(vec2(0.2, 0.0));  // ||x0|| < 1: the surface is ||x||_d = 1, i.e. ||x|| = 1
  const Vector on_sphere = points_with_norm(g.PT, 1.0, 1, 21)[0];
  fxt->switch_surfaces(0.0, 1.001 * on_sphere, &gv);
  EXPECT_GT(gv, 0.0);
  fxt->switch_surfaces(0.0, 0.999 * on_sphere, &gv);
  EXPECT_LT(gv, 0.0);
}

// control_polar and switch_surfaces_polar (the polar form x = scale d(rho) theta of the continuous
// loop) against control and switch_surfaces at the same x, the latter with the full Newton solve:
// theta on the sphere (to rounding) and off it by the integrator's ~1e-12, rho inside and outside
// the initial ball (ct's linear region) and near the origin. The shortcut differs from the solve
// by rounding only (HomogeneousNorm::log_near_unit): 1e-13 relative to the size of the terms
// (|K0 x| + c |K_T|, the law's two parts), and 1e-14 for g (s to a few eps / alpha). Where the
// polar form does not apply (fxt from ||x0|| < 1: scale = ||x0||, c = 1, so theta' = ||x0||
// theta is far from the sphere; x0 = 0) it is control() itself: bitwise.
TEST(HomogeneousLaws, PolarFormAgreesWithTheNormSolve) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  for (ControllerKind kind : {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt}) {
    for (const Vector& x0 : {vec2(0.7, 0.0), vec2(3.0, 1.0), vec2(0.2, 0.0)}) {
      auto polar = make(kind, g), solve = make(kind, g);
      polar->reset(x0);
      solve->reset(x0);
      const double N = weighted_norm(g.PT, x0);
      const double c = kind == ControllerKind::fxt ? std::max(N, 1.0) : N;
      for (const Vector& theta0 : points_with_norm(g.PT, 1.0, 4, 5)) {
        for (double offset : {0.0, 1e-12}) {
          const Vector theta = (1.0 + offset) * theta0;
          for (double rho : {0.4, 0.0, -0.3, -8.0, -25.0}) {
            const Vector x = N * osc.d(rho) * theta;
            Vector u_polar(1), u_solve(1);
            polar.law->control_polar(0.0, x, N, rho, theta, u_polar, polar.ws);
            solve.law->control(0.0, x, u_solve, solve.ws);
            const double size = (g.K0 * x).norm() + c * g.KT.norm();
            const std::string where = to_string(kind) + " x0 " + std::to_string(x0(0)) +
                                      " rho " + std::to_string(rho);
            if (kind == ControllerKind::fxt && N < 1.0) {
              EXPECT_EQ(u_polar(0), u_solve(0)) << where;  // control() itself
            } else {
              EXPECT_NEAR(u_polar(0), u_solve(0), 1e-13 * size) << where;
            }
            EXPECT_NEAR(polar.ws.normalized_norm, solve.ws.normalized_norm,
                        1e-14 * solve.ws.normalized_norm)
                << where;
            if (kind == ControllerKind::pt) continue;
            double g_polar = kNaN, g_solve = kNaN;
            polar.law->switch_surfaces_polar(0.0, x, N, rho, theta, polar.ws, &g_polar);
            solve.law->switch_surfaces(0.0, x, solve.ws, &g_solve);
            EXPECT_NEAR(g_polar, g_solve, 1e-14 * std::max(1.0, std::abs(g_solve))) << where;
          }
        }
      }
    }
  }
}

// tv: u = (K0 + K_T d(-ln(1 - t/T))) x. At t = 0, d(0) = I: u_lin (the eigenbasis of the
// diagonal G_d is exact, so to rounding, 1e-15 relative). At t = T/2, d(ln 2) = diag(4, 2) in
// closed form. From t_freeze = T (1 - f) on the gain is K0 + K_T d(-ln f), also at and after T.
// Tolerances: products of exact small numbers with exponentials accurate to ~1 ulp: 1e-14
// relative to the size of the terms.
TEST(TimeVarying, GainFollowsTheTimeScalingAndFreezes) {
  const Oscillator osc;
  const double T = 2.0, f = 1e-3;
  const FeedbackGains g = osc.gains(T);
  auto tv = make(ControllerKind::tv, g, f);
  tv->reset(vec2(1, 0));
  const Vector x = vec2(0.4, -1.3);
  const double u_lin = ((g.K0 + g.KT) * x)(0);
  EXPECT_NEAR(control_at(tv, x, 0.0)(0), u_lin, 1e-15 * (g.K0 + g.KT).norm() * x.norm());

  Matrix D_half(2, 2);
  D_half << 4, 0, 0, 2;
  const Vector half = g.K0 * x + g.KT * (D_half * x);
  EXPECT_NEAR(control_at(tv, x, 0.5 * T)(0), half(0), 1e-14 * (1 + std::abs(half(0))));

  const Vector frozen = g.K0 * x + g.KT * (Oscillator::d(-std::log(f)) * x);
  const double scale = 1e-14 * (1 + std::abs(frozen(0)));
  const double t_freeze = T * (1 - f);
  EXPECT_NEAR(control_at(tv, x, t_freeze)(0), frozen(0), scale);
  EXPECT_NEAR(control_at(tv, x, T)(0), frozen(0), scale);
  EXPECT_NEAR(control_at(tv, x, 5 * T)(0), frozen(0), scale);
  // Continuous at the freeze time: just before, -ln(1 - t/T) differs from -ln f by ~1e-13.
  EXPECT_NEAR(control_at(tv, x, std::nextafter(t_freeze, 0.0))(0), frozen(0),
              1e-9 * std::abs(frozen(0)));

  EXPECT_EQ(tv->switch_surface_count(), 1);
  double gv = kNaN;
  tv->switch_surfaces(t_freeze - 1e-9, x, &gv);
  EXPECT_LT(gv, 0.0);
  tv->switch_surfaces(t_freeze + 1e-9, x, &gv);
  EXPECT_GT(gv, 0.0);
  tv->switch_surfaces(t_freeze, x, &gv);
  EXPECT_EQ(gv, 0.0);
  EXPECT_TRUE(std::isnan(tv->last_normalized_norm()));
}

TEST(LinearLaws, LinAndLinearAreTheirMatrices) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  auto lin = make(ControllerKind::lin, g);
  ControllerOptions o;
  o.kind = ControllerKind::linear;
  o.linear_gain = vec2(-2, -3).transpose();
  LawRun linear{make_controller(o, g), {}};
  const Vector x = vec2(0.5, 0.25);
  lin->reset(x);
  linear->reset(x);
  EXPECT_EQ(control_at(lin, x)(0), -3.0);  // (-4.5, -3).(0.5, 0.25): exact in binary
  EXPECT_EQ(control_at(linear, x)(0), -1.75);
  EXPECT_EQ(lin->switch_surface_count(), 0);
  EXPECT_EQ(linear->kind(), ControllerKind::linear);
}

// The law is immutable and the run's data is its workspace: a copy of a workspace (warm start
// included) is independent of the original, so after the original run is reset to another x0 and
// used, the copy still gives exactly (==) what the original would have given from the state it
// had when copied, and two runs of one law do not see each other. reset() clears the warm start,
// so a history of calls does not change the result beyond the norm's tolerance (Newton from
// another start stops at another point within 1e-14 relative; times d(-ln r) ~ 6.5 at the point
// used: 1e-12 relative keeps a margin).
TEST(Controller, WorkspaceCopyIsIndependentAndResetForgetsHistory) {
  const Oscillator osc;
  const FeedbackGains g = osc.gains();
  for (ControllerKind kind : {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt,
                              ControllerKind::lin, ControllerKind::tv}) {
    auto a = make(kind, g);
    a->reset(vec2(0.7, 0.0));
    const Vector x = vec2(0.1, 0.05);
    control_at(a, x, 0.3);  // sets the warm start
    LawRun b{a.law, a.ws};  // the same law, a copy of the run's workspace
    EXPECT_EQ(b->kind(), kind);
    const double expected = control_at(a, x, 0.3)(0);
    a->reset(vec2(5.0, 5.0));
    control_at(a, vec2(-2.0, 1.0), 0.3);
    EXPECT_EQ(control_at(b, x, 0.3)(0), expected) << to_string(kind);

    auto fresh = make(kind, g);
    fresh->reset(vec2(0.7, 0.0));
    for (const Vector& y : points_with_norm(g.PT, 0.02, 5, 23)) control_at(b, y, 0.3);
    b->reset(vec2(0.7, 0.0));
    EXPECT_NEAR(control_at(b, x, 0.3)(0), control_at(fresh, x, 0.3)(0),
                1e-12 * std::abs(expected));
  }
}

TEST(MakeController, RejectsBadGainsWithExpectedAndGotSizes) {
  const Oscillator osc;
  auto expect_message = [](const FeedbackGains& g, const ControllerOptions& o,
                           const std::string& text) {
    try {
      make_controller(o, g);
      ADD_FAILURE() << "no exception for " << text;
    } catch (const math::InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr(text));
    }
  };
  ControllerOptions ct;
  ct.kind = ControllerKind::ct;

  FeedbackGains g = osc.gains();
  g.KT = Matrix::Zero(1, 3);
  expect_message(g, ct, "gains.KT: expected 1x2, got 1x3");
  g = osc.gains();
  g.PT = Matrix::Identity(3, 3);
  expect_message(g, ct, "gains.PT: expected 2x2, got 3x3");
  g = osc.gains();
  g.K0 = Matrix::Zero(1, 3);
  expect_message(g, ct, "gains.K0: expected anyx2, got 1x3");
  g = osc.gains();
  g.Gd = Matrix::Identity(2, 3);
  expect_message(g, ct, "gains.Gd: expected 2x2, got 2x3");
  g = osc.gains();
  g.T = 0.0;
  expect_message(g, ct, "gains.T");
  g = osc.gains();
  g.KT(0, 1) = kNaN;
  expect_message(g, ct, "gains.KT: entry (1, 2)");
  g = osc.gains();
  g.PT = -g.PT;  // not positive definite
  expect_message(g, ct, "gains (PT, Gd)");

  ControllerOptions lin;
  lin.kind = ControllerKind::linear;
  lin.linear_gain = Matrix::Zero(2, 2);
  expect_message(osc.gains(), lin, "controller.linear_gain: expected 1x2, got 2x2");

  ControllerOptions tv;
  tv.kind = ControllerKind::tv;
  for (double f : {0.0, 1.0, -0.5, kNaN}) {
    tv.tv_freeze_fraction = f;
    expect_message(osc.gains(), tv, "controller.tv_freeze_fraction: expected a number in (0, 1)");
  }
}

TEST(Controller, RejectsWrongStateSizesAndUseBeforeReset) {
  const Oscillator osc;
  auto ct = make(ControllerKind::ct, osc.gains());
  Vector u(1);
  EXPECT_THROW(ct->control(0.0, vec2(1, 1), u), std::logic_error);
  EXPECT_THROW(ct->reset(Vector::Zero(3)), math::InputError);
  ct->reset(vec2(1, 1));
  Vector u_wrong(2);
  EXPECT_THROW(ct->control(0.0, Vector::Zero(3), u), math::InputError);
  EXPECT_THROW(ct->control(0.0, vec2(1, 1), u_wrong), math::InputError);
}

}  // namespace
}  // namespace ptsim::control
