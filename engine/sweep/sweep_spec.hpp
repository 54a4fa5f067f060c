#pragma once
// The specification of a Monte Carlo sweep: the `sweep:` block of a scenario file
// (scenarios/README.md, "### `sweep`"). A plain struct with defaults, header-only: the scenario
// loader (ptsim_scenario) fills it without depending on the sweep module (ptsim_sweep), which
// depends on ptsim_scenario.
//
// A sweep is the cartesian product of its grid axes (grid.hpp: the cells) times runs_per_cell
// runs per cell. Run i (global index, 0 <= i < cells * runs_per_cell) belongs to cell
// i / runs_per_cell; its seed is simulation::run_seed(master_seed, i), and its initial state and
// random signals are functions of that seed (and of its cell) only (initial_state.hpp), so a run
// never depends on the thread or MPI rank that computes it.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "math/linalg.hpp"
#include "math/enum_names.hpp"
#include "simulation/closed_loop_spec.hpp"

namespace ptsim::sweep {

// The norm whose unit sphere the direction of x0 lies on:
//   euclidean  ||v||_2 = 1,
//   PT         v^T P_T v = 1 with P_T of the cell's design (Theorem 1, part 3; the norm the
//              homogeneous feedback uses: ||x0||_{P_T} is the "||x0||" of u_ct and u_fxt).
enum class DirectionNorm { euclidean, PT };
inline constexpr math::EnumNames<DirectionNorm, 2> kDirectionNormNames{
    {{DirectionNorm::euclidean, "euclidean"}, {DirectionNorm::PT, "PT"}}};
inline const char* to_string(DirectionNorm k) { return math::name_of(kDirectionNormNames, k); }
// sphere: uniform on the unit sphere of the norm (for PT: the image of the uniform distribution on
//         the Euclidean sphere under v = L^{-T} z, P_T = L L^T);
// list:   the given directions, normalised to unit norm, run k of a cell takes list[k mod size].
enum class DirectionKind { sphere, list };
inline constexpr math::EnumNames<DirectionKind, 2> kDirectionKindNames{
    {{DirectionKind::sphere, "sphere"}, {DirectionKind::list, "list"}}};
inline const char* to_string(DirectionKind k) { return math::name_of(kDirectionKindNames, k); }
// fixed: ||x0|| = magnitude_min (= magnitude_max); log_uniform: ln ||x0|| uniform on
// [ln magnitude_min, ln magnitude_max].
enum class MagnitudeKind { fixed, log_uniform };
inline constexpr math::EnumNames<MagnitudeKind, 2> kMagnitudeKindNames{
    {{MagnitudeKind::log_uniform, "log_uniform"}, {MagnitudeKind::fixed, "fixed"}}};
inline const char* to_string(MagnitudeKind k) { return math::name_of(kMagnitudeKindNames, k); }

struct InitialStateDistribution {
  DirectionKind direction = DirectionKind::sphere;
  DirectionNorm norm = DirectionNorm::euclidean;
  std::vector<math::Vector> directions;  // list only; each nonzero, size n
  MagnitudeKind magnitude = MagnitudeKind::log_uniform;
  double magnitude_min = 1e-2, magnitude_max = 1e2;  // 0 < min <= max (fixed: min == max)
};

// One value of the controller axis: the options and the name shown in the file (its kind,
// e.g. "ct"; "linear" for a plain linear feedback).
struct ControllerChoice {
  std::string name;
  control::ControllerOptions options;
};

// The grid axes. An empty axis is absent: every cell then takes the scenario's own value.
// Semantics of each value:
//   controller              the feedback (replaces the scenario's controller block)
//   T                       the prescribed time (the design is computed/completed once per T)
//   sampling_scheme         continuous | explicit_hold | consistent
//   sampling_period         h (ignored, set to 0, in continuous cells)
//   tau                     the input delay
//   noise_amplitude         a >= 0 of the scenario's noise signal, every component (0: no noise)
//   disturbance_amplitude   a of the scenario's disturbance signal, every component (0: none)
//   disturbance_frequency   omega of the scenario's sinusoidal disturbance
//   rtol, atol, method, arrival_threshold   the integrator's settings (accuracy studies)
struct GridAxes {
  std::vector<ControllerChoice> controller;
  std::vector<double> T;
  std::vector<simulation::SamplingScheme> sampling_scheme;
  std::vector<double> sampling_period;
  std::vector<double> tau;
  std::vector<double> noise_amplitude;
  std::vector<double> disturbance_amplitude;
  std::vector<double> disturbance_frequency;
  std::vector<double> rtol, atol;
  std::vector<simulation::IntegrationMethod> method;
  std::vector<double> arrival_threshold;
};

struct SweepSpec {
  std::uint64_t runs_per_cell = 1;
  std::optional<std::uint64_t> seed;  // master seed; absent: the scenario's top-level seed
  InitialStateDistribution initial_state;
  GridAxes grid;
  int histogram_bins = 50;            // equal-width bins of the settling time on [0, horizon]
};

}  // namespace ptsim::sweep
