#include "simulation/simulator.hpp"

#include "simulation/sampled_simulator.hpp"

#include "simulation/delayed_simulator.hpp"

namespace ptsim::simulation {

std::unique_ptr<RunSimulator> make_simulator(const ClosedLoopSpec& spec) {
  validate(spec);
  if (spec.sampling.scheme != SamplingScheme::continuous)
    return std::make_unique<SampledSimulator>(spec);  // any tau = N h
  if (spec.delay.tau > 0) return std::make_unique<DelayedSimulator>(spec);
  return std::make_unique<Simulator>(spec);
}

}  // namespace ptsim::simulation
