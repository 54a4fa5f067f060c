#pragma once
// The zero-order-hold (ZOH) pair of x' = A x + B u over a hold of length h:
//     x(t + h) = Ad x(t) + Bd u,   Ad = e^{A h},   Bd = (integral_0^h e^{A s} ds) B,
// exact for a constant u. Both come from one matrix exponential of the augmented matrix
//     exp([[A, B], [0, 0]] h) = [[Ad, Bd], [0, I]]
// (Van Loan 1978), so a singular A (an integrator chain) needs no A^{-1}: this is the form the
// sampled predictor of the paper's numerical section uses for sum_j A^{-1}(e^{jhA} - e^{(j-1)hA}) B.
// Eigen's MatrixFunctions (scaling and squaring with Pade approximants) computes the exponential.

#include "math/linalg.hpp"

namespace ptsim::math {

struct ZeroOrderHold {
  Matrix Ad;  // n x n, e^{A h}
  Matrix Bd;  // n x m, integral_0^h e^{A s} ds B
};

// Throws InputError for a non-square A, B with a different row count, non-finite entries, or a
// negative or non-finite h (h = 0 gives Ad = I, Bd = 0).
ZeroOrderHold zero_order_hold(const Matrix& A, const Matrix& B, double h);

}  // namespace ptsim::math
