#include "simulation/nominal_closed_form.hpp"

#include <cmath>

#include <unsupported/Eigen/MatrixFunctions>

namespace ptsim::simulation {

math::Vector nominal_closed_form(const design::PrescribedTimeDesign& d, const math::Vector& x0,
                                 double t) {
  if (t >= d.T) return math::Vector::Zero(x0.size());
  const double r = 1.0 - t / d.T, s = -std::log(r);
  const math::Matrix M = d.A0 + d.B * d.K + d.Gd;
  const math::Matrix dil_rT = (std::log(r * d.T) * d.Gd).exp();
  const math::Matrix dil_T = (-std::log(d.T) * d.Gd).exp();
  return dil_rT * (s * M).exp() * dil_T * x0;
}

}  // namespace ptsim::simulation
