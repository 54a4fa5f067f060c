// Fidelity of noisy runs on the plant library (scenarios/plant_*.yaml) against the independent
// reference of noise_reference.hpp (issue 12, item 3): the run's held noise rebuilt from its seed
// and the same closed loop integrated in physical time in the plant's coordinates by BDF, fresh
// at every jump, at two tolerances whose spread bounds its error; tv after its freeze in closed
// form. The oscillator's cases: noise_fidelity_test.cpp.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <cstdio>
#include <map>
#include <string>

#include "noise_reference.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using testing::Agreement;
using testing::compare_with_reference;
using testing::describe;

struct Plant {
  ClosedLoopSpec spec;  // the scenario's design and integrator settings
  Vector x0;            // the scenario's initial state
};

// The plant's scenario with the engine's design (closed_loop_spec), designed once per plant.
const Plant& library_plant(const std::string& name) {
  static std::map<std::string, Plant> plants;
  auto it = plants.find(name);
  if (it == plants.end()) {
    const auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) + "/scenarios/plant_" +
                                                name + ".yaml");
    it = plants.emplace(name, Plant{scenario::closed_loop_spec(s), s.initial_states.front()}).first;
  }
  return it->second;
}

// Held noise of amplitude `relative` ||x0|| on every component, held `period`, over the
// horizon 2 T, under `kind`. Samples on every jump and in the middle of every hold (x is
// continuous across a jump), uniform in t (not the scenario's log_to_T).
ClosedLoopSpec noisy(const Plant& p, control::ControllerKind kind, double relative, double period) {
  ClosedLoopSpec spec = p.spec;
  spec.controller.kind = kind;
  spec.horizon = 2.0 * spec.design.T;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(p.x0.size(), relative * p.x0.norm());
  spec.noise.signal.period = period;
  spec.output.sampling = OutputSampling::uniform;
  spec.output.sample_period = 0.5 * period;
  spec.output.final_window = 0.5;
  return spec;
}

const char* const kPlantNames[] = {"double_integrator", "triple_integrator", "spacecraft_attitude",
                                   "cart_pole",         "fast_mode",         "dc_motor",
                                   "stiff",             "integrator_chain_10"};

struct NoiseCase {
  double relative, period;  // amplitude / ||x0||, hold period (T = 1)
};
const NoiseCase kNoiseCases[] = {{1e-3, 1e-2}, {1e-2, 2e-2}};

// The measurement behind the cases below: every plant x law x noise case, printed as a table
// (worst difference in ||x0||, or in sup ||x|| for tv, the reference's spread, steps, seconds).
// Not part of the suite (minutes); run with `build/tests/simulation/simulation_noise_fidelity_tests
// --gtest_also_run_disabled_tests --gtest_filter='*DISABLED_Measure*'`.
// PTSIM_FIDELITY_PLANT=name restricts it to one plant.
TEST(NoiseFidelityPlants, DISABLED_MeasureEveryPlantAndLaw) {
  const char* only = std::getenv("PTSIM_FIDELITY_PLANT");
  for (const char* name : kPlantNames) {
    if (only && std::string(only) != name) continue;
    const auto t_design = std::chrono::steady_clock::now();
    const Plant& p = library_plant(name);
    std::printf("%s: design %.2f s, ||x0|| = %.3g\n", name,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t_design).count(),
                p.x0.norm());
    for (auto kind : {control::ControllerKind::ct, control::ControllerKind::fxt,
                      control::ControllerKind::lin, control::ControllerKind::tv}) {
      for (const NoiseCase& c : kNoiseCases) {
        const auto t0 = std::chrono::steady_clock::now();
        const Agreement a =
            compare_with_reference(noisy(p, kind, c.relative, c.period), p.x0, 7, 2'000'000);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double scale = kind == control::ControllerKind::tv ? a.sup_x : p.x0.norm();
        std::printf("  %-20s %-4s %g:%g  %-14s worst %.2e (t = %.4f) spread %.2e [%s]  steps %ld ref %ld"
                    "  %.2f s%s%s\n",
                    name, control::to_string(kind).c_str(), c.relative, c.period,
                    to_string(a.status), a.worst / scale, a.worst_time, a.reference_spread / scale,
                    kind == control::ControllerKind::tv ? "sup|x|" : "|x0|", a.run_steps,
                    a.reference_steps, seconds, a.reference_ok ? "" : "  reference: ",
                    a.reference_ok ? "" : a.reference_failure.c_str());
        if (!a.message.empty()) std::printf("      %s\n", a.message.c_str());
        std::fflush(stdout);
      }
    }
  }
}

}  // namespace
}  // namespace ptsim::simulation
