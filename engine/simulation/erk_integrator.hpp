#pragma once
// The one-step implementation of the integrator interface (integrator.hpp): ARKODE's ERKStep
// (SUNDIALS 6.4), an embedded explicit Runge-Kutta pair with ARKODE's adaptive step control and
// Hermite dense output; the state at a root found inside a step is a step of the pair itself
// (erk_integrator.cpp, restep_to_root), not the interpolant's. reset() is ERKStepReset: the state
// and the time are replaced, the step size and the controller's error history are kept
// (initial_step > 0 sets the next step); a
// fresh start (initial_step 0, ARKODE estimates the step) begins with a new ARKODE memory. A one-step method has no history to rebuild after a restart, which is
// why it integrates the loops that restart at every jump of a held input (simulator.hpp,
// "Phases"): CVODE's Adams method climbs back from order 1 there, ~19 steps per restart at rtol
// 1e-12.

#include <memory>
#include <vector>

#include "simulation/integrator.hpp"

struct _generic_N_Vector;  // SUNDIALS' N_Vector (erk_integrator.cpp)

namespace ptsim::simulation {

// The embedded pairs of order >= 5 (order / embedding): ARKODE 6.4's built-in ones, and
// DOP853's method given to ARKODE as a custom table (dormand_prince_8_5_table below).
enum class ErkTable {
  verner_6_5,          // ARKODE_VERNER_8_5_6
  fehlberg_8_7,        // ARKODE_FEHLBERG_13_7_8
  dormand_prince_5_4,  // ARKODE_DORMAND_PRINCE_7_4_5
  dormand_prince_8_5,  // DOP853's 12 stages, its 5th-order embedding alone (below)
};

// An explicit Runge-Kutta pair by its coefficients, in ARKODE's layout (ARKodeButcherTable_Create):
// A row-major stages x stages (strictly lower), the method's weights b (order q), the embedding's
// d (order p).
struct ButcherTable {
  int stages = 0, q = 0, p = 0;
  std::vector<double> c, A, b, d;
};
// DOP853's 8th-order method (Dormand and Prince 1980; Hairer, Norsett and Wanner, Solving
// Ordinary Differential Equations I, 2nd ed., sec. II.10 and its code DOP853) with the
// 5th-order embedding of its error estimator, d = b - e5. DOP853 itself combines that estimate
// with a 3rd-order one into a nonlinear one of order ~8 (err5^2 / sqrt(err5^2 + 0.01 err3^2));
// ARKODE controls the step by the linear embedding alone, so its steps are those of an error
// estimate of order 6 in h, more cautious than DOP853's (the tolerance factor is tuned for equal
// error: simulator.cpp, kCentredPolarLooseningDop853). ARKODE is given the 12 stages plus a 13th,
// the new solution itself (erk_integrator.cpp, custom_table: SUNDIALS 6.4.1 would otherwise reuse
// the 12th stage's right-hand side as the next step's first). No dense output of matching order:
// ARKODE interpolates its steps by cubic Hermite (below).
const ButcherTable& dormand_prince_8_5_table();

struct ErkSettings : ToleranceSettings {
  ErkTable table = ErkTable::dormand_prince_5_4;
};

// The one-step method for a loop that CVODE would integrate with `tolerances`: the same
// tolerances, the pair chosen for the simulators (kClosedLoopTable in erk_integrator.cpp).
ErkSettings erk_settings(const ToleranceSettings& tolerances);

class ErkIntegrator final : public Integrator {
 public:
  ErkIntegrator(OdeSystem& system, const ErkSettings& settings);
  ~ErkIntegrator() override;

  double last_step() const override;
  // The step the controller proposes next (ARKODE's current step after the last accepted one).
  double next_step() const;
  // The end of the method's last internal step (after a root return, beyond the root's s()).
  double current_time() const;
  void dense(double s, Eigen::Ref<math::Vector> out, int derivative = 0) const override;
  // DOP853 only (its steps are long enough for the cubic interpolant's error to show,
  // erk_integrator.cpp): the state at s by a step of the method from the last step's start.
  bool accurate_state(double s, Eigen::Ref<math::Vector> out) const override;
  const char* solver_name() const override { return "ARKODE"; }
  void begin_run() override { fresh_ = true; }

 private:
  Counters counters() const override;
  void restart(double s0, double initial_step) override;
  Advance advance(double s_limit, double& s_out) override;
  std::string flag_name(int flag) const override;
  void apply_tolerances(double rtol) override;

  void create(double s0);
  void* configured_memory(double s0, bool with_roots) const;
  void track_step_start(bool root);
  void restep_to_root(double& s_root);
  bool step_from_start(double s, _generic_N_Vector* into) const;

  ErkSettings settings_;
  void* mem_ = nullptr;
  // The state at a root (advance): the step from step_start_ to the root, taken by root_mem_
  // (no root functions, its own step controller) so that mem_'s steps stay those of the run
  // without it. pending_ is mem_'s (s, y) that its next step starts from.
  void* root_mem_ = nullptr;
  double step_start_s_ = 0, pending_s_ = 0;
  math::Vector step_start_y_, pending_y_, slope_, trial_;
  std::vector<double> g_;
  bool fresh_ = true;  // the next restart creates the solver anew (begin_run)
};

}  // namespace ptsim::simulation
