#pragma once
// The grid of a sweep: the cartesian product of its axes (sweep_spec.hpp), cell index <-> axis
// values, and the closed-loop spec of each cell.
//
// Cells. The axes present, in the fixed order
//     controller, T, sampling_scheme, sampling_period, tau, disturbance_amplitude,
//     disturbance_frequency, noise_amplitude, rtol, atol, method, arrival_threshold
// (absent axes have one value: the scenario's), give cell index c = mixed-radix number of the
// axis indices with the LAST axis varying fastest (numpy's C order: np.unravel_index(c, sizes)).
// Runs. Run i (0 <= i < cells * runs_per_cell) belongs to cell i / runs_per_cell and is run
// k = i mod runs_per_cell of it; its seed is simulation::run_seed(master_seed, i) and its initial
// state initial_state(i) (initial_state.hpp): functions of i only.
//
// Designs. The design is computed (or completed from the given gains) and certified once per
// distinct T (scenario::closed_loop_spec): designs()[j] for T axis value j. A cell's spec is the
// scenario's loop with the cell's values; output.keep_samples is false (a sweep keeps statistics,
// never trajectories; ptsim replay turns it back on for one run).

#include <cstdint>
#include <string>
#include <vector>

#include "scenario/scenario.hpp"
#include "simulation/simulator.hpp"
#include "sweep/initial_state.hpp"
#include "sweep/sweep_spec.hpp"

namespace ptsim::sweep {

// The values of one cell (NaN for a signal the scenario does not have).
struct CellParameters {
  std::string controller;            // control::to_string of the kind
  double T = 1;
  simulation::SamplingScheme sampling_scheme = simulation::SamplingScheme::continuous;
  double sampling_period = 0;        // 0 for continuous cells
  double tau = 0;
  double noise_amplitude = 0, disturbance_amplitude = 0, disturbance_frequency = 0;
  std::size_t design = 0;            // index into Grid::designs()
  double rtol = 0, atol = 0, arrival_threshold = 0;  // the cell's integrator settings
  simulation::IntegrationMethod method = simulation::IntegrationMethod::adams;
};

class Grid {
 public:
  // Requires scenario.sweep. Computes the designs (slow-ish: CSDP when the gains are not given).
  // Throws math::InputError naming the scenario file if a design fails.
  explicit Grid(const scenario::Scenario& scenario);

  const scenario::Scenario& scenario() const { return scenario_; }
  const SweepSpec& spec() const { return *scenario_.sweep; }
  std::size_t cells() const { return cells_; }
  std::uint64_t runs_per_cell() const { return spec().runs_per_cell; }
  std::uint64_t total_runs() const { return cells_ * runs_per_cell(); }
  std::uint64_t master_seed() const { return master_seed_; }

  // The axes present (names as in the scenario file) and their sizes, slowest first.
  const std::vector<std::string>& axis_names() const { return axis_names_; }
  const std::vector<std::size_t>& axis_sizes() const { return axis_sizes_; }
  // cell -> index along each present axis, and back. Throw std::out_of_range.
  std::vector<std::size_t> axis_indices(std::size_t cell) const;
  std::size_t cell_index(const std::vector<std::size_t>& indices) const;

  CellParameters parameters(std::size_t cell) const;
  // "controller ct, noise_amplitude 0.001, ..." (the axes present), for messages.
  std::string describe(std::size_t cell) const;
  // The cell's closed-loop spec (keep_samples false).
  simulation::ClosedLoopSpec spec(std::size_t cell) const;
  const std::vector<design::PrescribedTimeDesign>& designs() const { return designs_; }

  std::size_t cell_of_run(std::uint64_t run) const {
    return static_cast<std::size_t>(run / runs_per_cell());
  }
  std::uint64_t run_seed(std::uint64_t run) const;
  // Run `run`'s initial state (InitialStateSampler with the cell's P_T).
  math::Vector initial_state(std::uint64_t run) const;

 private:
  scenario::Scenario scenario_;
  std::uint64_t master_seed_ = 0;
  std::size_t cells_ = 1;
  std::vector<std::string> axis_names_;
  std::vector<std::size_t> axis_sizes_;
  std::vector<int> axis_ids_;        // which axis (enum in grid.cpp) each present axis is
  std::vector<double> T_values_;     // one per design
  std::vector<design::PrescribedTimeDesign> designs_;
  std::vector<simulation::ClosedLoopSpec> base_specs_;  // one per design
  std::vector<InitialStateSampler> samplers_;           // one per design (P_T)
};

}  // namespace ptsim::sweep
