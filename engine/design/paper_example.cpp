#include "design/paper_example.hpp"

namespace ptsim::design {

PrescribedTimeDesign paper_oscillator_design(double T) {
  Matrix A(2, 2), B(2, 1), K0(1, 2), Gd(2, 2), X(2, 2), K(1, 2);
  A << 0, 1, -1, 0;
  B << 0, 1;
  K0 << 1, 0;
  Gd << 2, 0, 0, 1;
  X << 1, -2, -2, 5.5;
  K << -5.5, -3;
  return complete_design(A, B, T, K0, Gd, X, K);
}

}  // namespace ptsim::design
