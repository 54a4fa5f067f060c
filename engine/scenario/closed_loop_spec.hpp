#pragma once
// From a scenario to what the simulator needs: the design (computed from (A, B, T) by Theorem 1,
// or completed from the gains given in the file) plus the loop settings.

#include <string>

#include "scenario/scenario.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::scenario {

// The supported input range. Outside it a scenario is refused as bad input (exit 2) with a message
// naming the key and the range, instead of a result that looks valid (a loop reported settled at
// t = 0, not_settled after nine steps, gains of NaN):
//  * the prescribed time T (the top-level T and every value of a sweep's T axis) in
//    [kMinPrescribedTime, kMaxPrescribedTime] = [1e-6, 1e6] time units of A;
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
//    (K0 = 0) have 0 at every T. A scenario beyond it is refused naming plant.A and T.
// The scenario loader checks T and ||x0|| with the file position of the key; closed_loop_spec()
// checks them again for scenarios built in code (and every cell of a sweep), and checks the time
// scale, which needs the design.
inline constexpr double kMinPrescribedTime = 1e-6, kMaxPrescribedTime = 1e6;
inline constexpr double kMinInitialNorm = 1e-150, kMaxInitialNorm = 1e150;
inline constexpr double kMaxLinearCancellation = 5e5;

// "" if T is in the supported range, else what was expected and what was found.
std::string prescribed_time_problem(double T);
// "" if ||x0||_2 = norm is in the supported range, else what was expected and what was found.
std::string initial_norm_problem(double norm);

// Throws math::InputError (naming the scenario file) if the input admits no design (bad sizes, an
// uncontrollable pair), lies outside the supported range above, or the given gains fail their
// certificate: a simulation is never run on a design that is not certified. A numerical failure of
// the design on an admissible plant (CSDP finds no solution of eq. LMI_Rn at any time scale tried,
// e.g. a plant with an eigenvalue thousands of times 1/T; or a computed design that fails its own
// certificate, e.g. a chain of 10 integrators) is a std::runtime_error, not bad input: `ptsim run`
// and `ptsim sweep` report it with the file name and exit code 1, as `ptsim design` does.
simulation::ClosedLoopSpec closed_loop_spec(const Scenario& scenario);

}  // namespace ptsim::scenario
