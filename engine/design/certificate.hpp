#pragma once
// Certificate of a prescribed-time design: the residual of every equation of Theorem 1 (parts 1-2)
// and the margins of every inequality, computed from the matrices alone (independently of how
// they were found). Residuals are Frobenius norms relative to max(1, scale of the data).

#include <optional>
#include <string>
#include <vector>

#include "math/linalg.hpp"

namespace ptsim::design {

// Extended precision (the 64-bit mantissa of x87 long double) for the computations whose rounding
// would otherwise be amplified by cond(X): the certificate's rate errors and the design's
// projection of eq. LMI_Rn.
using ExtendedMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

struct Certificate {
  // eq. Y_0G_0
  double residual_sylvester = 0;     // ||A G0 - G0 A + B Y0 - A|| / max(1, ||A||)
  double residual_G0B = 0;           // ||G0 B|| / max(1, ||B||)
  // eq. hom_A0
  double residual_homogeneity = 0;   // ||A0 G_d - (G_d - I) A0|| / max(1, ||A0|| ||G_d||)
  double residual_GdB = 0;           // ||G_d B - B|| / max(1, ||B||)
  // eq. LMI_Rn (equality part)
  double residual_lmi = 0;           // ||A0 X + X A0^T + BY + Y^T B^T + G_d X + X G_d^T|| / scale,
                                     // scale = max(1, 2 (||A0|| ||X|| + ||B|| ||Y|| + ||G_d|| ||X||)),
                                     // the size of the terms summed (their rounding level)
  double residual_K = 0;             // ||K X - Y|| / max(1, ||Y||)
  double residual_symmetry_X = 0;    // ||X - X^T|| / max(1, ||X||) (X = X^T required)
  // inequalities
  double lambda_min_X = 0;           // > 0 required
  double lambda_min_GdX = 0;         // lambda_min(G_d X + X G_d^T) > 0 required
  double min_real_eig_Gd = 0;        // > 0 required (anti-Hurwitz)
  double max_abs_real_eig_M = 0;     // max |Re eig(M)| / max(1, ||M||), M = A0 + B K + G_d:
                                     // purely imaginary spectrum expected (M X + X M^T = 0)
  // Settling-rate error (see settling_rate_error below): the relative error of the rate
  // d||x||_d/dt = -1/T that Theorem 1, part 3 predicts. certify() computes it from (X, K) as given;
  // in PrescribedTimeDesign::certificate it is that of the exported pair (P_T, K_T): for a design
  // computed by ptsim the pair in the simulator's coordinates xi (PrescribedTimeDesign::xi, with
  // x = Phi xi), for gains given in x (complete_design) the pair in x.
  double settling_rate_error = 0;
  // The same for (P_T, K_T) in x coordinates, rounded there (PrescribedTimeDesign::KT, PT, the
  // exported pair in x; no simulator integrates it: all of them work in xi). Equal to
  // settling_rate_error for complete_design; for a computed design it is reported only (it can be
  // far larger: ~eps cond(P_T) in x, see HomogeneousRepresentation).
  std::optional<double> settling_rate_error_x;
  // The same for the representation the simulator integrates (the xi coordinates of
  // simulation::HomogeneousCoordinates), when it has been computed (ptsim design does).
  std::optional<double> settling_rate_error_integrated;
  // conditioning
  double cond_X = 0;
  double cond_G0_minus_I = 0;        // finite required (G0 - I invertible)
  double cond_eigenbasis_Gd = 0;     // cond(V), G_d = V diag V^{-1}, V with an orthonormal basis
                                     // of each eigenspace; infinity if G_d is not diagonalisable

  // Thresholds used by valid(): residuals and settling-rate errors <= residual_tolerance, margins
  // > 0, and
  // max_abs_real_eig_M <= sqrt(residual_tolerance) (see certificate.cpp for why the square root).
  static constexpr double kResidualTolerance = 1e-9;
  bool valid(double residual_tolerance = kResidualTolerance) const;
  // Names of the failing checks (empty if valid).
  std::vector<std::string> failures(double residual_tolerance = kResidualTolerance) const;
};

// One line for a design that fails its certificate: the failing checks (each followed by "; "), the achieved
// settling-rate errors (exported pair and, when computed, the simulator's coordinates) against
// the tolerance, and the conditioning (cond(P_T^{-1}) and the eigenbasis of G_d).
std::string failure_summary(const Certificate& c);

// Computes every field from the design's matrices. Throws math::InputError for inconsistent
// sizes (n from A, m from B) or non-finite entries.
Certificate certify(const math::Matrix& A, const math::Matrix& B, const math::Matrix& G0,
                    const math::Matrix& Y0, const math::Matrix& Gd, const math::Matrix& K0,
                    const math::Matrix& X, const math::Matrix& Y, const math::Matrix& K);

// Settling-rate error of a feedback u = K0 x + K_T pi(x) with the norm ||x|| = sqrt(x^T P x):
//   S = P A0 + A0^T P + P B K_T + K_T^T B^T P + (P G_d + G_d^T P) / T,
//   rate error = max |lambda(S, P)| / min lambda((P G_d + G_d^T P) / T, P),
// lambda(., P) the generalised eigenvalues (of P^{-1/2} . P^{-1/2}). Theorem 1, part 3 gives
// d||x||_d/dt = -1/T exactly when S = 0 (eq. LMI_Rn scaled to time T, see
// prescribed_time_design.hpp); along the flow d||x||_d/dt = -(1/T)(1 + e), |e| <= rate error, so
// the settling time is within T (1 +- rate error). Evaluated in long double (the 64-bit mantissa
// of x87 extended precision) from the double matrices as given, so that the number measures the
// matrices, not the rounding of its own evaluation (which would be ~eps cond(P) in double).
// Returns infinity if P is not positive definite.
double settling_rate_error(const math::Matrix& A0, const math::Matrix& B, const math::Matrix& KT,
                           const math::Matrix& Gd, const math::Matrix& P, double T);

}  // namespace ptsim::design
