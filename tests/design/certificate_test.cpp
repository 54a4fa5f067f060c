// Tests of certify() and Certificate::valid()/failures() on hand-computed designs.
//
// Ground truth: the paper's Numerical Example (harmonic oscillator with K0 = (1 0),
// G_d = diag(2, 1), X = [1 -2; -2 5.5], K = (-5.5 -3)), whose every certificate field is
// computed by hand below, and small matrices with known eigenstructure.

#include "design/certificate.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace ptsim::design {
namespace {

using math::Matrix;
using ::testing::Contains;
using ::testing::HasSubstr;

struct Paper {
  Matrix A = (Matrix(2, 2) << 0, 1, -1, 0).finished();
  Matrix B = (Matrix(2, 1) << 0, 1).finished();
  Matrix K0 = (Matrix(1, 2) << 1, 0).finished();
  Matrix Gd = (Matrix(2, 2) << 2, 0, 0, 1).finished();
  Matrix G0 = (Matrix(2, 2) << -1, 0, 0, 0).finished();  // I - G_d
  Matrix Y0 = (Matrix(1, 2) << -2, 0).finished();         // K0 (G0 - I)
  Matrix X = (Matrix(2, 2) << 1, -2, -2, 5.5).finished();
  Matrix K = (Matrix(1, 2) << -5.5, -3).finished();
  Matrix Y = (Matrix(1, 2) << 0.5, -5.5).finished();      // K X

  Certificate certify() const { return design::certify(A, B, G0, Y0, Gd, K0, X, Y, K); }
};

TEST(Certificate, PaperExampleHandComputedFields) {
  const Paper p;
  const Certificate c = p.certify();
  // Small integers and halves: every product and sum is exact, the residuals are exactly zero.
  EXPECT_EQ(c.residual_sylvester, 0.0);
  EXPECT_EQ(c.residual_G0B, 0.0);
  EXPECT_EQ(c.residual_homogeneity, 0.0);
  EXPECT_EQ(c.residual_GdB, 0.0);
  EXPECT_EQ(c.residual_lmi, 0.0);
  EXPECT_EQ(c.residual_K, 0.0);
  EXPECT_EQ(c.residual_symmetry_X, 0.0);
  // Eigenvalues of symmetric 2x2 matrices by hand; symmetric eigenvalues are computed to a few
  // eps times the norm (1e-14 absolute for norms <= 15).
  EXPECT_NEAR(c.lambda_min_X, (6.5 - std::sqrt(36.25)) / 2, 1e-14);  // X
  EXPECT_NEAR(c.lambda_min_GdX, (15 - std::sqrt(193.0)) / 2, 1e-14);  // [4 -6; -6 11]
  EXPECT_NEAR(c.cond_X, (6.5 + std::sqrt(36.25)) / (6.5 - std::sqrt(36.25)), 1e-12);
  EXPECT_NEAR(c.min_real_eig_Gd, 1.0, 1e-15);
  // G0 - I = -G_d = diag(-2, -1): condition 2; G_d is diagonal: its eigenbasis is orthonormal.
  EXPECT_NEAR(c.cond_G0_minus_I, 2.0, 1e-15);
  EXPECT_NEAR(c.cond_eigenbasis_Gd, 1.0, 1e-14);
  // M = A0 + B K + G_d = [2 1; -5.5 -2]: trace 0, det 1.5, eigenvalues +-i sqrt(1.5). The QR
  // algorithm on a 2x2 matrix gives the real parts to a few eps * ||M|| (~6): 1e-14.
  EXPECT_LE(c.max_abs_real_eig_M, 1e-14);
  // M X + X M^T = 0 exactly (small integers and halves): no settling-rate error.
  EXPECT_EQ(c.settling_rate_error, 0.0);
  EXPECT_FALSE(c.settling_rate_error_integrated.has_value());
  EXPECT_TRUE(c.valid());
  EXPECT_TRUE(c.failures().empty());
}

// Closed form of the settling-rate error for the paper's gains with A0 shifted by eps I: then
// S = 2 eps P, every lambda(S, P) is 2 eps, and lambda(P G_d + G_d^T P, P) =
// lambda(G_d X + X G_d^T, X) are the roots of det([4 -6; -6 11] - mu X) = 1.5 mu^2 - 9 mu + 8,
// the smaller (9 - sqrt 33) / 3; so the rate error is 6 eps T / (9 - sqrt 33) (T scales the
// denominator (P G_d + G_d^T P) / T). Relative tolerance 1e-9: the long-double evaluation is exact
// to ~1e-18 relative, but P = X^{-1} = [5.5 2; 2 1] / 1.5 is rounded to double (1e-16) and the
// exact design's own part of S cancels only to that level, i.e. ~1e-16 / eps of the shift.
TEST(Certificate, SettlingRateErrorClosedForm) {
  const Paper p;
  const Matrix P = (Matrix(2, 2) << 5.5, 2, 2, 1).finished() / 1.5;
  const Matrix A0 = p.A + p.B * p.K0;
  for (const double T : {1.0, 0.5}) {
    // At time T the gain is K_T = K d(-ln T) and P_T = d(-ln T) P d(-ln T) (G_d diagonal here).
    const Matrix dT = (Matrix(2, 2) << std::pow(T, 2), 0, 0, T).finished().inverse();
    const Matrix KT = p.K * dT, PT = dT * P * dT;
    EXPECT_LE(settling_rate_error(A0, p.B, KT, p.Gd, PT, T), 1e-15) << "T = " << T;
    for (const double eps : {1e-6, 1e-3}) {
      const Matrix shifted = A0 + eps * Matrix::Identity(2, 2);
      const double expected = 6.0 * eps * T / (9.0 - std::sqrt(33.0));
      EXPECT_NEAR(settling_rate_error(shifted, p.B, KT, p.Gd, PT, T), expected, 1e-9 * expected)
          << "T = " << T << ", eps = " << eps;
    }
  }
  // Not positive definite: infinity, which fails every check.
  EXPECT_EQ(settling_rate_error(A0, p.B, p.K, p.Gd, -P, 1.0),
            std::numeric_limits<double>::infinity());
}

// A rate error above the tolerance fails the certificate by name, for either representation.
TEST(Certificate, SettlingRateErrorIsChecked) {
  Certificate c = Paper{}.certify();
  c.settling_rate_error = 1e-5;
  EXPECT_THAT(c.failures(), Contains(HasSubstr("settling_rate_error")));
  c = Paper{}.certify();
  c.settling_rate_error_integrated = 1e-5;
  EXPECT_THAT(c.failures(), Contains(HasSubstr("settling_rate_error_integrated")));
  c.settling_rate_error_integrated = 1e-12;
  EXPECT_TRUE(c.valid());
}

TEST(Certificate, WrongGainFails) {
  Paper p;
  p.K = (Matrix(1, 2) << -5.5, -2).finished();
  p.Y = p.K * p.X;
  const Certificate c = p.certify();
  // LMI residual by hand: the (2,2) entry changes by 2 * (B dK X)_22 = 2 * (1 * 5.5) = 11, the
  // (1,2) entry by (dK X)_1 = -2: ||.||_F = sqrt(11^2 + 2 * 2^2) = sqrt(129); scale is
  // 2 (||A0|| ||X|| + ||B|| ||Y|| + ||G_d|| ||X||).
  const double scale = 2 * (1.0 * p.X.norm() + p.Y.norm() + std::sqrt(5.0) * p.X.norm());
  EXPECT_NEAR(c.residual_lmi, std::sqrt(129.0) / scale, 1e-14);
  // M = [2 1; -5.5 -1]: trace 1, det 3.5: eigenvalues 0.5 +- i sqrt(3.25), real part 0.5.
  const double normM = std::sqrt(4 + 1 + 30.25 + 1);
  EXPECT_NEAR(c.max_abs_real_eig_M, 0.5 / normM, 1e-14);
  // Settling-rate error by hand: L = M X + X M^T = [0 -2; -2 11] (the change B dK X + X dK^T B^T),
  // det(L - mu X) = 1.5 mu^2 - 3 mu - 4, largest |mu| = (3 + sqrt 33) / 3; over the smallest
  // lambda(G_d X + X G_d^T, X) = (9 - sqrt 33) / 3 (see SettlingRateErrorClosedForm). Long-double
  // evaluation of exact data: 1e-14 relative.
  const double rate = (3.0 + std::sqrt(33.0)) / (9.0 - std::sqrt(33.0));
  EXPECT_NEAR(c.settling_rate_error, rate, 1e-14 * rate);
  EXPECT_FALSE(c.valid());
  const auto f = c.failures();
  EXPECT_THAT(f, Contains(HasSubstr("residual_lmi")));
  EXPECT_THAT(f, Contains(HasSubstr("max_abs_real_eig_M")));
  EXPECT_THAT(f, Contains(HasSubstr("settling_rate_error")));
  EXPECT_EQ(f.size(), 3u) << ::testing::PrintToString(f);
}

TEST(Certificate, InconsistentYIsReported) {
  Paper p;
  p.Y(0, 0) += 1.0;  // K X != Y
  const auto f = p.certify().failures();
  EXPECT_THAT(f, Contains(HasSubstr("residual_K")));
}

TEST(Certificate, NonSymmetricXIsReported) {
  Paper p;
  p.X(0, 1) += 1e-3;
  p.Y = p.K * p.X;
  const auto f = p.certify().failures();
  EXPECT_THAT(f, Contains(HasSubstr("residual_symmetry_X")));
}

TEST(Certificate, IndefiniteXAndNonDilationAreReported) {
  Paper p;
  p.X = -p.X;
  p.Y = p.K * p.X;  // the equality is linear in (X, Y): it still holds
  auto c = p.certify();
  EXPECT_EQ(c.residual_lmi, 0.0);
  EXPECT_THAT(c.failures(), Contains(HasSubstr("lambda_min_X")));
  EXPECT_THAT(c.failures(), Contains(HasSubstr("lambda_min_GdX")));

  Paper q;
  q.Gd = (Matrix(2, 2) << 2, 0, 0, -1).finished();
  q.G0 = Matrix::Identity(2, 2) - q.Gd;
  c = q.certify();
  EXPECT_NEAR(c.min_real_eig_Gd, -1.0, 1e-15);
  EXPECT_THAT(c.failures(), Contains(HasSubstr("min_real_eig_Gd")));
}

TEST(Certificate, SingularG0MinusIIsReported) {
  Paper p;
  p.G0 = (Matrix(2, 2) << 1, 0, 0, 0).finished();  // G0 - I = diag(0, -1)
  const Certificate c = p.certify();
  EXPECT_TRUE(std::isinf(c.cond_G0_minus_I));
  EXPECT_THAT(c.failures(), Contains(HasSubstr("cond_G0_minus_I")));
}

TEST(Certificate, EigenbasisConditionOfGd) {
  Paper p;
  // A Jordan block is not diagonalisable.
  p.Gd = (Matrix(2, 2) << 1, 1, 0, 1).finished();
  EXPECT_TRUE(std::isinf(p.certify().cond_eigenbasis_Gd));
  // A repeated semisimple eigenvalue: G = [1 0 1; 0 1 0; 0 0 2] has eigenspaces span(e1, e2)
  // (orthonormal basis) and span((1, 0, 1)/sqrt 2). cond(V) is invariant under the choice of
  // orthonormal basis within each eigenspace (V -> V diag(U_1, U_2) with unitary U_i leaves the
  // singular values unchanged), so the value is that of the hand-built V.
  Matrix G3(3, 3);
  G3 << 1, 0, 1, 0, 1, 0, 0, 0, 2;
  Matrix V(3, 3);
  V << 1, 0, 1 / std::sqrt(2.0), 0, 1, 0, 0, 0, 1 / std::sqrt(2.0);
  const Matrix Z3 = Matrix::Zero(1, 3), I3 = Matrix::Identity(3, 3);
  const Matrix B3 = (Matrix(3, 1) << 0, 0, 1).finished();
  const Certificate c = certify(Matrix::Zero(3, 3), B3, I3 - G3, Z3, G3, Z3, I3, Z3, Z3);
  // Both are SVD-based condition numbers of 3x3 matrices with cond ~ 2.4: a few eps.
  EXPECT_NEAR(c.cond_eigenbasis_Gd, math::condition_number(V), 1e-13);
}

TEST(Certificate, NaNFieldFailsValidity) {
  Certificate c = Paper{}.certify();
  ASSERT_TRUE(c.valid());
  c.residual_lmi = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(c.valid());
  c = Paper{}.certify();
  c.lambda_min_X = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(c.valid());
}

TEST(Certificate, ToleranceIsAParameter) {
  Paper p;
  p.K(0, 1) += 1e-7;  // LMI residual ~ 1e-8 relative: fails at 1e-9, passes at 1e-6
  p.Y = p.K * p.X;
  const Certificate c = p.certify();
  EXPECT_GT(c.residual_lmi, Certificate::kResidualTolerance);
  EXPECT_FALSE(c.valid());
  EXPECT_TRUE(c.valid(1e-6)) << ::testing::PrintToString(c.failures(1e-6));
}

TEST(Certificate, RejectsInconsistentShapesAndNonFinite) {
  Paper p;
  EXPECT_THROW(certify(p.A, p.B, p.G0, p.Y0, p.Gd, p.K0, p.X, p.Y, Matrix::Zero(2, 2)),
               math::InputError);
  EXPECT_THROW(certify(p.A, p.B, p.G0, p.Y0, Matrix::Zero(3, 3), p.K0, p.X, p.Y, p.K),
               math::InputError);
  p.X(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(p.certify(), math::InputError);
}

}  // namespace
}  // namespace ptsim::design
