#pragma once
// Rounding of the norm's matrix P_T to double precision, chosen for the settling rate.
//
// The settling-rate error of a pair (P_T, K_T) (certificate.hpp) measures
//   S = P M + M^T P,   M = T (A0 + B K_T) + G_d,
// whitened by P. Rounding a refined long-double P to the nearest doubles leaves S = dP M + M^T dP
// with |dP_ij| <= eps |P_ij| / 2, and whitening amplifies it by up to ~cond(P): on the integrator
// chain n = 10 at T = 1 (cond P_T 1.2e8 in the simulator's coordinates) the refined pair has a
// rate error of 3.3e-11 in long double and 3.1e-9 once P_T is rounded to nearest, while rounding
// K_T, A0 and B costs nothing measurable. Every double within a few units in the last place
// (ulps) of P is an equally faithful rounding of the design, and S is linear in P, so the
// rounding is chosen among them: the off-diagonal entries are moved by integer multiples of their
// ulp to minimise the Frobenius norm of the whitened S: an integer least-squares problem (a
// closest-vector problem in the lattice of one-ulp changes), solved by LLL reduction and Babai's
// nearest plane, then polished by coordinate descent; the diagonal stays rounded to nearest, so
// that a unit diagonal stays exactly one. Measured on the ten-integrator chain at T = 1: rate
// error 3.1e-9 -> 2.9e-11 in xi (cond P_T 1.2e8; in x, cond 1.4e18, it would give 1.8e-9 -> 3.1e-11), entries
// moved by up to 7,486 ulps (1.7e-12 relative). The certificate judges the rounded pair as
// exported, so this changes which faithful rounding is exported, never what is certified.

#include "design/certificate.hpp"
#include "math/linalg.hpp"

namespace ptsim::design {

// P (symmetric positive definite, long double) rounded to a symmetric double matrix within
// `max_ulps` ulps of nearest rounding in each off-diagonal entry, chosen so that the whitened
// residual L^{-1} (P_d M + M^T P_d) L^{-T} (P = L L^T) has a Frobenius norm no larger than that
// of nearest rounding (else nearest rounding is returned). M is the closed loop as it will be
// used (from the rounded gains). max_ulps = 2^16 (1.5e-11 relative) bounds the distance from the
// refined P; the chains need up to 7,486.
math::Matrix round_for_settling_rate(const ExtendedMatrix& P, const ExtendedMatrix& M,
                                     int max_ulps = 1 << 16);

}  // namespace ptsim::design
