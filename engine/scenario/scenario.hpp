#pragma once
// A scenario: everything one `ptsim run` needs, as a plain struct with defaults. The YAML schema
// is this struct (scenario_loader.hpp reads it; scenarios/README.md documents every field with its
// unit and default).

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "plant/plant_labels.hpp"
#include "simulation/closed_loop_spec.hpp"
#include "sweep/sweep_spec.hpp"  // header-only plain struct: no link dependency on ptsim_sweep

namespace ptsim::scenario {

using math::Matrix;
using math::Vector;

struct GivenGains {  // a design given in the file instead of computed (Theorem 1's K0, G_d, X, K)
  Matrix K0, Gd, X, K;
};

struct Scenario {
  std::string source_path;          // file it was read from (for messages)
  std::string source_text;          // the YAML text, stored in outputs
  std::string name;                 // defaults to the file name without extension
  Matrix A, B;
  plant::PlantLabels labels;        // plant.state_names, ...: figures and files only
  double T = 1.0;                   // prescribed settling time
  std::optional<GivenGains> gains;  // absent: design computed from (A, B, T)
  control::ControllerOptions controller;
  std::vector<Vector> initial_states;
  simulation::DisturbanceSettings disturbance;
  simulation::NoiseSettings noise;
  simulation::IntegratorSettings integrator;
  simulation::OutputSettings output;
  simulation::DelaySettings delay;        // tau = 0: delay-free
  simulation::SamplingSettings sampling;  // continuous by default
  double horizon = 2.0;             // simulated span [0, horizon], time units of A
  std::uint64_t seed = 1;           // master seed: run i uses simulation::run_seed(seed, i)
  // The `sweep:` block (Monte Carlo sweep, `ptsim sweep`); absent in plain scenarios. `ptsim run`
  // ignores it and simulates initial_states.
  std::optional<sweep::SweepSpec> sweep;
};

}  // namespace ptsim::scenario
