#include "simulation/erk_integrator.hpp"

#include <arkode/arkode_erkstep.h>

#include <stdexcept>

#include "simulation/sundials_state.hpp"

namespace ptsim::simulation {
namespace {

// kMaxErrorTestFailures (sundials_state.hpp): ARKODE cuts h by at least 0.3 per failure (its
// etamxf), so 30 failures allow ~15 decades.
constexpr int kDenseDegree = 3;

ARKODE_ERKTableID table_id(ErkTable table) {
  switch (table) {
    case ErkTable::verner_6_5: return ARKODE_VERNER_8_5_6;
    case ErkTable::fehlberg_8_7: return ARKODE_FEHLBERG_13_7_8;
    case ErkTable::dormand_prince_5_4: return ARKODE_DORMAND_PRINCE_7_4_5;
  }
  return ARKODE_VERNER_8_5_6;
}

// The pair of the closed loops, chosen by measurement at rtol 1e-12 (README, "Phases"): the
// noise-fidelity reference (tests/simulation/noise_fidelity_test.cpp, u_ct under the paper's
// noise) agrees to 1.9e-11 ||x0|| with Dormand-Prince 5(4), but only to 9.8e-7 with Verner 6(5)
// and 3.3e-7 with Fehlberg 8(7) (tolerance 1e-7; likely cause, not traced: events restart from
// ARKODE's Hermite interpolant, of degree <= 5, which matches the order of the 5(4) pair but not
// the longer steps of the higher orders). Where the hold limits the step all three cost 1-2.6
// steps per held value; Verner 6(5) is never cheaper than Dormand-Prince, Fehlberg 8(7) is
// 1.8-2.3 times cheaper at holds >= 1e-2 T (bench_noise.cpp).
constexpr ErkTable kClosedLoopTable = ErkTable::dormand_prince_5_4;

}  // namespace

ErkSettings erk_settings(const ToleranceSettings& tolerances) {
  ErkSettings settings;
  static_cast<ToleranceSettings&>(settings) = tolerances;
  settings.table = kClosedLoopTable;
  return settings;
}

ErkIntegrator::ErkIntegrator(OdeSystem& system, const ErkSettings& settings)
    : Integrator(system, settings), settings_(settings) {
  create(0.0);
}

// A new ARKODE memory at s0 from the state vector, configured from settings_.
void ErkIntegrator::create(double s0) {
  if (mem_) ERKStepFree(&mem_);
  SundialsState& sun = *sun_;
  mem_ = ERKStepCreate(SundialsState::rhs, s0, sun.y, sun.ctx);
  if (!mem_) throw std::runtime_error("ARKODE: ERKStepCreate failed");
  const ErkSettings& settings = settings_;
  check(ERKStepSetUserData(mem_, &sun), "ERKStepSetUserData");
  if (system_.graded_tolerances())
    throw std::logic_error("ErkIntegrator: graded tolerances are CVODE's only");
  check(ERKStepSVtolerances(mem_, settings.rtol, sun.atol), "ERKStepSVtolerances");
  check(ERKStepSetErrHandlerFn(mem_, SundialsState::error_handler, &sun), "ERKStepSetErrHandlerFn");
  check(ERKStepSetTableNum(mem_, table_id(settings.table)), "ERKStepSetTableNum");
  // Cubic Hermite dense output: built from y and f at the ends of the step only. Degrees 4 and 5
  // evaluate f at interior points whenever the interpolant is evaluated, i.e. the loop's
  // right-hand side (and the controller's warm start) would run for every sample, and a run with
  // samples would no longer be bitwise the run without.
  check(ERKStepSetInterpolantDegree(mem_, kDenseDegree), "ERKStepSetInterpolantDegree");
  // ptsim counts steps itself; in one-step mode this limit only bounds one call's internal work.
  check(ERKStepSetMaxNumSteps(mem_, 100000), "ERKStepSetMaxNumSteps");
  check(ERKStepSetMaxHnilWarns(mem_, -1), "ERKStepSetMaxHnilWarns");
  check(ERKStepSetMaxErrTestFails(mem_, kMaxErrorTestFailures), "ERKStepSetMaxErrTestFails");
  if (settings.max_step > 0) check(ERKStepSetMaxStep(mem_, settings.max_step), "ERKStepSetMaxStep");
  const int nr = system_.root_count();
  if (nr > 0) {
    check(ERKStepRootInit(mem_, nr, SundialsState::roots), "ERKStepRootInit");
    std::vector<int> dirs = system_.root_directions();
    check(ERKStepSetRootDirection(mem_, dirs.data()), "ERKStepSetRootDirection");
    check(ERKStepSetNoInactiveRootWarn(mem_), "ERKStepSetNoInactiveRootWarn");
  }
}

ErkIntegrator::~ErkIntegrator() {
  if (mem_) ERKStepFree(&mem_);
}

// A restart that keeps the step (initial_step > 0) is ERKStepReset: the step-size controller's
// error history carries over. A fresh start builds a new ARKODE memory: ERKStepReInit leaves
// some of the controller's state of the previous integration in place (measured: runs of a
// sweep then depended on the runs before them on the same thread), and a run must depend only on
// its spec, x0 and seed.
void ErkIntegrator::restart(double s0, double initial_step) {
  // ERKStepReset keeps the step controller's error history: within a run that is the point of a
  // restart at a jump; across runs it would make a run depend on the one before.
  if (initial_step > 0 && !fresh_)
    check(ERKStepReset(mem_, s0, sun_->y), "ERKStepReset");
  else
    create(s0);
  fresh_ = false;
  check(ERKStepSetInitStep(mem_, initial_step), "ERKStepSetInitStep");
}

Integrator::Advance ErkIntegrator::advance(double s_limit, double& s_out) {
  check(ERKStepSetStopTime(mem_, s_limit), "ERKStepSetStopTime");
  realtype s_ret = s_out;
  Advance a;
  a.flag = ERKStepEvolve(mem_, s_limit, sun_->y, &s_ret, ARK_ONE_STEP);
  if (a.flag < 0) return a;
  s_out = s_ret;
  a.stop_time = a.flag == ARK_TSTOP_RETURN;
  a.root = a.flag == ARK_ROOT_RETURN;
  if (a.root) check(ERKStepGetRootInfo(mem_, roots_found_.data()), "ERKStepGetRootInfo");
  return a;
}

// create() reads settings_.rtol and sun_->atol: a fresh memory keeps the scaled tolerances.
void ErkIntegrator::apply_tolerances(double rtol) {
  settings_.rtol = rtol;
  check(ERKStepSVtolerances(mem_, rtol, sun_->atol), "ERKStepSVtolerances");
}

std::string ErkIntegrator::flag_name(int flag) const {
  return SundialsState::take_name(ERKStepGetReturnFlagName(flag));
}

double ErkIntegrator::current_time() const {
  realtype t = 0;
  check(ERKStepGetCurrentTime(mem_, &t), "ERKStepGetCurrentTime");
  return t;
}

void ErkIntegrator::dense(double s, Eigen::Ref<math::Vector> out, int derivative) const {
  check(ERKStepGetDky(mem_, s, derivative, sun_->scratch), "ERKStepGetDky");
  const double* data = N_VGetArrayPointer(sun_->scratch);
  for (int i = 0; i < out.size(); ++i) out[i] = data[i];
}

double ErkIntegrator::last_step() const {
  realtype h = 0;
  ERKStepGetLastStep(mem_, &h);
  return h;
}

Integrator::Counters ErkIntegrator::counters() const {
  Counters c;
  ERKStepGetNumSteps(mem_, &c.steps);
  ERKStepGetNumRhsEvals(mem_, &c.rhs);
  return c;
}

}  // namespace ptsim::simulation
