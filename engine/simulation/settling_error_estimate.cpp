#include "simulation/settling_error_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "simulation/homogeneous_coordinates.hpp"

namespace ptsim::simulation {

ClosedLoopSpec companion_spec(const ClosedLoopSpec& spec) {
  ClosedLoopSpec c = spec;
  const double factor = std::min(kCompanionTighten, spec.integrator.rtol / kMinCompanionRtol);
  // A run already at (or below) the floor gets no tighter companion: factor 1 gives Delta = 0
  // and the estimate is then the extrapolation and the design term only.
  const double q = std::max(1.0, factor);
  c.integrator.rtol = spec.integrator.rtol / q;
  c.integrator.atol = spec.integrator.atol / q;
  c.integrator.error_estimate = false;
  c.output.keep_samples = false;
  return c;
}

double integrated_settling_rate_error(const design::PrescribedTimeDesign& design) {
  if (design.certificate.settling_rate_error_integrated)
    return *design.certificate.settling_rate_error_integrated;
  try {
    return HomogeneousCoordinates::from_design(design).settling_rate_error;
  } catch (const math::InputError&) {
    // Not representable in the simulator's coordinates: the exported pair's rate error.
    return design.certificate.settling_rate_error;
  }
}

double settling_time_error_estimate(const RunResult& run, const RunResult& companion,
                                    double design_error) {
  if (run.status != RunStatus::settled || !std::isfinite(run.settling_time))
    return std::numeric_limits<double>::quiet_NaN();
  if (companion.status != RunStatus::settled || !std::isfinite(companion.settling_time))
    return std::numeric_limits<double>::infinity();
  return kCompanionSafety * std::abs(run.settling_time - companion.settling_time) +
         run.settling_time_error_bound + design_error;
}

EstimatingSimulator::EstimatingSimulator(std::unique_ptr<RunSimulator> primary,
                                         std::unique_ptr<RunSimulator> companion,
                                         double design_error)
    : primary_(std::move(primary)),
      companion_(std::move(companion)),
      design_error_(design_error) {}

void EstimatingSimulator::set_stop(StopRequest stop) {
  primary_->set_stop(stop);
  companion_->set_stop(std::move(stop));
}

RunResult EstimatingSimulator::run(const Vector& x0, std::uint64_t seed) {
  RunResult r = primary_->run(x0, seed);
  if (r.status != RunStatus::settled) return r;
  const RunResult c = companion_->run(x0, seed);
  if (c.status == RunStatus::interrupted) {
    // The run itself is complete, its estimate is not: not a result (a sweep recomputes it).
    std::ostringstream msg;
    msg.precision(15);
    msg << "companion run of the error estimate " << c.message
        << " (the run itself settled at t_s = " << r.settling_time << ")";
    r.status = RunStatus::interrupted;
    r.message = msg.str();
    return r;
  }
  r.settling_time_error_estimate = settling_time_error_estimate(r, c, design_error_);
  return r;
}

}  // namespace ptsim::simulation
