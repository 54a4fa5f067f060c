#include "simulation/nominal_closed_form.hpp"

#include "control/homogeneous_flow.hpp"

namespace ptsim::simulation {

math::Vector nominal_closed_form(const design::PrescribedTimeDesign& d, const math::Vector& x0,
                                 double t) {
  // ||x0 / ||x0|| ||_d = 1: the flow from x0 with rho = 1 (homogeneous_flow.hpp).
  const control::HomogeneousFlow flow(d.A, d.B, {d.K0, d.KT, d.PT, d.Gd, d.T});
  math::Vector x(x0.size());
  flow.advance(x0, 1.0, t, x);
  return x;
}

}  // namespace ptsim::simulation
