// Cost of noisy runs of the delay-free simulator (simulator.hpp, "Phases"): the paper's
// oscillator from x0 = (0.2, 0) to the horizon H T, measurement noise uniform and held,
//   BM_NoisyRun/<law>/<a>/<h>/<H>:  law 0..4 = pt, ct, fxt, lin, tv (tv at its default freeze,
//   1e-6 T before T; `linear` with the gain K0 + K_T is lin), per-component amplitude
//   10^-a ||x0||, hold period 10^-h, horizon H = 2 (the whole run) or 1 (the cost before T: the
//   run is causal, so its steps up to T are those of the longer run up to T).
//   BM_NoisyRunFastRegimeMethod/<law>/<a>/<h>/2/<m>: the same runs of pt, ct, fxt held 1e-2 and
//   1e-1 with every held value in the centred polar coordinates by DOP853 (m = 2, the default),
//   only those after a rest point by DOP853 (m = 1) or by Dormand-Prince 5(4) (m = 0), the
//   others in t by Adams, side by side.
// The step budget of a run is 2,000 + 20 x (held values in the horizon), and max_steps is set to
// it, so a run over budget stops there: `within_budget` = 1 iff the run reached the horizon within
// it. Held values in the horizon: horizon / period. Counters: steps, held values, budget, steps
// per held value, right-hand side evaluations (RunResult::rhs_evaluations: the integrators'
// evaluations of the loop, the linear phase's sub-steps and the rest points' Newton iterations)
// and their number per held value, the time t the run reached (t_end = H for a complete run) and
// within_budget; the time per iteration is the cost of one run.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "simulation/simulator.hpp"

namespace {

using ptsim::math::Vector;
namespace sim = ptsim::simulation;
using ptsim::control::ControllerKind;

// The time a failed run stopped at, from its message ("... at t = 1.03..."); NaN if none.
double stop_time(const std::string& message) {
  const auto at = message.find("t = ");
  return at == std::string::npos ? std::nan("") : std::atof(message.c_str() + at + 4);
}

// Issue 12 item 2's step budget of a noisy run: 2,000 + 20 per held value of the horizon.
long step_budget(const sim::ClosedLoopSpec& spec) {
  return 2000 + static_cast<long>(20 * std::round(spec.horizon / spec.noise.signal.period));
}

// Times runs of `spec` from x0 (seed 1) and reports the counters of every noisy benchmark: steps
// and right-hand sides, per held value, the budget 2,000 + 20 per held value, t_end (where a run
// stopped; the horizon for a complete run) and within_budget.
void time_noisy_run(benchmark::State& state, const sim::ClosedLoopSpec& spec, const Vector& x0) {
  const double held_values = std::round(spec.horizon / spec.noise.signal.period);
  const long budget = step_budget(spec);
  sim::Simulator simulator(spec);
  sim::RunResult res;
  for (auto _ : state) {
    res = simulator.run(x0, 1);
    benchmark::DoNotOptimize(res);  // the whole struct (bench_simulation.cpp, the note)
  }
  const bool complete = res.status != sim::RunStatus::solver_failure;
  state.counters["steps"] = static_cast<double>(res.steps);
  state.counters["held_values"] = held_values;
  state.counters["budget"] = static_cast<double>(budget);
  state.counters["steps_per_held_value"] = static_cast<double>(res.steps) / held_values;
  state.counters["rhs_evaluations"] = static_cast<double>(res.rhs_evaluations);
  state.counters["rhs_per_held_value"] = static_cast<double>(res.rhs_evaluations) / held_values;
  state.counters["t_end"] = complete ? spec.horizon : stop_time(res.message);
  state.counters["within_budget"] = complete && res.steps <= budget ? 1.0 : 0.0;
}

// One noisy run of the cell (law, a, h, H) = state.range(0..3); `method` 2: every long-held value
// of pt, ct, fxt in the centred polar coordinates by DOP853 (the default), 1: only the fast
// regime's (after a rest point) by DOP853, 0: those by Dormand-Prince 5(4)
// (IntegratorSettings::centred_every_held_value, centred_polar_dop853);
// `capped`: max_steps is the budget (else 1e7: the run's whole cost, within_budget from its steps).
void noisy_run(benchmark::State& state, int method, bool capped) {
  constexpr ControllerKind kLaws[] = {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt,
                                      ControllerKind::lin, ControllerKind::tv};
  Vector x0(2);
  x0 << 0.2, 0.0;
  sim::ClosedLoopSpec spec;
  spec.design = ptsim::design::paper_oscillator_design(1.0);
  spec.controller.kind = kLaws[state.range(0)];
  spec.horizon = static_cast<double>(state.range(3));
  spec.output.keep_samples = false;
  spec.output.final_window = 0.5;
  spec.noise.signal.kind = ptsim::plant::SignalKind::random;
  spec.noise.signal.amplitude =
      Vector::Constant(2, std::pow(10.0, -static_cast<double>(state.range(1))) * x0.norm());
  spec.noise.signal.period = std::pow(10.0, -static_cast<double>(state.range(2)));
  spec.integrator.max_steps = capped ? step_budget(spec) : 10000000;
  spec.integrator.centred_polar_dop853 = method >= 1;
  spec.integrator.centred_every_held_value = method == 2;
  time_noisy_run(state, spec, x0);
}

void BM_NoisyRun(benchmark::State& state) { noisy_run(state, 2, true); }
BENCHMARK(BM_NoisyRun)
    ->ArgsProduct({{0, 1, 2, 3, 4}, {6, 3, 1}, {4, 2, 1}, {2, 1}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

// The fast regime's methods in one run (centred_polar_integrator.hpp): BM_NoisyRun's cells of
// pt, ct and fxt held 1e-2 and 1e-1 over the whole horizon, the last argument 2 = every held value
// centred, by DOP853 (the default), 1 = only those after a rest point, by DOP853, 0 = those by
// Dormand-Prince 5(4) (the methods before it). Uncapped (the time of the whole run
// for each, also where one is over budget); budget and counters as BM_NoisyRun.
void BM_NoisyRunFastRegimeMethod(benchmark::State& state) {
  noisy_run(state, static_cast<int>(state.range(4)), false);
}
BENCHMARK(BM_NoisyRunFastRegimeMethod)
    ->ArgsProduct({{0, 1, 2}, {6, 3, 1}, {2, 1}, {2}, {2, 1, 0}})
    ->Iterations(5)
    ->Unit(benchmark::kMillisecond);

// The shipped plant scenario (scenarios/plant_<name>.yaml): its design and integrator settings,
// x0 its first initial state.
sim::ClosedLoopSpec library_plant(const char* name, Vector& x0) {
  const auto scenario = ptsim::scenario::load_scenario_file(
      std::string(PTSIM_SOURCE_DIR) + "/scenarios/plant_" + name + ".yaml");
  x0 = scenario.initial_states.front();
  return ptsim::scenario::closed_loop_spec(scenario);
}

// Noisy runs on two plants of the library where the fast regime is not the oscillator's
// (simulator.cpp, kExplicitStabilitySteps and kRestStiffStability), capped at the budget like
// BM_NoisyRun: BM_NoisyRunPlant/<plant>/<law>/<a>/<h>/<m>, plant 0 = the stiff plant
// (scenarios/plant_stiff.yaml, x0 = (1, 0, 0), BDF configured as shipped), 1 = the fast-mode
// plant (scenarios/plant_fast_mode.yaml, x0 = (0.001, 1), Adams); law, a, h as BM_NoisyRun,
// horizon 2; m = 1 the engine's default, m = 0 the configured BDF kept under held noise
// (IntegratorSettings::explicit_under_held_noise false, the method before; the stiff plant only).
void BM_NoisyRunPlant(benchmark::State& state) {
  constexpr ControllerKind kLaws[] = {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt};
  Vector x0;
  sim::ClosedLoopSpec spec = library_plant(state.range(0) == 0 ? "stiff" : "fast_mode", x0);
  spec.controller.kind = kLaws[state.range(1)];
  spec.integrator.explicit_under_held_noise = state.range(4) == 1;
  spec.horizon = 2.0;
  spec.output.keep_samples = false;
  spec.noise.signal.kind = ptsim::plant::SignalKind::random;
  spec.noise.signal.amplitude =
      Vector::Constant(x0.size(), std::pow(10.0, -static_cast<double>(state.range(2))) * x0.norm());
  spec.noise.signal.period = std::pow(10.0, -static_cast<double>(state.range(3)));
  spec.integrator.max_steps = step_budget(spec);
  time_noisy_run(state, spec, x0);
}
BENCHMARK(BM_NoisyRunPlant)
    ->ArgsProduct({{0}, {1, 2}, {6, 3, 1}, {2, 1}, {1, 0}})
    ->Args({1, 2, 6, 2, 1})
    ->Args({1, 2, 3, 2, 1})
    ->Args({1, 2, 6, 1, 1})
    ->Args({1, 2, 3, 1, 1})
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

// The noisy fixed-frame polar phase's method before the hand-over on plants of the library
// (scenarios/plant_*.yaml as shipped, T = 1, x0 as there, samples as shipped, horizon 2, max_steps
// 1e7, uncapped, so that both methods run the whole horizon; within_budget from the steps):
// BM_NoisyRunPolarMethod/<plant>/<law>/<a>/<h>/<m>, plant 0 =
// DC motor, 1 = triple integrator, 2 = cart-pole; law, a, h as BM_NoisyRun; m = 1 DOP853 with
// its samples from a second solve (IntegratorSettings::polar_dop853, the default), m = 0
// Dormand-Prince 5(4) (the method before it), side by side.
void BM_NoisyRunPolarMethod(benchmark::State& state) {
  constexpr const char* kPlants[] = {"dc_motor", "triple_integrator", "cart_pole"};
  constexpr ControllerKind kLaws[] = {ControllerKind::pt, ControllerKind::ct, ControllerKind::fxt};
  Vector x0;
  sim::ClosedLoopSpec spec = library_plant(kPlants[state.range(0)], x0);
  spec.controller.kind = kLaws[state.range(1)];
  spec.integrator.polar_dop853 = state.range(4) == 1;
  spec.horizon = 2.0;
  spec.noise.signal.kind = ptsim::plant::SignalKind::random;
  spec.noise.signal.amplitude =
      Vector::Constant(x0.size(), std::pow(10.0, -static_cast<double>(state.range(2))) * x0.norm());
  spec.noise.signal.period = std::pow(10.0, -static_cast<double>(state.range(3)));
  spec.integrator.max_steps = 10000000;
  time_noisy_run(state, spec, x0);
}
BENCHMARK(BM_NoisyRunPolarMethod)
    ->ArgsProduct({{0, 1, 2}, {1, 2}, {6, 3}, {1}, {1, 0}})
    ->Args({1, 1, 3, 2, 1})
    ->Args({1, 1, 3, 2, 0})
    ->Args({0, 1, 3, 2, 1})
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

// The time-varying baseline at its default freeze under noise 1e-3 ||x0|| held 1e-2 T, horizon
// 2 T, on plants of the library (scenarios/plant_*.yaml as shipped, T = 1, x0 as there):
//   BM_NoisyRunTimeVarying/<plant>/<m>: plant 0 = triple integrator, 1 = cart-pole, 2 = the
//   ten-integrator chain; m = 1 before the freeze exactly per held value in s = -ln(1 - t/T)
//   (IntegratorSettings::tv_dilated, the default), m = 0 step by step in t (the method before
//   it), max_steps 200,000 (the audit's). Counters as BM_NoisyRun (t_end where a run stopped).
void BM_NoisyRunTimeVarying(benchmark::State& state) {
  constexpr const char* kPlants[] = {"triple_integrator", "cart_pole", "integrator_chain_10"};
  Vector x0;
  sim::ClosedLoopSpec spec = library_plant(kPlants[state.range(0)], x0);
  spec.controller.kind = ControllerKind::tv;
  spec.horizon = 2.0;
  spec.output.keep_samples = false;
  spec.output.final_window = 0.5;
  spec.noise.signal.kind = ptsim::plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(x0.size(), 1e-3 * x0.norm());
  spec.noise.signal.period = 1e-2;
  spec.integrator.max_steps = 200000;
  spec.integrator.tv_dilated = state.range(1) == 1;
  time_noisy_run(state, spec, x0);
}
BENCHMARK(BM_NoisyRunTimeVarying)
    ->ArgsProduct({{0, 1, 2}, {1, 0}})
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

// The time-varying baseline at its default freeze under tools/plant_audit.py's sinusoidal
// disturbance, no noise, horizon 2 T (plants as shipped, T = 1):
//   BM_DisturbedRunTimeVarying/<plant>/<matched>/<m>: plant 0..3 = DC motor, cart-pole, stiff
//   plant, triple integrator; matched 1: q2 = B 0.1 ||x0|| sin 5t, 0: q2 = 1e-2 ||x0|| sin 5t on
//   every component; m = 1 before the freeze in s with the interpolated forcing
//   (IntegratorSettings::tv_dilated, the default; simulator.cpp, Run::tv_phase), m = 0 step by
//   step in t (the method before it), max_steps 200,000. Counters as BM_NoisyRun (the "held
//   values" are the default period's, not meaningful here; t_end where a run stopped).
void BM_DisturbedRunTimeVarying(benchmark::State& state) {
  constexpr const char* kPlants[] = {"dc_motor", "cart_pole", "stiff", "triple_integrator"};
  Vector x0;
  sim::ClosedLoopSpec spec = library_plant(kPlants[state.range(0)], x0);
  const bool matched = state.range(1) == 1;
  spec.controller.kind = ControllerKind::tv;
  spec.horizon = 2.0;
  spec.output.keep_samples = false;
  spec.output.final_window = 0.5;
  spec.disturbance.matched = matched;
  spec.disturbance.signal.kind = ptsim::plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude =
      Vector::Constant(matched ? spec.design.B.cols() : x0.size(), (matched ? 0.1 : 1e-2) * x0.norm());
  spec.disturbance.signal.frequency = 5.0;
  spec.integrator.max_steps = 200000;
  spec.integrator.tv_dilated = state.range(2) == 1;
  time_noisy_run(state, spec, x0);
}
BENCHMARK(BM_DisturbedRunTimeVarying)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1}, {1, 0}})
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond);

}  // namespace
