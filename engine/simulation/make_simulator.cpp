#include "simulation/simulator.hpp"

namespace ptsim::simulation {

std::unique_ptr<RunSimulator> make_simulator(const ClosedLoopSpec& spec) {
  validate(spec);
  if (spec.sampling.scheme != SamplingScheme::continuous)
    throw math::InputError("sampling.scheme: sampled-data simulation is not built yet");
  if (spec.delay.tau > 0)
    throw math::InputError("delay.tau: the continuous delayed simulation is not built yet");
  return std::make_unique<Simulator>(spec);
}

}  // namespace ptsim::simulation
