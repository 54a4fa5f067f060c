#include "simulation/simulator.hpp"

#include "simulation/delayed_simulator.hpp"
#include "simulation/sampled_simulator.hpp"
#include "simulation/settling_error_estimate.hpp"

namespace ptsim::simulation {
namespace {

std::unique_ptr<RunSimulator> make_loop(const ClosedLoopSpec& spec) {
  if (spec.sampling.scheme != SamplingScheme::continuous)
    return std::make_unique<SampledSimulator>(spec);  // any tau = N h
  if (spec.delay.tau > 0) return std::make_unique<DelayedSimulator>(spec);
  return std::make_unique<Simulator>(spec);
}

}  // namespace

std::unique_ptr<RunSimulator> make_simulator(const ClosedLoopSpec& spec) {
  validate(spec);
  if (!spec.integrator.error_estimate.value_or(false)) return make_loop(spec);
  return std::make_unique<EstimatingSimulator>(
      make_loop(spec), make_loop(companion_spec(spec)),
      integrated_settling_rate_error(spec.design) * spec.design.T);
}

}  // namespace ptsim::simulation
