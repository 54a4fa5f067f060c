#include "scenario/closed_loop_spec.hpp"

#include <sstream>

namespace ptsim::scenario {

simulation::ClosedLoopSpec closed_loop_spec(const Scenario& s) {
  simulation::ClosedLoopSpec spec;
  const std::string where = s.source_path.empty() ? std::string("scenario") : s.source_path;
  try {
    spec.design = s.gains ? design::complete_design(s.A, s.B, s.T, s.gains->K0, s.gains->Gd,
                                                    s.gains->X, s.gains->K)
                          : design::design_prescribed_time(s.A, s.B, s.T);
  } catch (const math::InputError& e) {
    throw math::InputError(where + ": design: " + e.what());
  }
  if (!spec.design.certificate.valid()) {
    std::ostringstream msg;
    msg << where << ": design: the " << (s.gains ? "given gains fail" : "computed design fails")
        << " the certificate of Theorem 1:";
    for (const auto& f : spec.design.certificate.failures()) msg << " " << f << ";";
    throw math::InputError(msg.str());
  }
  spec.controller = s.controller;
  spec.disturbance = s.disturbance;
  spec.noise = s.noise;
  spec.integrator = s.integrator;
  spec.output = s.output;
  spec.delay = s.delay;
  spec.sampling = s.sampling;
  spec.horizon = s.horizon;
  return spec;
}

}  // namespace ptsim::scenario
