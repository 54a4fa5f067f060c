#pragma once
// What a run records as it goes, for all three simulators (simulator.hpp, sampled_simulator.hpp,
// delayed_simulator.hpp): the dense samples at the output sample times (output_grid.hpp), the
// final residual sup ||x|| over [horizon - final_window, horizon], max |u_i|, and the
// epsilon-settling times from the crossings of r = ||x/||x0|| ||_d.
//
// Contract: samples are emitted in increasing time, each once; a run that ends early (solver
// failure, interrupted) keeps exactly the samples it reached (finish() cuts the arrays back). Besides the grid
// `times`, emit_off_grid() adds a sample at an instant the grid does not have (the arrival
// instant t_s with output.sampling log_to_T, output_grid.hpp): the arrays then hold one such
// sample without reallocating, further ones (a run that arrives again after leaving the origin)
// grow them. The epsilon-settling time of level eps_j is the last downward crossing of r through
// eps_j after which r stays below it up to the horizon: it is 0 if r never was above it, and NaN
// if r > eps_j at the end or the run failed.
//
// Crossings come in one of two ways: a continuous run reports them as root events
// (epsilon_crossing), a run that sees r at discrete times (the sampled loop's instants, the
// delayed plant's steps) passes each value to observe_levels.

#include <limits>
#include <vector>

#include "simulation/run_result.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {

// The rows of a sample besides t and r.
struct SampleRows {
  Eigen::Index n = 0;      // x and x_measured
  Eigen::Index m = 0;      // u; 0: not recorded here (the delayed simulator takes its feedback
                           // loop's u samples afterwards)
  bool predictor = false;  // y (n rows): the predictor of a loop with an input delay
};

// Which values of a sample enter the run's statistics (final residual, max |u|).
//   state_and_control  x and u (the delay-free loop: a sample is a point of its trajectory);
//   state              x only (the delayed plant: its u samples are the feedback loop's, counted
//                      there);
//   none               neither (the sampled loop measures its outcomes at the instants t_k, so
//                      that they do not depend on whether samples are kept).
enum class SampleStatistics { state_and_control, state, none };

class RunRecorder {
 public:
  // `times`: the output sample times (output_sample_times(): sorted, within [0, horizon]);
  // empty: statistics only. Epsilon levels and the final window from `output`.
  RunRecorder(RunResult& result, const std::vector<double>& times, const SampleRows& rows,
              SampleStatistics statistics, const OutputSettings& output, double horizon);

  // The next sample time not yet emitted, if it is <= t (sample_due) or < t (sample_due_before).
  bool sample_due(double t) const { return next_ < times_.size() && times_[next_] <= t; }
  bool sample_due_before(double t) const { return next_ < times_.size() && times_[next_] < t; }
  double next_sample_time() const { return times_[next_]; }
  // Samples emitted so far.
  Eigen::Index samples() const { return count_; }

  // Emits the next sample (x, x_measured in the plant's coordinates; y with SampleRows::predictor).
  void emit(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& x_measured,
            const Eigen::Ref<const Vector>& u, double r);
  void emit(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& x_measured,
            const Eigen::Ref<const Vector>& u, double r, const Eigen::Ref<const Vector>& y);

  // Emits a sample at t, between the last sample emitted and the next grid time (not after it);
  // nothing if t is the last sample's time or no samples are kept (empty grid).
  void emit_off_grid(double t, const Eigen::Ref<const Vector>& x,
                     const Eigen::Ref<const Vector>& x_measured, const Eigen::Ref<const Vector>& u,
                     double r);

  // Statistics of a state or a control that is not a sample (steps, instants, events).
  void record_state(double t, const Eigen::Ref<const Vector>& x);
  void record_zero_state(double t);  // x = 0 at t (the origin)
  void record_control(const Eigen::Ref<const Vector>& u);

  // r crossed eps_j at t: direction < 0 downwards, > 0 upwards.
  void epsilon_crossing(std::size_t j, int direction, double t);
  // Every level not yet crossed downwards is crossed at t (the state became numerically zero).
  void all_levels_reached(double t);
  // r observed at discrete times: a level that r is at or below and was above at the previous
  // observation (every level is above before the first) is crossed downwards at crossing_time(j)
  // (the observation's time, or an instant located between two observations); a level that r is
  // above is crossed upwards.
  template <class CrossingTime>
  void observe_levels(double r, const CrossingTime& crossing_time) {
    for (std::size_t j = 0; j < above_.size(); ++j) {
      if (r > res_.epsilons[j]) {
        if (!above_[j]) epsilon_crossing(j, +1, 0.0);
        above_[j] = true;
      } else if (above_[j]) {
        epsilon_crossing(j, -1, crossing_time(j));
      }
    }
  }

  // Cuts the arrays to the samples emitted (at most `max_samples`: the delayed simulator keeps only
  // the samples its feedback loop reached as well) and sets the epsilon-settling times from r at
  // the end (`r_end`) for a run that reached the horizon (not failed, not interrupted).
  void finish(double r_end, Eigen::Index max_samples = std::numeric_limits<Eigen::Index>::max());

 private:
  void resize_samples(Eigen::Index k);  // keeps the first min(k, current) samples
  void write_sample(double t, const Eigen::Ref<const Vector>& x,
                    const Eigen::Ref<const Vector>& x_measured, const Eigen::Ref<const Vector>& u,
                    double r);

  RunResult& res_;
  const std::vector<double>& times_;
  const SampleStatistics statistics_;
  const bool predictor_;
  std::size_t next_ = 0;   // the next grid time to emit
  Eigen::Index count_ = 0;  // samples emitted (grid and off-grid)
  double window_start_;
  std::vector<double> candidate_;  // last downward crossing (NaN after an upward one)
  std::vector<bool> above_;        // r above the level at the last crossing (observe_levels)
};

}  // namespace ptsim::simulation
