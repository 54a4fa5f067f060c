// Tests of design_prescribed_time / complete_design (Theorem thm:PT_hom_control, parts 1-3).
//
// Ground truth used, by test:
//  * the paper's Numerical Example (harmonic oscillator): K0 = (1 0), G_d = diag(2, 1) in closed
//    form, and the paper's own X, K;
//  * the defining equations Y_0G_0, hom_A0, LMI_Rn re-evaluated here directly from the returned
//    matrices (not through certify(), which has its own tests in certificate_test.cpp);
//  * the spectrum of G_d, which the theory fixes to {1, .., k} with multiplicities r_i;
//  * for the SDP's optimality, a brute-force search over the oscillator's 2-parameter family;
//  * for the time scaling, closed-form d(-ln T) = diag(T^-2, T^-1) and the prescribed-time
//    Lyapunov identity derived from eq. hom_A0 and eq. LMI_Rn.

#include "design/prescribed_time_design.hpp"

#include "random_plant_family.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <random>
#include <vector>

namespace ptsim::design {
namespace {

using math::InputError;
using math::Matrix;
using ::testing::HasSubstr;

constexpr double kEps = std::numeric_limits<double>::epsilon();

Matrix oscillator_A() { return (Matrix(2, 2) << 0, 1, -1, 0).finished(); }
Matrix oscillator_B() { return (Matrix(2, 1) << 0, 1).finished(); }

// Gaussian pair with a fixed seed; such a pair is controllable with probability one.
std::pair<Matrix, Matrix> random_pair(int n, int m, std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Matrix A(n, n), B(n, m);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) A(i, j) = g(rng);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) B(i, j) = g(rng);
  return {A, B};
}

// The equality of eq. LMI_Rn evaluated from the returned matrices, relative to the size of its
// terms (the level at which rounding in forming them shows).
double lmi_residual(const PrescribedTimeDesign& d) {
  const Matrix A0 = d.A + d.B * d.K0;
  const Matrix BKX = d.B * d.K * d.X;
  const Matrix L = A0 * d.X + d.X * A0.transpose() + BKX + BKX.transpose() + d.Gd * d.X +
                   d.X * d.Gd.transpose();
  const double scale = 2.0 * (A0.norm() + d.B.norm() * d.K.norm() + d.Gd.norm()) * d.X.norm();
  return L.norm() / std::max(1.0, scale);
}

// Checks the design against the equations of Theorem 1 and the spectrum the theory predicts.
// Part 1 is checked at unit time (it does not depend on T); part 2 is checked for the gains the
// feedback uses, K_T and P_T, through the prescribed-time identity in its P-form
//   P_T M_T + M_T^T P_T = 0,   M_T = T A0 + T B K_T + G_d
// (eq. LMI_Rn congruence-transformed by d(-ln T) and by P_T = X_T^{-1}; derivation in
// prescribed_time_design.hpp), which needs no inverse and nothing from the design but K_T, P_T.
struct Residuals {
  double sylvester = 0, homogeneity = 0, GdB = 0, lmi_T = 0;
};

Residuals check_design(const PrescribedTimeDesign& d) {
  const Eigen::Index n = d.A.rows();
  const double T = d.T;
  const Matrix I = Matrix::Identity(n, n);
  Residuals r;
  r.sylvester = (d.A * d.G0 - d.G0 * d.A + d.B * d.Y0 - d.A).norm() /
                std::max(1.0, d.A.norm() * d.G0.norm());
  const Matrix A0 = d.A + d.B * d.K0;
  r.homogeneity = (A0 * d.Gd - (d.Gd - I) * A0).norm() / std::max(1.0, A0.norm() * d.Gd.norm());
  r.GdB = (d.Gd * d.B - d.B).norm() / std::max(1.0, d.B.norm());
  const Matrix MT = T * A0 + T * d.B * d.KT + d.Gd;
  const Matrix L = d.PT * MT + MT.transpose() * d.PT;
  const double scale =
      2.0 * d.PT.norm() * (T * A0.norm() + T * d.B.norm() * d.KT.norm() + d.Gd.norm());
  r.lmi_T = L.norm() / std::max(1.0, scale);

  // Staircase structure: r_1 = m >= r_2 >= ... summing to n.
  EXPECT_EQ(d.block_sizes.front(), d.B.cols());
  int sum = 0;
  for (std::size_t i = 0; i < d.block_sizes.size(); ++i) {
    sum += d.block_sizes[i];
    if (i > 0) {
      EXPECT_LE(d.block_sizes[i], d.block_sizes[i - 1]);
    }
  }
  EXPECT_EQ(sum, n);
  // Spectrum of G_d: i with multiplicity r_i. The eigenvalues of a semisimple multiple eigenvalue
  // are computed with error ~ n eps cond(V) ||G_d||; 1e-8 leaves room for cond(V) up to ~1e6.
  Eigen::EigenSolver<Matrix> es(d.Gd, false);
  std::vector<double> re(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    EXPECT_NEAR(es.eigenvalues()(i).imag(), 0.0, 1e-8 * d.Gd.norm());
    re[static_cast<std::size_t>(i)] = es.eigenvalues()(i).real();
  }
  std::sort(re.begin(), re.end());
  std::size_t p = 0;
  for (std::size_t b = 0; b < d.block_sizes.size(); ++b)
    for (int i = 0; i < d.block_sizes[b]; ++i, ++p)
      EXPECT_NEAR(re[p], static_cast<double>(b + 1), 1e-8 * d.Gd.norm());
  // The norm of Theorem 1, part 3: P_T > 0, and the dilation is strictly monotone with respect
  // to it (eq. mon_d_P: P_T G_d + G_d^T P_T > 0).
  EXPECT_GT(math::lambda_min_sym(d.PT), 0.0);
  EXPECT_GT(math::lambda_min_sym(d.PT * d.Gd + d.Gd.transpose() * d.PT), 0.0);
  if (d.sdp_time_scale == T && d.state_scaling.size() == 0) {
    // Then X_T is the SDP's own X (unbalanced), with its margins X_T >= I and
    // G_d X_T + X_T G_d^T >= I, i.e. P_T <= I and P_T G_d + G_d^T P_T >= P_T^2 (congruence by
    // P_T). CSDP meets X >= t I to its absolute feasibility tolerance (1e-8) and X_T = X / t with
    // t = 1 / kappa ~ 1 / cond(P_T) (lmi_sdp.cpp), so the margins hold to 1e-8 cond(P_T); x100.
    const double tol = 1e-6 * std::max(1.0, math::condition_number(d.PT));
    EXPECT_LE(math::lambda_max_sym(d.PT), 1.0 + tol);
    EXPECT_GE(math::lambda_min_sym(d.PT * d.Gd + d.Gd.transpose() * d.PT - d.PT * d.PT), -tol);
  }
  // M_T has a purely imaginary spectrum (P_T M_T + M_T^T P_T = 0, P_T > 0). Bound: see
  // certificate.cpp, eigenvalue error <= sqrt(cond P_T) n eps ||M_T|| (Bauer-Fike); x100 margin.
  Eigen::EigenSolver<Matrix> em(MT, false);
  const double bound = 100.0 * std::sqrt(math::condition_number(d.PT)) * n * kEps *
                       std::max(1.0, MT.norm());
  EXPECT_LE(em.eigenvalues().real().cwiseAbs().maxCoeff(), bound);
  return r;
}

// ----------------------------------------------------------------------------------------------
// The paper's Numerical Example.
// ----------------------------------------------------------------------------------------------

TEST(PrescribedTimeDesign, OscillatorPart1MatchesPaper) {
  const auto d = design_prescribed_time(oscillator_A(), oscillator_B(), 1.0);
  // Part 1 is a linear least-squares solve on 2x2 data with O(1) entries: exact up to a few
  // rounding errors, 1e-14 = ~50 eps.
  const Matrix K0 = (Matrix(1, 2) << 1, 0).finished();
  const Matrix Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  EXPECT_LE((d.K0 - K0).norm(), 1e-14) << d.K0;
  EXPECT_LE((d.Gd - Gd).norm(), 1e-14) << d.Gd;
  EXPECT_LE((d.G0 - (Matrix::Identity(2, 2) - Gd)).norm(), 1e-14);
  EXPECT_LE((d.A0 - (Matrix(2, 2) << 0, 1, 0, 0).finished()).norm(), 1e-14);
  EXPECT_EQ(d.block_sizes, (std::vector<int>{1, 1}));
}

TEST(PrescribedTimeDesign, OscillatorPart2MeetsTheEqualities) {
  const auto d = design_prescribed_time(oscillator_A(), oscillator_B(), 1.0);
  const Residuals r = check_design(d);
  // The equalities hold to rounding error on O(1)-O(10) data (the SDP only chooses X; the
  // equality is restored exactly afterwards): 1e-12 is ~5000 eps.
  EXPECT_LE(r.sylvester, 1e-12);
  EXPECT_LE(r.homogeneity, 1e-12);
  EXPECT_LE(r.GdB, 1e-12);
  EXPECT_LE(r.lmi_T, 1e-12);
  EXPECT_LE(lmi_residual(d), 1e-12);  // unit time = T here
  EXPECT_TRUE(d.certificate.valid()) << ::testing::PrintToString(d.certificate.failures());
  EXPECT_LE(d.certificate.residual_lmi, 1e-12);
}

// Independent check of the SDP's optimality. For the oscillator with G_d = diag(2, 1),
// A0 + G_d = [2 1; 0 1] and the equality's trailing block (in the staircase basis, the
// coordinate e_1 here) is 2 (2 x11 + x12) = 0, so X = [a -2a; -2a c]. The best condition bound
// kappa = lambda_max(X) subject to X >= I and G_d X + X G_d >= I is found by brute force.
TEST(PrescribedTimeDesign, OscillatorSdpOptimumMatchesBruteForce) {
  const auto d = design_prescribed_time(oscillator_A(), oscillator_B(), 1.0);
  EXPECT_NEAR(d.X(0, 1), -2.0 * d.X(0, 0), 1e-12 * d.X.norm());
  const auto eig2 = [](double p, double q, double r, bool max) {  // [p q; q r]
    const double m = 0.5 * (p + r), h = std::hypot(0.5 * (p - r), q);
    return max ? m + h : m - h;
  };
  double best = std::numeric_limits<double>::infinity();
  // Coarse grid then a refined one around the coarse optimum.
  double a0 = 0, c0 = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const double alo = pass == 0 ? 0.0 : a0 - 0.05, ahi = pass == 0 ? 5.0 : a0 + 0.05;
    const double clo = pass == 0 ? 0.0 : c0 - 0.2, chi = pass == 0 ? 40.0 : c0 + 0.2;
    const int N = 1000;
    for (int i = 0; i <= N; ++i)
      for (int j = 0; j <= N; ++j) {
        const double a = alo + (ahi - alo) * i / N, c = clo + (chi - clo) * j / N;
        if (eig2(a, -2 * a, c, false) < 1.0) continue;
        if (eig2(4 * a, -6 * a, 2 * c, false) < 1.0) continue;
        const double k = eig2(a, -2 * a, c, true);
        if (k < best) {
          best = k;
          a0 = a;
          c0 = c;
        }
      }
  }
  const double kappa = math::lambda_max_sym(d.X);
  // The grid optimum is feasible, so it bounds the true optimum from above; its excess is at
  // most the Lipschitz constant of lambda_max (~1) times the fine grid step (1e-4 in a, 4e-4 in
  // c): 2e-3. CSDP's optimum is accurate to its relative gap tolerance (1e-8) and its
  // feasibility tolerance (X >= I - 1e-7 I), so |kappa - best| <= 2e-3 covers both.
  EXPECT_LE(kappa, best + 1e-6);
  EXPECT_GE(kappa, best - 2e-3);
}

TEST(PrescribedTimeDesign, PaperGainsPassTheCertificate) {
  const Matrix K0 = (Matrix(1, 2) << 1, 0).finished();
  const Matrix Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  const Matrix X = (Matrix(2, 2) << 1, -2, -2, 5.5).finished();
  const Matrix K = (Matrix(1, 2) << -5.5, -3).finished();
  const auto d = complete_design(oscillator_A(), oscillator_B(), 1.0, K0, Gd, X, K);
  EXPECT_TRUE(d.certificate.valid()) << ::testing::PrintToString(d.certificate.failures());
  // All data are small integers and halves: every product is exact in binary floating point.
  EXPECT_EQ(d.certificate.residual_lmi, 0.0);
  EXPECT_EQ(d.certificate.residual_sylvester, 0.0);
  EXPECT_EQ(d.certificate.residual_homogeneity, 0.0);
  // Y = K X = (0.5, -5.5) by hand; G0 = I - G_d = diag(-1, 0); Y0 = K0 (G0 - I) = (-2, 0).
  EXPECT_EQ(d.Y, (Matrix(1, 2) << 0.5, -5.5).finished());
  EXPECT_EQ(d.G0, (Matrix(2, 2) << -1, 0, 0, 0).finished());
  EXPECT_EQ(d.Y0, (Matrix(1, 2) << -2, 0).finished());
  EXPECT_TRUE(d.block_sizes.empty());
}

TEST(PrescribedTimeDesign, WrongGainFailsTheCertificate) {
  const Matrix K0 = (Matrix(1, 2) << 1, 0).finished();
  const Matrix Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  const Matrix X = (Matrix(2, 2) << 1, -2, -2, 5.5).finished();
  const Matrix K = (Matrix(1, 2) << -5.5, -2).finished();  // paper: (-5.5, -3)
  const auto d = complete_design(oscillator_A(), oscillator_B(), 1.0, K0, Gd, X, K);
  EXPECT_FALSE(d.certificate.valid());
  const auto f = d.certificate.failures();
  EXPECT_THAT(f, ::testing::Contains(HasSubstr("residual_lmi")));
  EXPECT_THAT(f, ::testing::Contains(HasSubstr("max_abs_real_eig_M")));
}

// ----------------------------------------------------------------------------------------------
// Random controllable pairs.
// ----------------------------------------------------------------------------------------------

struct Worst {
  Residuals r;
  double cert_max = 0;
  double eig_M = 0;
  double cond_XT = 0;
  int rescaled = 0;  // designs whose SDP needed a time scale c != T
  void add(const PrescribedTimeDesign& d, const Residuals& x) {
    r.sylvester = std::max(r.sylvester, x.sylvester);
    r.homogeneity = std::max(r.homogeneity, x.homogeneity);
    r.GdB = std::max(r.GdB, x.GdB);
    r.lmi_T = std::max(r.lmi_T, x.lmi_T);
    const auto& c = d.certificate;
    cert_max = std::max({cert_max, c.residual_sylvester, c.residual_G0B, c.residual_homogeneity,
                         c.residual_GdB, c.residual_lmi, c.residual_K, c.residual_symmetry_X});
    eig_M = std::max(eig_M, c.max_abs_real_eig_M);
    cond_XT = std::max(cond_XT, c.cond_X);
    if (d.sdp_time_scale != d.T) ++rescaled;
  }
  void print(const char* what) const {
    std::cout << "[ worst    ] " << what << ": sylvester " << r.sylvester << ", homogeneity "
              << r.homogeneity << ", GdB " << r.GdB << ", PT-LMI " << r.lmi_T
              << "; certificate residuals " << cert_max << ", max|Re eig M| " << eig_M
              << ", cond X_T " << cond_XT << ", SDP rescaled " << rescaled << "\n";
  }
};

// Residual bound for the random pairs. Part 1's least-squares solve and the back transformation
// lose accuracy in proportion to the conditioning of the staircase data (norms of A up to ~3
// sqrt(n), G_d's off-diagonal part up to ~1e2, cond X_T up to ~1e8 for these sizes), so the
// relative residuals are up to a few hundred eps (measured: <= 1e-13); 1e-10 is ~5e5 eps and a
// decade below the certificate's default tolerance 1e-9.
constexpr double kRandomResidualBound = 1e-10;

// Settling-rate error of these pairs (measured: up to 2.4e-7, most below 1e-9). It is set by the
// rounding of P_T to double (~eps cond(P_T) times the size of T A0 + G_d relative to the
// monotonicity margin, with cond P_T up to ~1e8 here), not by the residuals above, so a design
// may meet every residual and still fail its certificate on this check alone; 1e-6 is ~4x the
// largest measured. The end-to-end consequence (certified designs settle at T) is tested with the
// simulator (tests/simulation/homogeneous_coordinates_test.cpp).
constexpr double kRandomRateErrorBound = 1e-6;

// Every check of the certificate except the settling-rate error, which is checked against
// kRandomRateErrorBound.
void expect_certified_up_to_rate(const Certificate& certificate) {
  Certificate c = certificate;
  EXPECT_LE(c.settling_rate_error, kRandomRateErrorBound);
  c.settling_rate_error = 0.0;
  EXPECT_TRUE(c.valid()) << ::testing::PrintToString(c.failures());
}

void check_random(const PrescribedTimeDesign& d, Worst& worst) {
  const Residuals r = check_design(d);
  EXPECT_LE(r.sylvester, kRandomResidualBound);
  EXPECT_LE(r.homogeneity, kRandomResidualBound);
  EXPECT_LE(r.GdB, kRandomResidualBound);
  EXPECT_LE(r.lmi_T, kRandomResidualBound);
  expect_certified_up_to_rate(d.certificate);
  worst.add(d, r);
}

// Time scale of the random tests. The best cond X of eq. LMI_Rn grows super-exponentially with
// the controllability index k at a fixed time scale (see prescribed_time_design.hpp): for a
// Gaussian single-input pair at T = 1 it is ~1e7 at n = 5, ~1e10 at n = 6 and beyond 1/eps
// (uncertifiable in double precision, by any method) from n ~ 9. Settling in T = n, i.e. on the
// pair's own time scale, keeps cond X_T <= ~1e8 up to n = 10. T = 1 is tested separately where it
// is representable.
TEST(PrescribedTimeDesign, RandomControllablePairsSmall) {
  std::mt19937 rng(20240611);
  Worst worst;
  for (int n = 2; n <= 8; ++n)
    for (int m = 1; m <= std::min(n, 3); ++m)
      for (int trial = 0; trial < 4; ++trial) {
        const auto [A, B] = random_pair(n, m, rng);
        SCOPED_TRACE("n = " + std::to_string(n) + ", m = " + std::to_string(m) + ", trial " +
                     std::to_string(trial));
        check_random(design_prescribed_time(A, B, static_cast<double>(n)), worst);
      }
  worst.print("n = 2..8, m = 1..3, T = n");
}

TEST(PrescribedTimeDesign, RandomControllablePairsTen) {
  std::mt19937 rng(77);
  Worst worst;
  for (const int m : {1, 1, 1, 2, 2, 3}) {
    const auto [A, B] = random_pair(10, m, rng);
    SCOPED_TRACE("n = 10, m = " + std::to_string(m));
    check_random(design_prescribed_time(A, B, 10.0), worst);
  }
  worst.print("n = 10, m = 1, 2, 3, T = 10");
}

// At unit time the certificate of (X, K) as stored coincides with the one of the feedback.
TEST(PrescribedTimeDesign, RandomControllablePairsUnitTime) {
  std::mt19937 rng(4242);
  Worst worst;
  for (int n = 2; n <= 6; ++n)
    for (int m = 1; m <= std::min(n, 3); ++m)
      for (int trial = 0; trial < 3; ++trial) {
        const auto [A, B] = random_pair(n, m, rng);
        SCOPED_TRACE("n = " + std::to_string(n) + ", m = " + std::to_string(m));
        const auto d = design_prescribed_time(A, B, 1.0);
        check_random(d, worst);
        // The unit-time equality itself; cond X here is up to ~1e10 (single input, n = 6), so
        // rounding in forming K = Y X^{-1} and Y = K X costs up to eps cond X ~ 1e-6 in
        // principle; measured <= 1e-11, bound 1e-10 as above.
        EXPECT_LE(lmi_residual(d), kRandomResidualBound);
        expect_certified_up_to_rate(d.certificate_unit_time);
        // The certificate proper is that of the exported representation in xi (another rounding
        // of the same design, prescribed_time_design.hpp), so its residual is not the unit-time
        // one bit for bit; both are at rounding level.
        EXPECT_LE(d.certificate.residual_lmi, kRandomResidualBound);
      }
  worst.print("n = 2..6, m = 1..3, T = 1");
}

// A chain of integrators is already in staircase form: G_d = diag(n, .., 1) and A0 = A.
TEST(PrescribedTimeDesign, IntegratorChain) {
  for (int n = 1; n <= 10; ++n) {
    Matrix A = Matrix::Zero(n, n);
    for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
    Matrix B = Matrix::Zero(n, 1);
    B(n - 1, 0) = 1;
    const auto d = design_prescribed_time(A, B, static_cast<double>(n));
    Matrix Gd = Matrix::Zero(n, n);
    for (int i = 0; i < n; ++i) Gd(i, i) = n - i;
    // Integer data: Part 1 is exact up to a few rounding errors (1e-13 ~ 500 eps).
    EXPECT_LE((d.Gd - Gd).norm(), 1e-13) << "n = " << n;
    EXPECT_LE(d.K0.norm(), 1e-13) << "n = " << n;
    SCOPED_TRACE("n = " + std::to_string(n));
    expect_certified_up_to_rate(d.certificate);
    const Residuals r = check_design(d);
    EXPECT_LE(r.lmi_T, kRandomResidualBound) << "n = " << n;
  }
}

// Settling-rate error (certificate.hpp) recomputed independently of certificate.cpp, in binary128
// (GCC's __float128, 113-bit mantissa: a product of two doubles is exact in it): S = P M + M^T P
// and D = P G_d + G_d^T P are formed in quad precision, whitened with a quad-precision Cholesky
// factor of P by triangular solves, and only the whitened matrices, whose entries are already
// accurate to ~1e-34 cond(P) relative, are rounded to long double for Eigen's symmetric
// eigensolver. Reliable for cond(P) up to ~1e25, i.e. also for the pair in x (cond P_T ~1e18 on
// the ten-integrator chain), where the certificate's long-double evaluation is near its limit.
using Quad = __float128;
using QuadMatrix = std::vector<std::vector<Quad>>;

Quad quad_sqrt(Quad x) {
  Quad y = std::sqrt(static_cast<double>(x));  // two Newton steps: 53 -> 106 -> 113 bits
  for (int i = 0; i < 2; ++i) y = static_cast<Quad>(0.5) * (y + x / y);
  return y;
}

double independent_rate_error(const Matrix& A0, const Matrix& B, const Matrix& KT,
                              const Matrix& Gd, const Matrix& P, double T) {
  const int n = static_cast<int>(A0.rows());
  const auto zero = [n] { return QuadMatrix(n, std::vector<Quad>(n, 0)); };
  QuadMatrix M = zero(), Pq = zero(), G = zero();
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      Quad bk = 0;
      for (int k = 0; k < B.cols(); ++k) bk += static_cast<Quad>(B(i, k)) * KT(k, j);
      M[i][j] = static_cast<Quad>(T) * (static_cast<Quad>(A0(i, j)) + bk) + Gd(i, j);
      Pq[i][j] = P(i, j);
      G[i][j] = Gd(i, j);
    }
  const auto lyap = [&](const QuadMatrix& F) {  // P F + F^T P
    QuadMatrix S = zero();
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) S[i][j] += Pq[i][k] * F[k][j] + F[k][i] * Pq[k][j];
    return S;
  };
  // Cholesky P = L L^T (P is symmetric as exported; its lower triangle is used).
  QuadMatrix L = zero();
  for (int j = 0; j < n; ++j) {
    Quad d = Pq[j][j];
    for (int k = 0; k < j; ++k) d -= L[j][k] * L[j][k];
    if (!(d > 0)) return std::numeric_limits<double>::infinity();
    L[j][j] = quad_sqrt(d);
    for (int i = j + 1; i < n; ++i) {
      Quad v = Pq[i][j];
      for (int k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
      L[i][j] = v / L[j][j];
    }
  }
  const auto whiten = [&](QuadMatrix S) {  // L^{-1} S L^{-T}, by forward substitution twice
    for (int pass = 0; pass < 2; ++pass) {
      for (int c = 0; c < n; ++c)
        for (int i = 0; i < n; ++i) {
          Quad v = S[i][c];
          for (int k = 0; k < i; ++k) v -= L[i][k] * S[k][c];
          S[i][c] = v / L[i][i];
        }
      QuadMatrix St = zero();
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) St[i][j] = S[j][i];
      S = St;
    }
    design::ExtendedMatrix W(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) W(i, j) = static_cast<long double>(static_cast<Quad>(0.5) * (S[i][j] + S[j][i]));
    return W;
  };
  const Eigen::SelfAdjointEigenSolver<design::ExtendedMatrix> es(whiten(lyap(M)),
                                                                 Eigen::EigenvaluesOnly);
  const Eigen::SelfAdjointEigenSolver<design::ExtendedMatrix> ed(whiten(lyap(G)),
                                                                 Eigen::EigenvaluesOnly);
  return static_cast<double>(es.eigenvalues().cwiseAbs().maxCoeff() / ed.eigenvalues().minCoeff());
}

// Ten integrators settling in unit time, the longest chain of the plant library: cond P_T 1.2e8
// in the exported coordinates xi, where rounding the refined P_T to nearest left a rate error of
// 3.1e-9 (3.3e-11 before rounding); P_T rounded for the settling rate (lyapunov_rounding.hpp)
// brings it to 2.9e-11 in xi, measured (the pair in x is rounded to nearest: 1.8e-9). Judged by the certificate and by the
// independent quad-precision recomputation above, for the exported pair in xi (the one the
// continuous simulator integrates, simulation::HomogeneousCoordinates) and for the pair in x (the
// sampled and delayed simulators'). The two evaluations must agree to 1e-11 absolute, two
// decades below the 1e-9 tolerance: the certificate forms S in long double from terms of size
// |P_T| |M| ~ 3e2, whose rounding (~3e-17) whitening may amplify by up to cond P_T; measured
// difference 2.0e-12 in xi (2.87e-11 against 2.67e-11), 3e-14 in x.
TEST(PrescribedTimeDesign, TenIntegratorsInUnitTimeAreCertified) {
  const auto chain = testing::integrator_chain(10, 1.0);
  const auto d = design_prescribed_time(chain.A, chain.B, chain.T);
  EXPECT_TRUE(d.certificate.valid()) << failure_summary(d.certificate);
  const auto& h = d.xi;
  ASSERT_FALSE(h.empty());
  const double in_xi = independent_rate_error(h.A0, h.B, h.KT, Matrix(h.lambda.asDiagonal()),
                                              h.PT, d.T);
  const double in_x = independent_rate_error(d.A0, d.B, d.KT, d.Gd, d.PT, d.T);
  std::cout << "[ chain 10 ] rate error (independent, quad): xi " << in_xi << ", x " << in_x
            << "; certificate: xi " << d.certificate.settling_rate_error << ", x "
            << d.certificate.settling_rate_error_x.value_or(-1.0) << "; cond P_T (xi) "
            << d.certificate.cond_X << ", c = " << d.sdp_time_scale << "\n";
  EXPECT_LE(in_xi, Certificate::kResidualTolerance);
  // In x (nearest rounding, cond P_T 1.4e18) the pair keeps 1.8e-9: reported, not required.
  EXPECT_NEAR(d.certificate.settling_rate_error, in_xi, 1e-11);
  ASSERT_TRUE(d.certificate.settling_rate_error_x.has_value());
  EXPECT_NEAR(*d.certificate.settling_rate_error_x, in_x, 1e-11);
}

// Six integrators settling in unit time: the best cond X is ~1e10, where CSDP no longer converges
// at c = T = 1 (it reports infeasibility), so the SDP is solved at another time scale and mapped
// back by the dilation. The result is still certifiable in double precision.
TEST(PrescribedTimeDesign, SdpFallsBackToAnotherTimeScale) {
  const int n = 6;
  Matrix A = Matrix::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
  Matrix B = Matrix::Zero(n, 1);
  B(n - 1, 0) = 1;
  const auto d = design_prescribed_time(A, B, 1.0);
  EXPECT_NE(d.sdp_time_scale, 1.0);
  // cond X in x (the unit-time X dilated to T = 1); the certificate's cond_X is that of the
  // exported X_T in xi (measured 1.3e5).
  EXPECT_GT(math::condition_number(d.X), 1e9);
  EXPECT_TRUE(d.certificate.valid()) << ::testing::PrintToString(d.certificate.failures());
  const Residuals r = check_design(d);
  // cond X ~ 1e10: the P-form identity loses up to eps cond(X)^(1/2)-ish; measured ~1e-14.
  EXPECT_LE(r.lmi_T, kRandomResidualBound);
  EXPECT_LE(lmi_residual(d), kRandomResidualBound);
}

// ----------------------------------------------------------------------------------------------
// Input validation.
// ----------------------------------------------------------------------------------------------

template <typename F>
std::string input_error_message(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong exception type: ") + e.what();
  }
  return "no exception";
}

// The fast-mode plant A = [[7000, 1], [-1, 6]], B = e_2 (regression: at c = T its loop turned at
// 3.4e4 rad per T and the run stopped at the step cap at t = 0.3 T). The rotation rate is checked
// against its definition, max |eig(T (A0 + B K_T) + G_d)|, evaluated here, and against the rate at
// c = T (DesignOptions::sdp_time_scale), which must be the larger by the ratio of the time scales
// to within a factor 2 (eigenvalues of c A0 + G scale ~ c once c A0 dominates G).
TEST(PrescribedTimeDesign, FastModeIsDesignedAtASlowerTimeScale) {
  const Matrix A = (Matrix(2, 2) << 7000, 1, -1, 6).finished();
  const Matrix B = (Matrix(2, 1) << 0, 1).finished();
  const auto d = design_prescribed_time(A, B, 1.0);
  EXPECT_TRUE(d.certificate.valid()) << ::testing::PrintToString(d.certificate.failures());
  EXPECT_LT(d.sdp_time_scale, 1.0);
  EXPECT_LE(d.rotation_rate, 64.0);
  const Matrix M = d.T * (d.A0 + d.B * d.KT) + d.Gd;
  EXPECT_NEAR(d.rotation_rate, M.eigenvalues().cwiseAbs().maxCoeff(), 1e-9 * d.rotation_rate);
  DesignOptions at_T;
  at_T.sdp_time_scale = 1.0;
  const auto fast = design_prescribed_time(A, B, 1.0, at_T);
  EXPECT_EQ(fast.sdp_time_scale, 1.0);
  const double ratio = fast.rotation_rate / d.rotation_rate;
  EXPECT_GT(ratio, 0.5 / d.sdp_time_scale);
  EXPECT_LT(ratio, 2.0 / d.sdp_time_scale);
}

// A design found in balanced coordinates (design_balanced_after_failure): certified, the
// equations of Theorem 1 re-evaluated in x (check_design), and the independent quad-precision
// rate error of the exported pair in xi (the one the simulator integrates).
void expect_balanced_design_certified(const PrescribedTimeDesign& d) {
  EXPECT_TRUE(d.certificate.valid()) << failure_summary(d.certificate);
  const Residuals r = check_design(d);
  EXPECT_LE(r.sylvester, kRandomResidualBound);
  EXPECT_LE(r.homogeneity, kRandomResidualBound);
  EXPECT_LE(r.GdB, kRandomResidualBound);
  const auto& h = d.xi;
  ASSERT_FALSE(h.empty());
  EXPECT_LE(independent_rate_error(h.A0, h.B, h.KT, Matrix(h.lambda.asDiagonal()), h.PT, d.T),
            Certificate::kResidualTolerance);
}

// A badly scaled state: the plant x~' = A~ x~ + B~ u (an unstable random pair, eigenvalues 3.79,
// 3.17, 1.99, -2.71, entries rounded) in units x = D x~, D = diag(10, 0.01, 0.01, 0.01)
// (tools/plant_audit.py --random-plants 50 --seed 3: rand49_scaled_unstable, rounded). Before,
// the SDP missed its margins at every time scale in x ("the SDP for eq. LMI_Rn failed at every
// time scale tried", measured on main b550c7c) although the same plant designs in x~; now the
// failed design is repeated in the coordinates that equilibrate Part 1's eigenbasis of G_d.
TEST(PrescribedTimeDesign, BadlyScaledStateIsDesignedInBalancedCoordinates) {
  const Matrix A = (Matrix(4, 4) << -0.9, 2400, 2300, 800,  //
                    0.0012, 2.4, -0.3, -0.1,                 //
                    0.0019, -0.7, 0.8, -0.5,                 //
                    -0.0009, 0.8, 0.6, 3.9)
                       .finished();
  const Matrix B = (Matrix(4, 1) << -2, 0.007, 0.005, -0.004).finished();
  const auto d = design_prescribed_time(A, B, 1.0);
  EXPECT_EQ(d.state_scaling.size(), 4);
  expect_balanced_design_certified(d);
}

// A controllable pair in badly scaled units: x~' = A~ x~ + B~ u (a random 2-state pair,
// entries rounded) with x = diag(1e3, 1e-3) x~ (tools/plant_audit.py --random-plants 37 --seed 2:
// rand36_scaled, rounded). The staircase's second singular value (~1e-6) fell below the rank
// test's tolerance 1e-10 ||[A B]|| = 6e-5, and the pair was refused as "uncontrollable: rank of
// the controllability matrix is 1 < 2" (main b550c7c); Osborne's balancing of the pair
// (osborne_scaling) makes it A~, B~, which designs.
TEST(PrescribedTimeDesign, BadlyScaledControllablePairIsNotRefusedAsUncontrollable) {
  const Matrix A = (Matrix(2, 2) << -1.1, 6e5, -1.5e-6, 0.7).finished();
  const Matrix B = (Matrix(2, 1) << -900, -0.0012).finished();
  expect_balanced_design_certified(design_prescribed_time(A, B, 1.0));
  // Exactly uncontrollable pairs are still refused (RejectsUncontrollablePairs): no balancing
  // makes a zero singular value non-zero.
}

// A slowly turning design (the oscillator at T = 1: ~2 rad per T) keeps c = T.
TEST(PrescribedTimeDesign, SlowLoopKeepsTheTimeScaleT) {
  const Matrix A = (Matrix(2, 2) << 0, 1, -1, 0).finished();
  const Matrix B = (Matrix(2, 1) << 0, 1).finished();
  const auto d = design_prescribed_time(A, B, 1.0);
  EXPECT_EQ(d.sdp_time_scale, 1.0);
  EXPECT_LE(d.rotation_rate, 64.0);
}

TEST(PrescribedTimeDesign, RejectsBadSdpTimeScale) {
  const Matrix A = (Matrix(2, 2) << 0, 1, -1, 0).finished();
  const Matrix B = (Matrix(2, 1) << 0, 1).finished();
  for (const double c : {-1.0, std::numeric_limits<double>::infinity(),
                         std::numeric_limits<double>::quiet_NaN()}) {
    DesignOptions o;
    o.sdp_time_scale = c;
    EXPECT_THAT(input_error_message([&] { design_prescribed_time(A, B, 1.0, o); }),
                ::testing::HasSubstr("sdp_time_scale: expected 0 (automatic) or a finite number > 0"));
  }
}

TEST(PrescribedTimeDesign, RejectsUncontrollablePairs) {
  // Two modes, the input reaches only one.
  const Matrix A = (Matrix(2, 2) << 1, 0, 0, 2).finished();
  const Matrix B = (Matrix(2, 1) << 1, 0).finished();
  EXPECT_THAT(input_error_message([&] { design_prescribed_time(A, B, 1.0); }),
              HasSubstr("uncontrollable: rank of the controllability matrix is 1 < 2"));
  // A repeated mode cannot be controlled by a single input (two Jordan blocks of eigenvalue 1).
  const Matrix A3 = (Matrix(3, 3) << 1, 0, 0, 0, 1, 0, 0, 0, 2).finished();
  const Matrix B3 = (Matrix(3, 1) << 1, 1, 1).finished();
  EXPECT_THAT(input_error_message([&] { design_prescribed_time(A3, B3, 1.0); }),
              HasSubstr("rank of the controllability matrix is 2 < 3"));
  // Zero input matrix: B itself has rank 0.
  EXPECT_THAT(input_error_message([&] { design_prescribed_time(A, Matrix::Zero(2, 1), 1.0); }),
              HasSubstr("B: expected full column rank 1, got rank 0"));
}

TEST(PrescribedTimeDesign, RejectsRankDeficientB) {
  const Matrix A = Matrix::Random(3, 3);
  const Matrix B = (Matrix(3, 2) << 1, 2, 2, 4, 0, 0).finished();
  EXPECT_THAT(input_error_message([&] { design_prescribed_time(A, B, 1.0); }),
              HasSubstr("B: expected full column rank 2, got rank 1"));
}

TEST(PrescribedTimeDesign, RejectsWrongSizes) {
  EXPECT_THAT(input_error_message([] { design_prescribed_time(Matrix::Zero(2, 3),
                                                              Matrix::Zero(2, 1), 1.0); }),
              HasSubstr("A: expected a square n x n matrix with n >= 1, got 2x3"));
  EXPECT_THAT(input_error_message([] { design_prescribed_time(Matrix::Zero(0, 0),
                                                              Matrix::Zero(0, 1), 1.0); }),
              HasSubstr("got 0x0"));
  EXPECT_THAT(input_error_message(
                  [] { design_prescribed_time(oscillator_A(), Matrix::Zero(3, 1), 1.0); }),
              HasSubstr("B: expected 2xany, got 3x1"));
  EXPECT_THAT(input_error_message(
                  [] { design_prescribed_time(oscillator_A(), Matrix::Identity(2, 3), 1.0); }),
              HasSubstr("B: expected n x m with 1 <= m <= n = 2, got 2x3"));
  EXPECT_THAT(input_error_message(
                  [] { design_prescribed_time(oscillator_A(), Matrix::Zero(2, 0), 1.0); }),
              HasSubstr("got 2x0"));
  const Matrix K0 = (Matrix(1, 2) << 1, 0).finished();
  const Matrix Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  const Matrix X = (Matrix(2, 2) << 1, -2, -2, 5.5).finished();
  const Matrix K = (Matrix(1, 2) << -5.5, -3).finished();
  const Matrix A = oscillator_A(), B = oscillator_B();
  EXPECT_THAT(input_error_message([&] { complete_design(A, B, 1, Matrix::Zero(2, 2), Gd, X, K); }),
              HasSubstr("K0: expected 1x2, got 2x2"));
  EXPECT_THAT(input_error_message([&] { complete_design(A, B, 1, K0, Matrix::Zero(3, 3), X, K); }),
              HasSubstr("Gd: expected 2x2, got 3x3"));
  EXPECT_THAT(input_error_message([&] { complete_design(A, B, 1, K0, Gd, Matrix::Zero(2, 1), K); }),
              HasSubstr("X: expected 2x2, got 2x1"));
  EXPECT_THAT(input_error_message([&] { complete_design(A, B, 1, K0, Gd, X, Matrix::Zero(1, 3)); }),
              HasSubstr("K: expected 1x2, got 1x3"));
}

TEST(PrescribedTimeDesign, RejectsNonFiniteEntries) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  Matrix A = oscillator_A();
  A(0, 1) = nan;
  EXPECT_THAT(input_error_message([&] { design_prescribed_time(A, oscillator_B(), 1.0); }),
              HasSubstr("A: entry (1, 2) is nan"));
  Matrix B = oscillator_B();
  B(1, 0) = -inf;
  EXPECT_THAT(input_error_message([&] { design_prescribed_time(oscillator_A(), B, 1.0); }),
              HasSubstr("B: entry (2, 1) is -inf"));
  const Matrix K0 = (Matrix(1, 2) << 1, 0).finished();
  const Matrix Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  Matrix X = (Matrix(2, 2) << 1, -2, -2, 5.5).finished();
  const Matrix K = (Matrix(1, 2) << -5.5, -3).finished();
  X(1, 1) = inf;
  EXPECT_THAT(input_error_message(
                  [&] { complete_design(oscillator_A(), oscillator_B(), 1, K0, Gd, X, K); }),
              HasSubstr("X: entry (2, 2) is inf"));
}

TEST(PrescribedTimeDesign, RejectsBadT) {
  for (const double T : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::infinity()}) {
    EXPECT_THAT(input_error_message(
                    [&] { design_prescribed_time(oscillator_A(), oscillator_B(), T); }),
                HasSubstr("T: expected a finite number > 0, got"))
        << "T = " << T;
  }
  const Matrix K0 = (Matrix(1, 2) << 1, 0).finished();
  const Matrix Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  const Matrix X = (Matrix(2, 2) << 1, -2, -2, 5.5).finished();
  const Matrix K = (Matrix(1, 2) << -5.5, -3).finished();
  EXPECT_THAT(input_error_message(
                  [&] { complete_design(oscillator_A(), oscillator_B(), -2, K0, Gd, X, K); }),
              HasSubstr("T: expected a finite number > 0, got -2"));
}

// ----------------------------------------------------------------------------------------------
// Prescribed-time scaling (Theorem 1, part 3).
// ----------------------------------------------------------------------------------------------

TEST(PrescribedTimeDesign, UnitTimeIsUnscaled) {
  const auto d = design_prescribed_time(oscillator_A(), oscillator_B(), 1.0);
  // d(-ln 1) = exp(0) = I exactly (Pade approximant of the zero matrix), so K_T = K and
  // P_T = X^{-1} up to the rounding of the Cholesky solve (relative 1e-14 ~ 50 eps cond X).
  EXPECT_EQ(d.KT, d.K);
  EXPECT_LE((d.PT - d.X.inverse()).norm(), 1e-14 * d.X.inverse().norm());
}

TEST(PrescribedTimeDesign, OscillatorScalingClosedForm) {
  const Matrix K0 = (Matrix(1, 2) << 1, 0).finished();
  const Matrix Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  const Matrix X = (Matrix(2, 2) << 1, -2, -2, 5.5).finished();
  const Matrix K = (Matrix(1, 2) << -5.5, -3).finished();
  for (const double T : {0.1, 0.5, 2.0, 10.0}) {
    const auto d = complete_design(oscillator_A(), oscillator_B(), T, K0, Gd, X, K);
    // d(-ln T) = diag(T^-2, T^-1) for G_d = diag(2, 1).
    const Matrix dT = (Matrix(2, 2) << 1 / (T * T), 0, 0, 1 / T).finished();
    const Matrix KT = K * dT;
    const Matrix PT = dT * X.inverse() * dT;
    // The Pade matrix exponential of a diagonal matrix is accurate to a few eps relative per
    // entry (1e-13 relative allows ~500 eps for the squarings at T = 0.1, ||ln T G_d|| = 4.6).
    EXPECT_LE((d.KT - KT).norm(), 1e-13 * KT.norm()) << "T = " << T;
    EXPECT_LE((d.PT - PT).norm(), 1e-13 * PT.norm()) << "T = " << T;
    // The certificate of the scaled gains (time-scaled plant, X_T = P_T^{-1}) holds for every T,
    // and the unit-time one is that of the paper's (X, K) themselves.
    EXPECT_TRUE(d.certificate.valid()) << ::testing::PrintToString(d.certificate.failures());
    EXPECT_TRUE(d.certificate_unit_time.valid());
    EXPECT_EQ(d.certificate_unit_time.residual_lmi, 0.0);
  }
}

// From eq. hom_A0: d(s) A0 = e^s A0 d(s) and d(s) B = e^s B. With d_T = d(-ln T) this gives
// d_T (A0 + B K_T) d_T^{-1} = (A0 + B K) / T, so eq. LMI_Rn transforms into the prescribed-time
// identity  P_T (A0 + B K_T) + (A0 + B K_T)^T P_T + (P_T G_d + G_d^T P_T) / T = 0,
// i.e. the homogeneous norm induced by P_T decreases at rate exactly 1/T.
TEST(PrescribedTimeDesign, PrescribedTimeIdentity) {
  std::mt19937 rng(5);
  for (const int n : {3, 5}) {
    const auto [A, B] = random_pair(n, 1, rng);
    for (const double T : {0.25, 1.0, 3.0}) {
      const auto d = design_prescribed_time(A, B, T);
      const Matrix Acl = d.A0 + d.B * d.KT;
      const Matrix L = d.PT * Acl + Acl.transpose() * d.PT +
                       (d.PT * d.Gd + d.Gd.transpose() * d.PT) / T;
      const double scale = 2.0 * d.PT.norm() * (Acl.norm() + d.Gd.norm() / T);
      // d_T has condition T^{+-(k-1)} (k = n here, up to 3^4 = 81 at n = 5), so the identity
      // holds to eps * cond(X) * 81^2-ish relative; 1e-9 is generous (measured ~1e-13).
      EXPECT_LE(L.norm() / scale, 1e-9) << "n = " << n << ", T = " << T;
      // K_T computed independently: d(-ln T) from the eigen-decomposition of G_d, whose
      // spectrum is {1, .., n} (single input: all blocks of size 1, so G_d is diagonalisable
      // with distinct eigenvalues and EigenSolver's eigenvectors are reliable).
      Eigen::EigenSolver<Matrix> es(d.Gd);
      const Eigen::MatrixXcd V = es.eigenvectors();
      Eigen::VectorXcd e(n);
      for (int i = 0; i < n; ++i) e(i) = std::exp(-std::log(T) * es.eigenvalues()(i));
      const Matrix dT = (V * e.asDiagonal() * V.inverse()).real();
      // Agreement of two ways of computing exp: limited by cond(V) (here < 1e3) times eps times
      // ||d_T|| growth; 1e-10 relative.
      EXPECT_LE((d.KT - d.K * dT).norm(), 1e-10 * (d.K.norm() * dT.norm())) << "T = " << T;
    }
  }
}

}  // namespace
}  // namespace ptsim::design
