#pragma once
// The integrator interface of the simulators: y' = f(s, y) with root functions, one step at a
// time. Two methods implement it, both on SUNDIALS 6.4 (the only files that see SUNDIALS are
// integrator.cpp, cvode_integrator.cpp and erk_integrator.cpp):
//   CvodeIntegrator  CVODE, Adams-Moulton or BDF (multistep: a restart discards the history and
//                    climbs back from order 1, ~19 steps at rtol 1e-12);
//   ErkIntegrator    ARKODE's ERKStep, an embedded explicit Runge-Kutta pair (one-step: a restart
//                    keeps the step size and costs nothing else).
// The closed loop, the plant and the controller know nothing of either. Every SUNDIALS return
// flag is checked in one helper; failures during a run are reported (flag name and the solver's
// own message), never thrown through the caller's loop.
//
// Usage: reset(s0, y0) before the first step and after every event (the method's state is
// discarded, which is what a discontinuity requires), then step() towards a limit that is never
// passed. Roots of OdeSystem::roots are located by the solver's root finding; dense output inside
// the last step comes from the solver's interpolant.

#include <memory>
#include <string>
#include <vector>

#include "math/linalg.hpp"

namespace ptsim::simulation {

// y' = f(s, y) with root functions g(s, y). Callbacks return 0 on success, > 0 for a recoverable
// error (the solver retries with a smaller step), < 0 for an unrecoverable one.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  virtual int dimension() const = 0;
  virtual int root_count() const = 0;
  // +1: only increasing crossings are roots, -1: only decreasing, 0: both.
  virtual std::vector<int> root_directions() const { return std::vector<int>(root_count(), 0); }
  virtual int rhs(double s, const double* y, double* dy) = 0;
  virtual int roots(double s, const double* y, double* g) = 0;
  // Tolerances graded by the state (CvodeIntegrator only): when graded_tolerances() (fixed for
  // the system's lifetime), the integrator's rtol and atol of component i are multiplied by
  // f_i(y) >= 1, which tolerance_factors writes into f, before every step, at the step's start.
  virtual bool graded_tolerances() const { return false; }
  virtual void tolerance_factors(const double* /*y*/, double* /*f*/) const {}
};

// What every method is given: the relative tolerance, one absolute tolerance per component and
// an optional bound on the step.
struct ToleranceSettings {
  double rtol = 1e-12;
  std::vector<double> atol;  // one per component
  double max_step = 0;       // 0: no limit
  // The solvers' vector operations on the state: integrator.cpp's compact ones (the same
  // arithmetic with fewer calls), or NVECTOR_SERIAL's (the method before them, for benchmarks).
  bool compact_vector_operations = true;
};

struct SundialsState;  // the SUNDIALS context and vectors shared by both methods (integrator.cpp)

class Integrator {
 public:
  enum class Outcome { step, root, failure };

  virtual ~Integrator();
  Integrator(const Integrator&) = delete;
  Integrator& operator=(const Integrator&) = delete;

  // (Re)start at s0 from y0. `initial_step` > 0 is the first step to try: a restart after a jump
  // of a piecewise-constant input passes the last accepted step, so that it does not begin again
  // from the solver's tiny estimate; 0 lets the solver estimate it.
  void reset(double s0, const Eigen::Ref<const math::Vector>& y0, double initial_step = 0.0);
  // A new run begins: the next reset must not carry anything of earlier runs (a run's result
  // depends on its own data only: sweeps are bitwise the same for any thread count). CVODE keeps
  // nothing across a reset; ARKODE's step controller keeps its error history (ErkIntegrator).
  virtual void begin_run() {}
  // One internal step towards s_limit (never beyond: s_limit is the solver's stop time).
  Outcome step(double s_limit);
  double s() const { return s_; }
  // Whether the last step() ended exactly at its s_limit (the stop time).
  bool reached_limit() const { return reached_limit_; }
  const math::Vector& y() const { return y_; }
  // Which root functions have a root at the returned s (after Outcome::root): +1/-1 direction.
  const std::vector<int>& roots_found() const { return roots_found_; }
  // "CV_TOO_MUCH_WORK: ..." after Outcome::failure (failure_text below says where).
  const std::string& failure_message() const { return failure_; }

  // The size of the last accepted step (0 before the first step).
  virtual double last_step() const = 0;
  // y(s) (derivative 0) or y'(s) (1) for s inside the last step, from the method's interpolant.
  virtual void dense(double s, Eigen::Ref<math::Vector> out, int derivative = 0) const = 0;
  // y(s) where an estimate at the interpolant's accuracy suffices (a sup over a step): dense(s)
  // unless the method's dense output costs more (CentredPolarIntegrator).
  virtual void dense_estimate(double s, Eigen::Ref<math::Vector> out) const { dense(s, out, 0); }
  // y(s) for s inside the last step at the integration's own accuracy where the interpolant's
  // is coarser (ErkIntegrator with DOP853: a second solve from the step's start); returns
  // whether it did so (false: `out` untouched, dense(s) is the state). The second solve evaluates
  // the system's right-hand side: a caller whose system keeps state between calls (the law's
  // warm starts) saves and restores it around the call.
  virtual bool accurate_state(double /*s*/, Eigen::Ref<math::Vector> /*out*/) const {
    return false;
  }
  // The solver's name in messages: "CVODE" or "ARKODE".
  virtual const char* solver_name() const = 0;

  // Totals since construction, over every reset. (No root-evaluation count: ARKODE 6.4's
  // ERKStepRootInit leaves its counter uninitialised, and nothing needs it.)
  long steps() const { return before_.steps + counters().steps; }
  long rhs_evaluations() const { return before_.rhs + counters().rhs; }

  // rtol and every atol are those given at construction times `factor` (> 0) from the next step
  // on, with or without a reset; 1 restores them. Only a noisy run's physical phase changes them
  // (its accuracy relative to ||x0||, simulator.cpp "The accuracy of noisy runs"; between steps
  // where its state's scale changes, without a restart); an integrator whose factor was never
  // set is configured exactly as constructed. `atol_factor` (> 0) scales the atol instead.
  void set_tolerance_factor(double factor) { set_tolerance_factor(factor, factor); }
  void set_tolerance_factor(double factor, double atol_factor);
  double tolerance_factor() const { return factor_; }

 protected:
  // Creates the context and the vectors for `system` (settings.atol has one entry per component).
  Integrator(OdeSystem& system, const ToleranceSettings& settings);

  struct Counters {
    long steps = 0, rhs = 0;
  };
  // What one call of the solver returned: a flag < 0 is a failure (flag_name() names it).
  struct Advance {
    int flag = 0;
    bool root = false, stop_time = false;
  };
  // The solver's own counters (reset() keeps the totals whether or not its restart zeroes them).
  virtual Counters counters() const = 0;
  // Restart the solver at s0 from the state vector (already holding y0).
  virtual void restart(double s0, double initial_step) = 0;
  // One step in one-step mode with stop time s_limit; leaves the new s in `s_out`, the state in
  // the state vector and, after a root, the directions in roots_found_. A stop time the solver
  // refuses as too close to the start of a fresh or reset integration (ARK_TOO_CLOSE,
  // CV_TOO_CLOSE: within ~2 ulps of s) is reached where the state is (stop_time, s_out = s_limit,
  // the state unchanged): a shift of s by those ulps, not a failure. Such a limit arises where a
  // phase ends an ulp short of a known time it computes in another way (e.g. t = tau T just
  // below the noise's jump k h; the triple integrator under u_fxt, noise 1e-3 held 1e-4 T at
  // T = 0.01, failed so at t = 0.007755).
  virtual Advance advance(double s_limit, double& s_out) = 0;
  // Passes rtol and the atol vector (sun_->atol, already scaled) to the solver.
  virtual void apply_tolerances(double rtol) = 0;

  // The state vector's data (n entries): restart() reads y0 there, advance() leaves the state.
  double* state_data();

  // Setup calls must succeed; a failure there is a programming or configuration error.
  void check(int flag, const char* call) const;
  virtual std::string flag_name(int flag) const = 0;

  OdeSystem& system_;
  std::unique_ptr<SundialsState> sun_;
  std::vector<int> roots_found_;

 private:
  math::Vector y_;
  double s_ = 0;
  bool reached_limit_ = false;
  std::string failure_;
  Counters before_;
  double rtol_ = 0, factor_ = 1, atol_factor_ = 1;
  std::vector<double> atol_;  // as constructed
};

// The messages of a run's solver_failure, one wording for every simulator: the solver's failure
// of the last step at the run's time t (t, not the integrator's s, which may be a regularised
// time), and the run's step cap.
std::string failure_text(const Integrator& integrator, double t);
std::string step_limit_text(long max_steps, double t);
// The message of a run stopped on request (RunStatus::interrupted) at the run's time t.
std::string interrupted_text(double t);

}  // namespace ptsim::simulation
