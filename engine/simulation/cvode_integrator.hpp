#pragma once
// The one place where ptsim calls SUNDIALS (CVODE 6.4). It integrates any OdeSystem; the closed
// loop, the plant and the controller know nothing of it. Every CVODE return flag is checked in one
// helper; failures during a run are reported (flag name and CVODE's own message), never thrown
// through the caller's loop.
//
// Usage: reset(s0, y0) before the first step and after every event (CVodeReInit: the history of
// the multistep method is discarded, which is what a discontinuity requires), then step() in
// CV_ONE_STEP mode. Roots of OdeSystem::roots are located by CVODE's root finding; dense output
// inside the last step comes from CVodeGetDky.

#include <memory>
#include <string>
#include <vector>

#include "math/linalg.hpp"

namespace ptsim::simulation {

// y' = f(s, y) with root functions g(s, y). Callbacks return 0 on success, > 0 for a recoverable
// error (CVODE retries with a smaller step), < 0 for an unrecoverable one.
class OdeSystem {
 public:
  virtual ~OdeSystem() = default;
  virtual int dimension() const = 0;
  virtual int root_count() const = 0;
  // +1: only increasing crossings are roots, -1: only decreasing, 0: both.
  virtual std::vector<int> root_directions() const { return std::vector<int>(root_count(), 0); }
  virtual int rhs(double s, const double* y, double* dy) = 0;
  virtual int roots(double s, const double* y, double* g) = 0;
};

struct CvodeSettings {
  bool bdf = false;  // false: Adams-Moulton (non-stiff, orders 1-12); true: BDF with a dense solver
  double rtol = 1e-12;
  std::vector<double> atol;  // one per component
  double max_step = 0;       // 0: no limit
};

class CvodeIntegrator {
 public:
  enum class Outcome { step, root, failure };

  CvodeIntegrator(OdeSystem& system, const CvodeSettings& settings);
  ~CvodeIntegrator();
  CvodeIntegrator(const CvodeIntegrator&) = delete;
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  // (Re)start at s0 from y0 (CVodeInit the first time, CVodeReInit afterwards). `initial_step`
  // > 0 is the first step to try (CVodeSetInitStep): a restart after a jump of a piecewise-constant
  // input passes the last accepted step, so that it does not begin again from CVODE's tiny
  // estimate; 0 lets CVODE estimate it.
  void reset(double s0, const Eigen::Ref<const math::Vector>& y0, double initial_step = 0.0);
  // One internal step towards s_limit (never beyond: CVodeSetStopTime(s_limit)).
  Outcome step(double s_limit);
  double s() const { return s_; }
  // Whether the last step() ended exactly at its s_limit (CVODE's stop time).
  bool reached_limit() const { return reached_limit_; }
  // The size of the last accepted step (CVodeGetLastStep; 0 before the first step).
  double last_step() const;
  const math::Vector& y() const { return y_; }
  // y(s) for s inside the last step (CVodeGetDky, k = 0 or 1).
  void dense(double s, Eigen::Ref<math::Vector> out, int derivative = 0) const;
  // Which root functions have a root at the returned s (after Outcome::root): +1/-1 direction.
  const std::vector<int>& roots_found() const { return roots_found_; }
  // "CV_TOO_MUCH_WORK: ..." after Outcome::failure (failure_text below says where).
  const std::string& failure_message() const { return failure_; }

  long steps() const;
  long rhs_evaluations() const;
  long root_evaluations() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  OdeSystem& system_;
  math::Vector y_;
  double s_ = 0;
  bool reached_limit_ = false;
  std::vector<int> roots_found_;
  std::string failure_;
  long steps_before_ = 0, rhs_before_ = 0, roots_before_ = 0;
};

// The CVODE settings of a closed-loop integration of `dimension` components from the spec's
// integrator block: its method, rtol, and its atol for every component (the simulators scale
// their states so that one absolute tolerance fits every component).
struct IntegratorSettings;
CvodeSettings cvode_settings(const IntegratorSettings& integrator, int dimension);

// The messages of a run's solver_failure, one wording for every simulator: CVODE's failure of the
// last step at the run's time t (t, not the integrator's s, which may be a regularised time), and
// the run's step cap.
std::string failure_text(const CvodeIntegrator& integrator, double t);
std::string step_limit_text(long max_steps, double t);

}  // namespace ptsim::simulation
