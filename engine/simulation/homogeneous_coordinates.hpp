#pragma once
// The coordinates the simulator integrates in: xi = Phi^{-1} x with Phi the eigenvectors of G_d,
// scaled so that P_T has a unit diagonal in xi, so that G_d = diag(lambda) and d(s) = diag(e^{s lambda_i}).
//
// Why: near the origin the components of xi scale as r^{lambda_i}, r = ||x/||x0|| ||_d; in any
// other basis a component of size r^3 shares digits with one of size r and is lost to rounding.
// And why the structure is enforced: a design computed in floating point satisfies
// A0 G_d = (G_d - I) A0 and G_d B = B (eq. hom_A0) only to ~1e-14, an error that the dilation
// d(-ln r) amplifies as r -> 0. In xi the relations say exactly that (A0)_ij = 0 unless
// lambda_i = lambda_j + 1 and B_i = 0 unless lambda_i = 1; those entries are set to zero here, and
// lambda is snapped to the nearest integer when within 1e-9 (the designs of ptsim::design have
// lambda in {1, ..., k}).
// The eigenbasis: for a design computed by ptsim::design it is built from the design's block
// structure (design::structured_eigenbasis: exact eigenvalues, semisimple by construction, no
// eigensolver); a numerical eigensolver decides repeated eigenvalues poorly and may call such a
// G_d defective. For a user-given G_d (complete_design) the numerical eigensolver is used. The entries removed are reported (a design whose removed entries are
// not small is rejected as not homogeneous). The plant matrix used is A_xi = A0_xi - B_xi K0_xi.

#include <string>

#include "control/controller.hpp"
#include "design/prescribed_time_design.hpp"

namespace ptsim::simulation {

using math::Matrix;
using math::Vector;

struct HomogeneousCoordinates {
  Matrix Phi, Phi_inv;  // x = Phi xi
  Vector lambda;        // G_d in xi: diag(lambda)
  Matrix A, B;          // plant in xi (A = A0 - B K0 with the exact structure)
  control::FeedbackGains gains;  // K0, KT, PT, Gd = diag(lambda), T, all in xi
  double removed_A0 = 0;  // largest |entry| of A0_xi set to zero, relative to ||A0_xi||
  double removed_B = 0;   // largest |entry| of B_xi set to zero, relative to ||B_xi||
  // design::settling_rate_error of the matrices integrated: (A0_xi, B_xi, KT_xi, diag(lambda),
  // PT_xi) as above. The design's certificate reports it (settling_rate_error_integrated).
  double settling_rate_error = 0;
  // T ||B K0||_F in xi: the size, on the time scale of T, of the part of the plant that the linear
  // term K0 x of the feedback cancels (A = A0 - B K0; A0 is the homogeneous part, eq. hom_A0).
  // The closed loop integrates A xi + B u with u = K0 xi + ..., so F = A xi + B u carries the
  // rounding of two terms of size ||B K0 xi|| that cancel, eps T ||B K0|| relative to the loop's
  // own rate: 0 for an integrator chain (K0 = 0), T^2-ish for the paper's oscillator.
  double linear_cancellation = 0;

  // Tolerance above which removed entries mean the design is not homogeneous.
  static constexpr double kStructureTolerance = 1e-8;

  // The law's options in xi: a linear law u = K_lin x is u = (K_lin Phi) xi; the other options
  // are coordinate-free.
  control::ControllerOptions law_options(const control::ControllerOptions& options) const;

  // Throws math::InputError if a user-given G_d is not (numerically) diagonalisable with a real
  // spectrum, or the design
  // violates the homogeneity structure by more than kStructureTolerance.
  static HomogeneousCoordinates from_design(const design::PrescribedTimeDesign& design);

  // design.certificate.settling_rate_error_integrated from from_design(design); +infinity when the
  // simulator's coordinates reject the design (then `rejection` says why, else it is cleared).
  static void certify_integrated(design::PrescribedTimeDesign& design, std::string& rejection);
};

}  // namespace ptsim::simulation
