#pragma once
// What one closed-loop run produces: the settling time with its error bound, epsilon-settling
// times, residual and effort measures, solver statistics, a status, and dense samples.
// Expected outcomes (settled, not settled by the horizon, solver failure) are a status, never an
// exception.

#include <limits>
#include <string>
#include <vector>

#include "math/linalg.hpp"

namespace ptsim::simulation {

using math::Matrix;
using math::Vector;

enum class RunStatus {
  settled,          // reached x = 0 and stayed there until the horizon (or left and came back)
  not_settled,      // x != 0 at the horizon
  solver_failure,   // CVODE failed; message holds CVODE's flag name and text
  event_limit,      // more origin arrivals/exits than IntegratorSettings::max_origin_events
  // Stopped on request (RunSimulator::set_stop: `ptsim run` on SIGINT/SIGTERM) before the
  // horizon; message "interrupted at t = ...". Its samples and statistics are those of the
  // uninterrupted run up to that t (a prefix, bitwise); not a result: `ptsim sweep` never writes it.
  interrupted,
};
inline const char* to_string(RunStatus s) {
  switch (s) {
    case RunStatus::settled: return "settled";
    case RunStatus::not_settled: return "not_settled";
    case RunStatus::solver_failure: return "solver_failure";
    case RunStatus::event_limit: return "event_limit";
    case RunStatus::interrupted: return "interrupted";
  }
  return "unknown";
}

struct RunResult {
  RunStatus status = RunStatus::not_settled;
  std::string message;

  // Settling (arrival) time: the first time x = 0 is reached after which the state stays at the
  // origin until the horizon; NaN if none. settling_time_error_bound is the arrival
  // extrapolation's part only (the remaining time r/|dr/dt| at r = arrival_threshold, see
  // simulator.hpp; h for a sampled loop). settling_time_error_estimate is the error estimate of
  // t_s (settling_error_estimate.hpp: integration error of t from a companion run at a tighter
  // tolerance + the extrapolation + the design's residual); NaN when not settled or when
  // integrator.error_estimate is off, +infinity when the companion run did not settle.
  // arrival_times / exit_times: every arrival at and exit from the origin.
  double settling_time = std::numeric_limits<double>::quiet_NaN();
  double settling_time_error_bound = std::numeric_limits<double>::quiet_NaN();
  double settling_time_error_estimate = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> arrival_times, exit_times;

  // epsilon_settling_times[j]: inf{ t : r(s) <= epsilons[j] for all s in [t, horizon] }, NaN if
  // r > epsilons[j] at the horizon. r(t) = ||x(t)/||x0|| ||_d.
  std::vector<double> epsilons, epsilon_settling_times;

  // sup ||x(t)||_2 over [horizon - final_window, horizon]; NaN for a failed run (see
  // clear_unreached_statistics). The simulators accumulate it from 0 with std::max.
  double final_residual = 0;
  // max over t and components of |u_i(t)|, at steps, samples and, in the continuous loop's polar
  // phase, points inside each step no more than 0.5 rad of turn apart with the local maxima that
  // may exceed the running maximum refined (simulator.cpp, record_control_inside_step); a lower
  // bound of the true maximum (measured within 2e-9 of it). For a failed run, over the part
  // of [0, horizon] it computed (a lower bound, and often the sign of the blow-up that failed it).
  double max_abs_u = 0;
  long steps = 0, rhs_evaluations = 0, events = 0, reinitializations = 0;

  // Dense samples at the requested times (columns), in the plant's own coordinates.
  Vector t;           // K
  Matrix x;           // n x K
  Matrix x_measured;  // n x K  (x + q1)
  Matrix u;           // m x K
  Vector r;           // K, ||x/||x0|| ||_d
  // With an input delay (tau > 0) the feedback acts on the predictor y(t) = x(t + tau) (nominal
  // loop, eq. predictor): its samples, n x K; empty when tau = 0.
  Matrix y;
};

// Whether the run reached the horizon (settled or not_settled): only then are the statistics
// defined over [0, horizon] -- settling time, epsilon-settling times, final residual -- computed.
inline bool reached_horizon(RunStatus s) {
  return s == RunStatus::settled || s == RunStatus::not_settled;
}

// A failed run (solver_failure, event_limit) or an interrupted one stopped before the horizon:
// sets the statistics it did not reach to NaN, so that no number of such a run reads as a result
// (a final residual of 0 looks perfect). Called where results leave the engine: the run and
// replay commands and the sweep's row conversion.
inline void clear_unreached_statistics(RunResult& r) {
  if (reached_horizon(r.status)) return;
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  r.settling_time = r.settling_time_error_bound = r.settling_time_error_estimate = kNaN;
  r.final_residual = kNaN;
  for (double& t : r.epsilon_settling_times) t = kNaN;
}

}  // namespace ptsim::simulation
