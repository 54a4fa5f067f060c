#pragma once
// Thin wrapper around CSDP (Debian libsdp-dev) for the one semidefinite program the design solves
// (see prescribed_time_design.hpp). CSDP is a primal-dual interior-point solver for
//   max tr(C Z)  s.t.  tr(A_i Z) = a_i,  Z >= 0  (Z block diagonal).
// Every CSDP call lives in lmi_sdp.cpp; its console output is captured (the last line goes into
// the message of a failure), not printed.

#include <string>

#include "design/certificate.hpp"
#include "math/linalg.hpp"

namespace ptsim::design {

struct LmiSolution {
  math::Matrix X;       // the minimiser (in the coordinates of the problem data), rounded
  ExtendedMatrix X_extended;  // the same before rounding (projected in long double, see below)
  double kappa = 0;     // objective value (condition bound)
  int status = 0;       // CSDP return code (0 = solved)
  std::string message;  // CSDP's meaning of the status
};

// Solves  min kappa  s.t.  L(X)_{tail} = 0,  X >= I,  kappa I - X >= 0,  G X + X G^T >= I,
// where L(X) = F X + X F^T, F = A0 + G, and "tail" is the trailing (n-r) x (n-r) block
// (the rows and columns that B Y + Y^T B^T cannot reach when B = [B1; 0], B1 r x r).
// Encoding: the equality is eliminated by writing X = sum_j z_j E_j over a Frobenius-orthonormal
// basis {E_j} of the kernel of X -> L(X)_tail; the three inequalities are then CSDP's dual LMI in
// y = (z, kappa). The returned X is projected onto L(X)_tail = 0 by one least-squares correction
// (pseudo-inverse of the map, in long double), so the equality holds to rounding, not to CSDP's
// tolerance.
// Does not throw for a solver failure: the status and message say what happened (X is then
// meaningless). Calls are serialised (CSDP's output capture redirects the process's stdout).
// CSDP reads its parameters from a file param.csdp in the working directory if there is one.
// The projection used above, on its own: X (symmetric, n x n) <- the nearest symmetric matrix (in
// the Frobenius norm) with (F X + X F^T)_tail = 0, in long double (least squares with the map's
// pseudo-inverse). Also used to refine a design in coordinates where X is well conditioned (see
// prescribed_time_design.cpp), since the correction's size, and so the rounding it leaves, is
// measured in the coordinates it is done in.
void project_onto_tail_equality(const ExtendedMatrix& F, int r, ExtendedMatrix& X);

LmiSolution solve_equality_lmi(const math::Matrix& F, const math::Matrix& G, int r);

}  // namespace ptsim::design
