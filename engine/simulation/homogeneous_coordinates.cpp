#include "simulation/homogeneous_coordinates.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "math/dilation.hpp"

namespace ptsim::simulation {

namespace {

// Eigenvalue snapping: the designs of ptsim::design have lambda in {1, ..., k}; a user-given G_d
// whose eigenvalues are integers to within this tolerance gets them exactly.
constexpr double kIntegerEigenvalueTolerance = 1e-9;

// G_d = V diag(lambda) V^{-1}: from the design's block structure when it carries one (every
// design computed by ptsim::design), else from the numerical eigensolver of math::Dilation.
design::GeneratorEigenbasis generator_eigenbasis(const design::PrescribedTimeDesign& d) {
  design::GeneratorEigenbasis e;
  if (design::structured_eigenbasis(d, e)) return e;
  const math::Dilation dilation(d.Gd);
  if (!dilation.diagonalizable())
    throw math::InputError(
        "design.Gd: the simulator needs a generator that is diagonalisable with a real spectrum "
        "(every design computed by ptsim is); this one is not");
  e.V = dilation.eigenvectors();
  e.V_inv = dilation.eigenvectors_inverse();
  e.lambda = dilation.eigenvalues();
  for (Eigen::Index i = 0; i < e.lambda.size(); ++i) {
    const double k = std::round(e.lambda[i]);
    if (std::abs(e.lambda[i] - k) <= kIntegerEigenvalueTolerance) e.lambda[i] = k;
  }
  return e;
}


// The representation in xi of a design given in x (complete_design): Phi from the eigenbasis,
// scaled so that P_T has a unit diagonal in xi (then the components of theta on the unit sphere
// theta^T P theta = 1 are O(1) whatever T is, P_T scaling like d(-ln T)^2, and one absolute
// tolerance suits them all). The matrices are formed in long double from the design's double
// matrices and the double Phi, with Phi's exact inverse (in long double), and rounded once: a
// similarity (congruence for P_T) leaves the settling-rate error unchanged, so what the simulator
// integrates is as accurate as the given pair plus the rounding of its own entries, whatever
// cond(Phi) is (measured: forming them in double lost ~eps cond(Phi) cond(P_T), 1.1e-8 on the
// fast-mode plant). A computed design carries this representation already, formed and refined in
// xi itself (design::HomogeneousRepresentation), and it is used as is.
design::HomogeneousRepresentation representation_in_xi(const design::PrescribedTimeDesign& d) {
  if (!d.xi.empty()) return d.xi;
  const design::GeneratorEigenbasis basis = generator_eigenbasis(d);
  design::HomogeneousRepresentation h;
  h.Phi = basis.V;
  h.lambda = basis.lambda;
  const Matrix P0 = h.Phi.transpose() * d.PT * h.Phi;
  for (Eigen::Index i = 0; i < h.Phi.cols(); ++i) {
    if (!(P0(i, i) > 0.0)) {
      std::ostringstream msg;
      msg << "design: P_T is not positive definite in the eigenbasis of Gd (diagonal entry " << i
          << " of Phi^T P_T Phi is " << P0(i, i) << ")";
      throw math::InputError(msg.str());
    }
    h.Phi.col(i) /= std::sqrt(P0(i, i));
  }
  using design::ExtendedMatrix;
  const ExtendedMatrix Phi_l = h.Phi.cast<long double>();
  const ExtendedMatrix Phi_inv_l = Phi_l.fullPivLu().inverse();
  h.Phi_inv = Phi_inv_l.cast<double>();
  h.A0 = ExtendedMatrix(Phi_inv_l * d.A0.cast<long double>() * Phi_l).cast<double>();
  h.B = ExtendedMatrix(Phi_inv_l * d.B.cast<long double>()).cast<double>();
  h.K0 = ExtendedMatrix(d.K0.cast<long double>() * Phi_l).cast<double>();
  h.KT = ExtendedMatrix(d.KT.cast<long double>() * Phi_l).cast<double>();
  // Symmetrised through a temporary: in place, Eigen would read entries of the transpose that the
  // same assignment has already overwritten (aliasing) and leave a quarter of the asymmetry.
  const ExtendedMatrix PT_xi = Phi_l.transpose() * d.PT.cast<long double>() * Phi_l;
  h.PT = ExtendedMatrix(0.5L * (PT_xi + PT_xi.transpose())).cast<double>();
  return h;
}

}  // namespace

HomogeneousCoordinates HomogeneousCoordinates::from_design(const design::PrescribedTimeDesign& d) {
  const design::HomogeneousRepresentation h = representation_in_xi(d);
  HomogeneousCoordinates c;
  c.Phi = h.Phi;
  c.Phi_inv = h.Phi_inv;
  c.lambda = h.lambda;
  const Eigen::Index n = c.lambda.size();
  Matrix A0 = h.A0;
  Matrix B = h.B;
  // Non-finite entries would pass the comparisons below unnoticed (std::max ignores a NaN).
  if (!(A0.allFinite() && B.allFinite() && h.K0.allFinite() && h.KT.allFinite() &&
        h.PT.allFinite()))
    throw math::InputError("design: the matrices in the simulator's coordinates are not finite");
  const double a0_scale = std::max(1.0, A0.norm()), b_scale = std::max(1.0, B.norm());
  for (Eigen::Index i = 0; i < n; ++i) {
    for (Eigen::Index j = 0; j < n; ++j)
      if (std::abs(c.lambda[i] - c.lambda[j] - 1.0) > kIntegerEigenvalueTolerance) {
        c.removed_A0 = std::max(c.removed_A0, std::abs(A0(i, j)) / a0_scale);
        A0(i, j) = 0.0;
      }
    if (std::abs(c.lambda[i] - 1.0) > kIntegerEigenvalueTolerance)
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
  c.gains.K0 = h.K0;
  c.gains.KT = h.KT;
  c.gains.PT = h.PT;
  c.gains.Gd = c.lambda.asDiagonal();
  c.gains.T = d.T;
  c.A = A0 - c.B * c.gains.K0;
  c.linear_cancellation = d.T * (c.B * c.gains.K0).norm();
  c.settling_rate_error =
      design::settling_rate_error(A0, c.B, c.gains.KT, c.gains.Gd, c.gains.PT, c.gains.T);
  return c;
}

control::ControllerOptions HomogeneousCoordinates::law_options(
    const control::ControllerOptions& options) const {
  control::ControllerOptions in_xi = options;
  if (in_xi.kind == control::ControllerKind::linear) in_xi.linear_gain = options.linear_gain * Phi;
  return in_xi;
}

void HomogeneousCoordinates::certify_integrated(design::PrescribedTimeDesign& design,
                                                std::string& rejection) {
  rejection.clear();
  try {
    design.certificate.settling_rate_error_integrated = from_design(design).settling_rate_error;
  } catch (const math::InputError& e) {
    design.certificate.settling_rate_error_integrated = std::numeric_limits<double>::infinity();
    rejection = e.what();
  }
}

}  // namespace ptsim::simulation
