#pragma once
// The paper's Numerical Example: the harmonic oscillator A = [[0, 1], [-1, 0]], B = [0; 1] with
// the gains printed in the paper, K0 = (1 0), G_d = diag(2, 1), X = [[1, -2], [-2, 5.5]],
// K = (-5.5 -3), completed (complete_design) for a prescribed time T. The reference design of
// the tests, benchmarks and shipped scenarios.
#include "design/prescribed_time_design.hpp"

namespace ptsim::design {

PrescribedTimeDesign paper_oscillator_design(double T = 1.0);

}  // namespace ptsim::design
