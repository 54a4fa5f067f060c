#pragma once
// Gain design of Theorem thm:PT_hom_control, parts 1-2, for a controllable pair (A, B), and the
// prescribed-time scaling used by the feedbacks u_pt, u_ct, u_fxt (eqs. PT_hom_control,
// PT_hom_control_robust, FxT_hom_control).
//
// Part 1 (eq. Y_0G_0, gen_Gd, hom_A0), mu = -1:
//   A G0 - G0 A + B Y0 = A,  G0 B = 0,  G_d = I - G0 anti-Hurwitz,  K0 = Y0 (G0 - I)^{-1},
//   A0 = A + B K0  with  A0 G_d = (G_d - I) A0  and  G_d B = B.
// Method (constructive, no search): an orthogonal staircase (controllability-flag) basis Q,
// Q^T B = [B1; 0], Q^T A Q block upper Hessenberg with blocks r_1 = rank B >= r_2 >= ... >= r_k.
// In that basis every solution's generator is block upper triangular with diagonal blocks i*I_{r_i}
// (the flag R_i = range[B, AB, ..., A^{i-1}B] is G_d-invariant and G_d acts on R_i / R_{i-1} as i);
// with W = K0 G (G = G_d in the staircase basis) eq. Y_0G_0 is linear in the strictly upper part N
// of G and W, and is solved as one least-squares problem (Eigen's complete orthogonal
// decomposition, minimum-norm solution); its residual goes into the certificate. The spectrum of
// G_d is {1, ..., k}, k the controllability index, so G_d is diagonalisable with a real spectrum.
//
// Part 2 (eq. LMI_Rn): X = X^T > 0, Y with
//   A0 X + X A0^T + B Y + Y^T B^T + G_d X + X G_d^T = 0,   G_d X + X G_d^T > 0,
// K = Y X^{-1}. In the staircase basis B Y + Y^T B^T fills exactly the first r_1 rows and columns,
// so the equality is (i) a linear constraint on X alone (the trailing block of
// C(X) = A0 X + X A0^T + G_d X + X G_d^T vanishes) and (ii) an explicit formula for Y given X.
// X is found by the semidefinite program (solved by CSDP, Debian's libsdp-dev; at a time scale c,
// A0 -> c A0 in C(X), see below)
//   minimise kappa  s.t.  C(X)_22 = 0,  X >= I,  X <= kappa I,  G_d X + X G_d^T >= I,
// i.e. the best-conditioned X with a unit monotonicity margin. The SDP's X is then projected
// exactly onto the constraint C(X)_22 = 0 and Y is computed from the formula, so the equality holds
// to rounding error, not to the SDP solver's tolerance.
// The equality says M = A0 + B K + G_d satisfies M X + X M^T = 0: M is similar to a skew-symmetric
// matrix and has a purely imaginary spectrum (checked in the certificate).
//
// Prescribed-time scaling (Theorem 1, part 3): K_T = K d(-ln T) and P_T = d(-ln T)^T X^{-1} d(-ln T).
// By eq. hom_A0, d(s) A0 = e^s A0 d(s) and d(s) B = e^s B, so d_T = d(-ln T) gives
// d_T (A0 + B K_T) d_T^{-1} = (A0 + B K) / T and eq. LMI_Rn becomes, with X_T = P_T^{-1},
//   (T A0 + T B K_T + G_d) X_T + X_T (T A0 + T B K_T + G_d)^T = 0:                    (PT-LMI)
// (X_T, K_T) is the eq. LMI_Rn solution of the time-scaled plant (T A, T B) (same G0, Y0, G_d,
// K0). This is what the feedback actually uses, and what `certificate` certifies.
//
// Conditioning and the time scale of the SDP. The best condition number of X in eq. LMI_Rn grows
// super-exponentially with the controllability index k at a fixed time scale (integrator chain,
// T = 1: cond X = 18, 1e3, 1.3e5, 3e7 for n = 2..5; beyond ~1e9 CSDP no longer converges, and a
// matrix with cond > 1/eps cannot be certified in double precision at all): settling a long chain
// in unit time needs states weighted by (k/T)^i. So the SDP is solved for (PT-LMI) at an internal
// time scale c, F_c = c A0 + G_d: first c = T clamped to [c0 / W, c0 W], c0 the plant's own time
// scale (1 / the geometric mean of the staircase couplings ||At_{i+1,i}||) and W = 4^(k-1) (for T
// inside that window X_T is the SDP's X itself, the best-conditioned P_T^{-1} for the requested
// T; beyond it the best-conditioned X_c makes the loop rotate ~c / c0 times per e-fold of
// ||x||_d, or CSDP fails, see time_scales() in the .cpp), and if CSDP fails there, at c 2^{+-j},
// j = 1, 2, ... (sdp_time_scale records the c used). The other quantities follow exactly from the
// dilation: X = d(-ln c) X_c d(-ln c)^T, K = K_c d(ln c), and K_T, P_T from X_c, K_c with
// d(ln(c/T)) directly, never through the (possibly ill-conditioned) unit-time X.

#include <string>
#include <vector>

#include "design/certificate.hpp"
#include "math/linalg.hpp"

namespace ptsim::design {

using math::Matrix;

struct DesignOptions {
  // Relative tolerance of the controllability rank decisions (singular values of the staircase
  // blocks below tol * max(1, ||[A B]||) count as zero).
  double rank_tolerance = 1e-10;
  // Time scale c of the SDP (see above); 0: automatic (T first, then T 2^{+-j}, then smaller c
  // while the rotation rate is high, see PrescribedTimeDesign::rotation_rate).
  double sdp_time_scale = 0.0;
};

// The design in the coordinates the simulator integrates in, x = Phi xi: the eigenbasis of G_d
// (built from the block structure, see structured_eigenbasis), each column scaled so that P_T has
// a unit diagonal in xi. There G_d = diag(lambda), the dilation is diagonal, and eq. hom_A0 says
// exactly that (A0)_ij = 0 unless lambda_i = lambda_j + 1 and B_i = 0 unless lambda_i = 1 (the
// entries are set so). Why the design exports this representation: P_T in xi is far better
// conditioned than in x (random plants with short T: cond P_T 1e8..1e17 in x against 1e2..1e7 in
// xi), and a pair (P_T, K_T) rounded to double carries a settling-rate error ~eps cond(P_T) in
// the coordinates it is rounded in. So eq. (PT-LMI) is projected once more in long double in
// these coordinates (where the correction's rounding is that of a well-conditioned X), K_T and
// P_T are formed there and rounded once, P_T to the nearby doubles that keep the settling rate
// (lyapunov_rounding.hpp); the x-coordinate (P_T, K_T) above are the same design rounded in x
// (to nearest).
struct HomogeneousRepresentation {
  Matrix Phi, Phi_inv;          // x = Phi xi (each rounded once from long double)
  math::Vector lambda;          // G_d in xi: diag(lambda), lambda in {1, ..., k}
  Matrix A0, B, K0, KT, PT;     // A0, B, K0, K_T, P_T in xi
  Matrix XT;                    // X_T = P_T^{-1} in xi (the refined X, rounded once)
  bool empty() const { return Phi.size() == 0; }
};

struct PrescribedTimeDesign {
  Matrix A, B;            // the plant
  double T = 1.0;         // prescribed settling time
  Matrix G0, Y0;          // eq. Y_0G_0
  Matrix Gd;              // generator of the dilation, eq. gen_Gd with mu = -1
  Matrix K0, A0;          // K0 = Y0 (G0 - I)^{-1}, A0 = A + B K0
  Matrix X, Y, K;         // eq. LMI_Rn, K = Y X^{-1} (unit time scale)
  Matrix KT, PT;          // K d(-ln T), d(-ln T)^T X^{-1} d(-ln T)
  std::vector<int> block_sizes;  // staircase block sizes r_1 >= ... >= r_k (k = controllability
                                 // index); empty for complete_design
  // The staircase basis Q (orthogonal) and G_d in it, G = Q^T G_d Q: block upper triangular with
  // diagonal blocks i I_{r_i} exactly (see above). Empty for complete_design.
  Matrix staircase_basis, staircase_generator;
  // Balancing: x = diag(state_scaling) x~ (powers of two), the staircase basis and generator
  // above being those of x~ (empty: no scaling). See design_prescribed_time.
  math::Vector state_scaling;
  double sdp_time_scale = 1.0;   // c at which the SDP was solved (see above); T for complete_design
  // Rotation rate of the closed loop on the unit sphere, in radians per T: max |eig(M)| with
  // M = T (A0 + B K_T) + G_d, which eq. LMI_Rn makes similar to a skew-symmetric matrix, so that
  // d||x||_d/dt = -1/T while the direction of x turns at up to this rate (per T, in the time
  // of the homogeneous flow). It sets the integrator's work: a fast unstable mode cancelled by
  // the feedback (the fast-mode plant: 3.4e4 rad at c = T) needs ~1e7 steps. When it exceeds
  // 64 rad, design_prescribed_time repeats the SDP at smaller c (a slower, less
  // well-conditioned design) while the certificate stays valid.
  double rotation_rate = 0.0;
  // Certificate of the design as used by the feedback: eq. Y_0G_0, hom_A0 and (PT-LMI), i.e.
  // certify(T A, T B, G0, Y0, G_d, K0, X_T, K_T X_T, K_T) with X_T = P_T^{-1}, of the exported
  // representation: for a computed design in xi (every matrix of `xi` below, G_d = diag(lambda)),
  // for complete_design in x (for T = 1 the certificate of (X, Y, K) themselves). Its settling_rate_error is that of the exported
  // (P_T, K_T) (certificate.hpp); settling_rate_error_integrated is left for the simulator's
  // coordinates to fill (simulation::HomogeneousCoordinates::certify_integrated).
  Certificate certificate;
  // The design in the simulator's coordinates (see HomogeneousRepresentation); empty for
  // complete_design (gains given in x, transformed by the simulator itself).
  HomogeneousRepresentation xi;
  // Certificate of the unit-time (X, Y, K) as stored: certify(A, B, G0, Y0, G_d, K0, X, Y, K).
  // For T != 1 and a large controllability index it may fail only because X is too ill-conditioned
  // to be represented in double precision (see above), while `certificate` holds.
  Certificate certificate_unit_time;
};

// Full design. Throws math::InputError for wrong sizes, non-finite entries, T <= 0 or not finite,
// B without full column rank, or an uncontrollable pair (the message gives the rank found and the
// tolerance used); throws std::runtime_error if the SDP solver fails (with its status).
PrescribedTimeDesign design_prescribed_time(const Matrix& A, const Matrix& B, double T,
                                            const DesignOptions& options = {});

// Eigenbasis of G_d from the design's block structure: G_d V = V diag(lambda) with
// lambda = (1 x r_1, 2 x r_2, ..., k x r_k), exact integers. In the staircase basis G = D + N,
// D = blockdiag(i I_{r_i}), N strictly block upper triangular, and the eigenvectors of eigenvalue
// i are W_i with blocks W_i[j] = 0 (j > i), W_i[i] = I_{r_i} and, by back substitution,
//   W_i[j] = sum_{l = j+1..i} N[j, l] W_i[l] / (i - j),   j = i-1, ..., 1,
// so V = Q [W_1 .. W_k] and V^{-1} = W^{-1} Q^T (W unit upper triangular): no eigensolver, no division by a small number (i - j >= 1), and no
// question whether a multiple eigenvalue is semisimple (it is, by construction). Returns false
// (and leaves `out` untouched) when the design carries no block structure (complete_design).
struct GeneratorEigenbasis {
  Matrix V, V_inv;
  math::Vector lambda;
};
bool structured_eigenbasis(const PrescribedTimeDesign& design, GeneratorEigenbasis& out);

// Completes a design from given gains (e.g. the paper's K0, G_d, X, K): derives G0, Y0, A0, Y, KT,
// PT and the certificate. Used for designs read from a scenario file. Throws math::InputError for
// inconsistent sizes, non-finite entries or T <= 0; does not throw for a failing certificate (the
// caller decides, see Certificate::valid()).
PrescribedTimeDesign complete_design(const Matrix& A, const Matrix& B, double T, const Matrix& K0,
                                     const Matrix& Gd, const Matrix& X, const Matrix& K);

}  // namespace ptsim::design
