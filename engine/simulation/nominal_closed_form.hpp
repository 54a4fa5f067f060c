#pragma once
// Ground truth for the nominal delay-free loop under u_pt/u_ct (the proof of Theorem
// thm:PT_hom_control): with r = 1 - t/T and s = -ln r, the scaled state
// w = d(-ln(rT)) x / ||x0|| obeys dw/ds = M w, M = A0 + B K + G_d. Hence
//   x(t) = d(ln(rT)) exp(s M) d(-ln T) x0      for 0 <= t < T,   x(t) = 0 for t >= T,
// evaluated by control::HomogeneousFlow (the same closed form written with the T-scaled gains,
// checked against this unit-time form in tests/control/homogeneous_flow_test.cpp): independent
// of CVODE and of the polar coordinates the simulator uses. It is the ground truth of the simulator's tests and of the
// settling-time accuracy benchmark.
#include "design/prescribed_time_design.hpp"

namespace ptsim::simulation {

math::Vector nominal_closed_form(const design::PrescribedTimeDesign& d, const math::Vector& x0,
                                 double t);

}  // namespace ptsim::simulation
