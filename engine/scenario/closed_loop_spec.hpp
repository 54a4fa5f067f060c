#pragma once
// From a scenario to what the simulator needs: the design (computed from (A, B, T) by Theorem 1,
// or completed from the gains given in the file) plus the loop settings.

#include <string>

#include "scenario/scenario.hpp"
#include "simulation/simulator.hpp"  // the spec is built to be simulated (make_simulator)

namespace ptsim::scenario {

// The supported input range. Outside it a scenario is refused as bad input (exit 2) with a message
// naming the key and the range, instead of a result that looks valid (a loop reported settled at
// t = 0, not_settled after nine steps, gains of NaN):
//  * the prescribed time T: a rule of the spec (kMinPrescribedTime, kMaxPrescribedTime in
//    simulation/closed_loop_spec.hpp: [1e-6, 1e6] time units of A);
//  * the initial state's size ||x0||_2 (each of initial_states; a sweep's magnitude bounds, in its
//    norm) in [kMinInitialNorm, kMaxInitialNorm] = [1e-150, 1e150]: r(t) = ||x(t) / ||x0|| ||_d
//    and the arrival threshold are relative, but the state itself must stay a normal double far
//    from under- and overflow over the whole run.
//  * the plant's time scale against T: the feedback's linear term K0 x cancels the part B K0 of
//    A that is not homogeneous (A0 = A + B K0, eq. hom_A0), and the simulator's right-hand side
//    carries that cancellation's rounding, eps T ||B K0|| relative to the loop's rate
//    (simulation::HomogeneousCoordinates::linear_cancellation, in the simulator's coordinates).
//    Up to kMaxLinearCancellation = 5e5 the settling time stays within its reported error
//    estimate; beyond, it does not (measured on the paper's oscillator with the paper's gains,
//    whose T ||B K0|| grows like 0.43 T^2: within at T = 1,000 and 1,200, i.e. 4.3e5 and 6.1e5;
//    outside at T = 1,500, 9.6e5, and the max_steps cap hit at T = 1e6). Integrator chains
//    (K0 = 0) have 0 at every T. A scenario beyond it is refused naming plant.A and T; this check
//    needs the design, so it is closed_loop_spec()'s (with the file name, no line).
inline constexpr double kMinInitialNorm = 1e-150, kMaxInitialNorm = 1e150;
inline constexpr double kMaxLinearCancellation = 5e5;

// "" if the design's T ||B K0|| (in the simulator's coordinates) is within
// kMaxLinearCancellation, else why not, without the field (plant.A and T): closed_loop_spec
// refuses such a design, and `ptsim design` reports it the same way, so that a design it passes
// is one `ptsim run` accepts (tools/plant_audit.py --random-plants: stiff plants, spread 1e3..1e5,
// were certified by ptsim design and refused by ptsim run).
std::string linear_cancellation_problem(const design::PrescribedTimeDesign& design);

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
