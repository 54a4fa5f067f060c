#pragma once
// From a scenario to what the simulator needs: the design (computed from (A, B, T) by Theorem 1,
// or completed from the gains given in the file) plus the loop settings.

#include <string>

#include "scenario/scenario.hpp"
#include "simulation/simulator.hpp"  // the spec is built to be simulated (make_simulator)

namespace ptsim::scenario {

// The supported range of the initial state's size ||x0||_2 (each of initial_states; a sweep's
// magnitude bounds, in its norm): [kMinInitialNorm, kMaxInitialNorm] = [1e-150, 1e150].
// r(t) = ||x(t) / ||x0|| ||_d and the arrival threshold are relative, but the state itself must
// stay a normal double far from under- and overflow over the whole run. Outside it a scenario is
// refused as bad input (exit 2). (The range of T is a rule of the spec: kMinPrescribedTime,
// simulation/closed_loop_spec.hpp.)
inline constexpr double kMinInitialNorm = 1e-150, kMaxInitialNorm = 1e150;

// "" if ||x0||_2 = norm is in the supported range, else what was expected and what was found.
std::string initial_norm_problem(double norm);

// The scenario's loop settings as a spec without a design (the design is closed_loop_spec's).
simulation::ClosedLoopSpec loop_settings(const Scenario& scenario);
// T and the sizes of A and B, what the settings are checked against (validate_settings).
simulation::PlantShape plant_shape(const Scenario& scenario);

// Throws math::InputError (naming the scenario file) if the settings break a rule of
// simulation::validate_settings, the input admits no design (bad sizes, an uncontrollable pair),
// lies outside the supported ranges above, or the given gains fail their
// certificate: a simulation is never run on a design that is not certified. A numerical failure of
// the design on an admissible plant (CSDP finds no solution of eq. LMI_Rn at any time scale tried,
// e.g. a plant with an eigenvalue thousands of times 1/T; or a computed design that fails its own
// certificate, e.g. a chain of 10 integrators) is a std::runtime_error, not bad input: `ptsim run`
// and `ptsim sweep` report it with the file name and exit code 1, as `ptsim design` does.
simulation::ClosedLoopSpec closed_loop_spec(const Scenario& scenario);

}  // namespace ptsim::scenario
