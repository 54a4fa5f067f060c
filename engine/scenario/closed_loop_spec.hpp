#pragma once
// From a scenario to what the simulator needs: the design (computed from (A, B, T) by Theorem 1,
// or completed from the gains given in the file) plus the loop settings.

#include "scenario/scenario.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::scenario {

// Throws math::InputError (naming the scenario file) if the input admits no design (bad sizes, an
// uncontrollable pair) or the given gains fail their certificate: a simulation is never run on a
// design that is not certified. A numerical failure of the design on an admissible plant (CSDP
// finds no solution of eq. LMI_Rn at any time scale tried, e.g. a plant with an eigenvalue
// thousands of times 1/T) is a std::runtime_error from design_prescribed_time, not bad input:
// `ptsim run` and `ptsim sweep` report it with the file name and exit code 1.
simulation::ClosedLoopSpec closed_loop_spec(const Scenario& scenario);

}  // namespace ptsim::scenario
