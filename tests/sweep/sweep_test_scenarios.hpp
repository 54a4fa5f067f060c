#pragma once
// Scenario texts of the sweep tests: the paper's oscillator with its gains (no CSDP), short
// horizons and tolerances chosen for speed (rtol 1e-8: ~0.8 ms per nominal run, README).
#include <string>

#include "scenario/scenario_loader.hpp"
#include "sweep/grid.hpp"

namespace ptsim::sweep::testing {

// The grid of a scenario text (`name`: the file name its error messages give).
inline Grid grid_of(const std::string& text, const std::string& name = "sweep_test.yaml") {
  return Grid(scenario::load_scenario_text(text, name));
}

inline std::string oscillator_header(const std::string& extra = "") {
  return "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
         "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n  K: [[-5.5, -3]]\n"
         "initial_states:\n  - [0.2, 0]\nhorizon: 1.5\nintegrator:\n  rtol: 1.0e-8\n" +
         extra;
}

// A 2 x 2 grid (controller ct/fxt x noise 0/1e-3) of `runs` runs per cell; ||x0|| <= 1 (larger
// states with noise chatter near the origin and cost up to max_steps per run).
inline std::string small_sweep(int runs, const std::string& sweep_extra = "") {
  return oscillator_header("noise:\n  kind: random\n  amplitude: 0.001\n  period: 0.01\n") +
         "sweep:\n  runs_per_cell: " + std::to_string(runs) +
         "\n  seed: 42\n  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 1.0}\n"
         "  grid:\n    controller: [ct, fxt]\n    noise_amplitude: [0, 1.0e-3]\n" + sweep_extra;
}

// Uneven run costs: the same grid with initial states up to ||x0|| = 3 under noise 1e-3, whose
// noisy runs from large states chatter near the origin for many steps; 2 x 2 cells of `runs`.
inline std::string uneven_sweep(int runs) {
  return oscillator_header("noise:\n  kind: random\n  amplitude: 0.001\n  period: 0.01\n") +
         "sweep:\n  runs_per_cell: " + std::to_string(runs) +
         "\n  seed: 5\n  initial_state:\n    magnitude: {kind: log_uniform, min: 1.0e-2, max: 3.0}\n"
         "  grid:\n    controller: [ct, fxt]\n    noise_amplitude: [0, 1.0e-3]\n";
}

}  // namespace ptsim::sweep::testing
