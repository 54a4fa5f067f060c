#pragma once
// Matrices and constants shared by the tests of engine/math (one definition for the test files of
// math_tests, which the sanitizer build compiles as one unity-build translation unit).

#include <limits>

#include "math/linalg.hpp"

namespace ptsim::math::test_matrices {

constexpr double kEps = std::numeric_limits<double>::epsilon();

inline Matrix mat2(double a, double b, double c, double d) {
  Matrix M(2, 2);
  M << a, b, c, d;
  return M;
}

// A well-conditioned, non-orthogonal basis (cond ~ 3), so that the eigenbasis path really
// exercises V and V^{-1}.
inline Matrix basis3() {
  Matrix T(3, 3);
  T << 1.0, 0.4, -0.3,  //
      0.2, 1.0, 0.5,    //
      -0.1, 0.3, 1.0;
  return T;
}

}  // namespace ptsim::math::test_matrices
