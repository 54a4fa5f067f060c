// Tests of the consistent discretization's reachability test (control/sampled_feedback.cpp): a
// sampled pair that fails it is refused with a message that says why, with the numbers.
// Ground truths:
//  - closed form: for the paper's oscillator A = [0 1; -1 0] at h = pi, e^{Ah} = -I, so the
//    2-step reachability matrix [e^{Ah} Bd, Bd] = [-Bd, Bd] has rank 1: h (lambda_1 - lambda_2)
//    = 2 pi i, a pathological period (Kalman-Ho-Narendra);
//  - closed form: a chain of n integrators has only the eigenvalue 0, so no period is
//    pathological and every h gives a reachable pair in exact arithmetic; its ZOH pair is
//    (e^{Ah})_{ij} = h^{j-i}/(j-i)!, (e^{Akh} Bd)_i = ((k+1)^p - k^p) h^p / p! with p = n - i + 1,
//    whose singular values are computed here in long double, independently of the engine's
//    math::zero_order_hold and of its double-precision SVD.

#include "control/sampled_feedback.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <regex>
#include <string>

#include <Eigen/SVD>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "design_gains.hpp"

namespace ptsim::control {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

using testing::gains_of;

std::string refusal(const design::PrescribedTimeDesign& d, double h) {
  try {
    make_sampled_feedback(SamplingScheme::consistent, h, ControllerOptions{}, gains_of(d), d.A,
                          d.B, 0);
  } catch (const math::InputError& e) {
    return e.what();
  }
  return "";
}

// h = pi on the oscillator (T = 4 >= h): refused as pathological, naming the eigenvalues +-i.
TEST(SampledFeedback, PathologicalPeriodIsNamedAsSuch) {
  const auto d = design::paper_oscillator_design(4.0);
  const std::string what = refusal(d, math::kPi);
  EXPECT_THAT(what, HasSubstr("sampling.period"));
  EXPECT_THAT(what, HasSubstr("pathological"));
  EXPECT_THAT(what, HasSubstr("differ by 1 times 2 pi i / h"));
}

// Four integrators at h = 1e-4 (T = 1): reachable for every h, but sigma_min / sigma_max of R_4 is
// ~1e-12, below the scheme's 1e-10. The refusal must not call h pathological (it was, before),
// and the ratio it reports must be the long-double closed form's to 1 %: the message prints 3
// digits (5e-3), and the engine's double SVD resolves sigma_min to ~eps sigma_max, ~1e-4 of it.
TEST(SampledFeedback, IllConditionedPairIsNotCalledPathologicalAndReportsItsConditioning) {
  const int n = 4;
  const double h = 1e-4;
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1.0;
  B(n - 1, 0) = 1.0;
  const auto d = design::design_prescribed_time(A, B, 1.0);
  const std::string what = refusal(d, h);
  EXPECT_THAT(what, HasSubstr("sampling.period"));
  EXPECT_THAT(what, HasSubstr("not numerically"));
  EXPECT_THAT(what, Not(HasSubstr("pathological")));

  LMatrix R(n, n);  // columns e^{A (n-1-c) h} Bd, c = 0..n-1 (u_k's coefficient first)
  for (int c = 0; c < n; ++c) {
    const int k = n - 1 - c;
    for (int i = 0; i < n; ++i) {
      const int p = n - i;  // 0-based row i: p = n - i
      long double fact = 1;
      for (int q = 2; q <= p; ++q) fact *= q;
      R(i, c) = (std::pow(static_cast<long double>(k + 1), p) - std::pow(static_cast<long double>(k), p)) *
                std::pow(static_cast<long double>(h), p) / fact;
    }
  }
  const auto sv = Eigen::JacobiSVD<LMatrix>(R).singularValues();
  const double expected = static_cast<double>(sv[n - 1] / sv[0]);
  ASSERT_LT(expected, 1e-10);  // the premise: below the scheme's threshold

  std::smatch m;
  ASSERT_TRUE(std::regex_search(what, m, std::regex("reachability matrix is ([0-9.e+-]+) times")))
      << what;
  EXPECT_NEAR(std::stod(m[1]), expected, 1e-2 * expected) << what;
}

}  // namespace
}  // namespace ptsim::control
