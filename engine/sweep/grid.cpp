#include "sweep/grid.hpp"

#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "math/constants.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::sweep {
namespace {

// The axes in cell order (slowest first), with their names in the scenario file.
enum Axis {
  kController, kT, kScheme, kPeriod, kTau, kDistAmp, kDistFreq, kNoiseAmp,
  kRtol, kAtol, kMethod, kArrival, kAxisCount
};
const char* const kAxisNames[kAxisCount] = {
    "controller", "T", "sampling_scheme", "sampling_period", "tau", "disturbance_amplitude",
    "disturbance_frequency", "noise_amplitude", "rtol", "atol", "method", "arrival_threshold"};

std::size_t axis_size(const GridAxes& g, int axis) {
  switch (axis) {
    case kController: return g.controller.size();
    case kT: return g.T.size();
    case kScheme: return g.sampling_scheme.size();
    case kPeriod: return g.sampling_period.size();
    case kTau: return g.tau.size();
    case kDistAmp: return g.disturbance_amplitude.size();
    case kDistFreq: return g.disturbance_frequency.size();
    case kNoiseAmp: return g.noise_amplitude.size();
    case kRtol: return g.rtol.size();
    case kAtol: return g.atol.size();
    case kMethod: return g.method.size();
    case kArrival: return g.arrival_threshold.size();
  }
  return 0;
}

std::string format(double x) {
  std::ostringstream out;
  out.precision(6);
  out << x;
  return out.str();
}

}  // namespace

Grid::Grid(const scenario::Scenario& scenario) : scenario_(scenario) {
  if (!scenario_.sweep)
    throw math::InputError(scenario_.source_path + ": no sweep block (sweep: runs_per_cell, ...)");
  const SweepSpec& s = *scenario_.sweep;
  master_seed_ = s.seed ? *s.seed : scenario_.seed;
  for (int a = 0; a < kAxisCount; ++a) {
    const std::size_t k = axis_size(s.grid, a);
    if (k == 0) continue;
    axis_names_.push_back(kAxisNames[a]);
    axis_sizes_.push_back(k);
    axis_ids_.push_back(a);
    cells_ *= k;
  }
  T_values_ = s.grid.T.empty() ? std::vector<double>{scenario_.T} : s.grid.T;
  for (double T : T_values_) {
    scenario::Scenario sc = scenario_;
    sc.T = T;
    base_specs_.push_back(scenario::closed_loop_spec(sc));
    base_specs_.back().output.keep_samples = false;
    designs_.push_back(base_specs_.back().design);
    samplers_.emplace_back(s.initial_state, designs_.back().PT);
  }
}

std::vector<std::size_t> Grid::axis_indices(std::size_t cell) const {
  if (cell >= cells_)
    throw std::out_of_range("sweep cell " + std::to_string(cell) + " of " + std::to_string(cells_));
  std::vector<std::size_t> idx(axis_sizes_.size());
  for (std::size_t a = axis_sizes_.size(); a-- > 0;) {
    idx[a] = cell % axis_sizes_[a];
    cell /= axis_sizes_[a];
  }
  return idx;
}

std::size_t Grid::cell_index(const std::vector<std::size_t>& indices) const {
  if (indices.size() != axis_sizes_.size())
    throw std::out_of_range("sweep cell: expected " + std::to_string(axis_sizes_.size()) +
                            " axis indices, got " + std::to_string(indices.size()));
  std::size_t c = 0;
  for (std::size_t a = 0; a < indices.size(); ++a) {
    if (indices[a] >= axis_sizes_[a])
      throw std::out_of_range("sweep cell: index " + std::to_string(indices[a]) + " of axis " +
                              axis_names_[a] + " (size " + std::to_string(axis_sizes_[a]) + ")");
    c = c * axis_sizes_[a] + indices[a];
  }
  return c;
}

CellParameters Grid::parameters(std::size_t cell) const {
  const GridAxes& g = spec().grid;
  const auto idx = axis_indices(cell);
  std::size_t at[kAxisCount] = {0};
  for (std::size_t a = 0; a < idx.size(); ++a) at[axis_ids_[a]] = idx[a];
  CellParameters p;
  p.controller = g.controller.empty() ? control::to_string(scenario_.controller.kind)
                                      : g.controller[at[kController]].name;
  p.design = at[kT];
  p.T = T_values_[p.design];
  p.sampling_scheme = g.sampling_scheme.empty() ? scenario_.sampling.scheme : g.sampling_scheme[at[kScheme]];
  p.sampling_period = g.sampling_period.empty() ? scenario_.sampling.period : g.sampling_period[at[kPeriod]];
  if (p.sampling_scheme == simulation::SamplingScheme::continuous) p.sampling_period = 0;
  p.tau = g.tau.empty() ? scenario_.delay.tau : g.tau[at[kTau]];
  auto scalar = [](const plant::SignalSpec& sig) {
    if (sig.kind == plant::SignalKind::zero) return kNaN;
    return sig.amplitude.size() > 0 ? sig.amplitude.cwiseAbs().maxCoeff() : 0.0;
  };
  p.noise_amplitude = g.noise_amplitude.empty() ? scalar(scenario_.noise.signal) : g.noise_amplitude[at[kNoiseAmp]];
  p.disturbance_amplitude = g.disturbance_amplitude.empty() ? scalar(scenario_.disturbance.signal)
                                                            : g.disturbance_amplitude[at[kDistAmp]];
  const auto& ds = scenario_.disturbance.signal;
  p.disturbance_frequency = g.disturbance_frequency.empty()
                                ? (ds.kind == plant::SignalKind::sinusoid ? ds.frequency : kNaN)
                                : g.disturbance_frequency[at[kDistFreq]];
  const auto& in = scenario_.integrator;
  p.rtol = g.rtol.empty() ? in.rtol : g.rtol[at[kRtol]];
  p.atol = g.atol.empty() ? in.atol : g.atol[at[kAtol]];
  p.method = g.method.empty() ? in.method : g.method[at[kMethod]];
  p.arrival_threshold = g.arrival_threshold.empty() ? in.arrival_threshold
                                                    : g.arrival_threshold[at[kArrival]];
  return p;
}

std::string Grid::describe(std::size_t cell) const {
  const CellParameters p = parameters(cell);
  std::string out;
  for (int a : axis_ids_) {
    std::string value;
    switch (a) {
      case kController: value = p.controller; break;
      case kT: value = format(p.T); break;
      case kScheme: value = simulation::to_string(p.sampling_scheme); break;
      case kPeriod: value = format(p.sampling_period); break;
      case kTau: value = format(p.tau); break;
      case kDistAmp: value = format(p.disturbance_amplitude); break;
      case kDistFreq: value = format(p.disturbance_frequency); break;
      case kNoiseAmp: value = format(p.noise_amplitude); break;
      case kRtol: value = format(p.rtol); break;
      case kAtol: value = format(p.atol); break;
      case kMethod: value = simulation::to_string(p.method); break;
      case kArrival: value = format(p.arrival_threshold); break;
    }
    out += (out.empty() ? "" : ", ") + std::string(kAxisNames[a]) + " " + value;
  }
  return out.empty() ? "the only cell" : out;
}

simulation::ClosedLoopSpec Grid::spec(std::size_t cell) const {
  const GridAxes& g = spec().grid;
  const auto idx = axis_indices(cell);
  std::size_t at[kAxisCount] = {0};
  for (std::size_t a = 0; a < idx.size(); ++a) at[axis_ids_[a]] = idx[a];
  simulation::ClosedLoopSpec s = base_specs_[at[kT]];
  if (!g.controller.empty()) s.controller = g.controller[at[kController]].options;
  if (!g.sampling_scheme.empty()) s.sampling.scheme = g.sampling_scheme[at[kScheme]];
  if (!g.sampling_period.empty()) s.sampling.period = g.sampling_period[at[kPeriod]];
  if (s.sampling.scheme == simulation::SamplingScheme::continuous) s.sampling.period = 0;
  if (s.sampling.scheme != simulation::SamplingScheme::consistent) s.sampling.landing_samples = 0;
  if (!g.tau.empty()) s.delay.tau = g.tau[at[kTau]];
  // Amplitude axes: a scalar for every component; 0 switches the signal off (an exact
  // measurement / no disturbance), so that e.g. the sliding mode at the origin exists.
  auto set_amplitude = [](plant::SignalSpec& sig, double a) {
    if (a == 0) {
      sig.kind = plant::SignalKind::zero;
      sig.amplitude.resize(0);
    } else {
      sig.amplitude.setConstant(a);
    }
  };
  if (!g.noise_amplitude.empty()) set_amplitude(s.noise.signal, g.noise_amplitude[at[kNoiseAmp]]);
  if (!g.disturbance_frequency.empty()) s.disturbance.signal.frequency = g.disturbance_frequency[at[kDistFreq]];
  if (!g.disturbance_amplitude.empty())
    set_amplitude(s.disturbance.signal, g.disturbance_amplitude[at[kDistAmp]]);
  if (!g.rtol.empty()) s.integrator.rtol = g.rtol[at[kRtol]];
  if (!g.atol.empty()) s.integrator.atol = g.atol[at[kAtol]];
  if (!g.method.empty()) s.integrator.method = g.method[at[kMethod]];
  if (!g.arrival_threshold.empty()) s.integrator.arrival_threshold = g.arrival_threshold[at[kArrival]];
  return s;
}

std::uint64_t Grid::run_seed(std::uint64_t run) const { return simulation::run_seed(master_seed_, run); }

math::Vector Grid::initial_state(std::uint64_t run) const {
  const std::size_t cell = cell_of_run(run);
  // The index along the T axis (no allocation: this is called once per run).
  std::size_t design = 0, c = cell;
  for (std::size_t a = axis_sizes_.size(); a-- > 0;) {
    if (axis_ids_[a] == kT) design = c % axis_sizes_[a];
    c /= axis_sizes_[a];
  }
  return samplers_[design].sample(run_seed(run), run % runs_per_cell());
}

}  // namespace ptsim::sweep
