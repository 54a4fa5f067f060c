#include "simulation/homogeneous_coordinates.hpp"

#include <cmath>
#include <sstream>

#include "math/dilation.hpp"

namespace ptsim::simulation {

HomogeneousCoordinates HomogeneousCoordinates::from_design(const design::PrescribedTimeDesign& d) {
  const math::Dilation dilation(d.Gd);
  if (!dilation.diagonalizable())
    throw math::InputError(
        "design.Gd: the simulator needs a generator that is diagonalisable with a real spectrum "
        "(every design computed by ptsim is); this one is not");
  HomogeneousCoordinates c;
  // Eigenvectors are defined up to scale: scale them so that P_T in xi has a unit diagonal. Then
  // the components of theta on the unit sphere theta^T P theta = 1 are O(1) whatever T is (P_T
  // scales like d(-ln T)^2), and one absolute tolerance suits them all.
  c.Phi = dilation.eigenvectors();
  const Matrix P0 = c.Phi.transpose() * d.PT * c.Phi;
  for (Eigen::Index i = 0; i < c.Phi.cols(); ++i) c.Phi.col(i) /= std::sqrt(P0(i, i));
  c.Phi_inv = c.Phi.inverse();
  c.lambda = dilation.eigenvalues();
  for (Eigen::Index i = 0; i < c.lambda.size(); ++i) {
    const double k = std::round(c.lambda[i]);
    if (std::abs(c.lambda[i] - k) <= 1e-9) c.lambda[i] = k;
  }
  const Eigen::Index n = c.lambda.size();
  Matrix A0 = c.Phi_inv * d.A0 * c.Phi;
  Matrix B = c.Phi_inv * d.B;
  const double a0_scale = std::max(1.0, A0.norm()), b_scale = std::max(1.0, B.norm());
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j)
      if (std::abs(c.lambda[i] - c.lambda[j] - 1.0) > 1e-9) {
        c.removed_A0 = std::max(c.removed_A0, std::abs(A0(i, j)) / a0_scale);
        A0(i, j) = 0.0;
      }
    if (std::abs(c.lambda[i] - 1.0) > 1e-9)
      for (Eigen::Index j = 0; j < B.cols(); ++j) {
        c.removed_B = std::max(c.removed_B, std::abs(B(i, j)) / b_scale);
        B(i, j) = 0.0;
      }
  }
  if (c.removed_A0 > kStructureTolerance || c.removed_B > kStructureTolerance) {
    std::ostringstream msg;
    msg << "design: A0 Gd = (Gd - I) A0 and Gd B = B (eq. hom_A0) are violated: entries of relative "
           "size "
        << std::max(c.removed_A0, c.removed_B) << " (A0: " << c.removed_A0
        << ", B: " << c.removed_B << ") would have to be zero, tolerance " << kStructureTolerance;
    throw math::InputError(msg.str());
  }
  c.B = B;
  c.gains.K0 = d.K0 * c.Phi;
  c.gains.KT = d.KT * c.Phi;
  c.gains.PT = c.Phi.transpose() * d.PT * c.Phi;
  c.gains.PT = 0.5 * (c.gains.PT + c.gains.PT.transpose());
  c.gains.Gd = c.lambda.asDiagonal();
  c.gains.T = d.T;
  c.A = A0 - c.B * c.gains.K0;
  return c;
}

}  // namespace ptsim::simulation
