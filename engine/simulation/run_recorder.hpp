#pragma once
// What a run records as it goes, whatever its integration method: the dense samples at the
// requested output times, the final residual sup ||x|| over [horizon - final_window, horizon],
// max |u_i|, and the epsilon-settling times from the crossings of r = ||x/||x0|| ||_d.
//
// Contract: samples are emitted in increasing time, each once; a run that ends early (solver
// failure) keeps exactly the samples it reached (finish() cuts the arrays back). Besides the grid
// `times`, emit_off_grid() adds a sample at an instant the grid does not have (the arrival
// instant t_s with output.sampling log_to_T, output_grid.hpp): the arrays hold one such sample
// without reallocating, further ones (a run that arrives again after leaving the origin) grow them. The epsilon-
// settling time of level eps_j is the last downward crossing of r through eps_j after which r
// stays below it up to the horizon: it is 0 if r never was above it, and NaN if r > eps_j at the
// end or the run failed.

#include <vector>

#include "simulation/run_result.hpp"

namespace ptsim::simulation {

class RunRecorder {
 public:
  // `times`: the output sample times (output_grid.hpp: sorted, within [0, horizon]); empty:
  // statistics only.
  RunRecorder(RunResult& result, const std::vector<double>& times, Eigen::Index n, Eigen::Index m,
              const std::vector<double>& epsilons, double window_start);

  // The next sample time not yet emitted, if it is <= t.
  bool sample_due(double t) const { return next_ < times_.size() && times_[next_] <= t; }
  double next_sample_time() const { return times_[next_]; }
  // Emits the next sample (x, x_measured in the plant's coordinates) and records x and u.
  void emit(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& x_measured,
            const Eigen::Ref<const Vector>& u, double r);

  // Emits a sample at t, between the last sample emitted and the next grid time (not after it);
  // nothing if t is the last sample's time or no samples are kept (empty grid).
  void emit_off_grid(double t, const Eigen::Ref<const Vector>& x,
                     const Eigen::Ref<const Vector>& x_measured, const Eigen::Ref<const Vector>& u,
                     double r);

  // Statistics of a state or a control that is not a sample (steps, events).
  void record_state(double t, const Eigen::Ref<const Vector>& x);
  void record_zero_state(double t);  // x = 0 at t (the origin)
  void record_control(const Eigen::Ref<const Vector>& u);

  // r crossed eps_j at t: direction < 0 downwards, > 0 upwards.
  void epsilon_crossing(std::size_t j, int direction, double t);
  // Every level not yet crossed downwards is crossed at t (the state became numerically zero).
  void all_levels_reached(double t);

  // Cuts the arrays to the samples emitted and sets the epsilon-settling times from r at the end
  // (`r_end`) for a run that ended with a status other than a failure.
  void finish(double r_end);

 private:
  void resize_samples(Eigen::Index k);  // keeps the first min(k, current) samples

  RunResult& res_;
  const std::vector<double>& times_;
  std::size_t next_ = 0;   // the next grid time to emit
  Eigen::Index count_ = 0;  // samples emitted (grid and off-grid)
  double window_start_;
  std::vector<double> candidate_;  // last downward crossing (NaN after an upward one)
};

}  // namespace ptsim::simulation
