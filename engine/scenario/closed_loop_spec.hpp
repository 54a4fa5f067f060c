#pragma once
// From a scenario to what the simulator needs: the design (computed from (A, B, T) by Theorem 1,
// or completed from the gains given in the file) plus the loop settings.

#include "scenario/scenario.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::scenario {

// Throws math::InputError (naming the scenario file) if the design cannot be computed or the
// given gains fail their certificate: a simulation is never run on a design that is not certified.
simulation::ClosedLoopSpec closed_loop_spec(const Scenario& scenario);

}  // namespace ptsim::scenario
