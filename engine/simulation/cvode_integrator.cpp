#include "simulation/cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <stdexcept>

#include "simulation/simulator.hpp"
#include "simulation/sundials_state.hpp"

namespace ptsim::simulation {
namespace {

// Adams' order cap (CVODE's default 12). At rtol 1e-12 the closed loops' runs never go above
// order 9 (cap 9 and 12 give the same steps), and CVODE's Nordsieck predictor costs q(q+1)/2
// vector sums per step: cap 8 took the disturbed ct run from 1,713 to 1,670 steps and ~9 % less
// time, the fixed-frame nominal run 551 -> 638 steps at ~3 % less (bench_simulation.cpp,
// 2026-12-24); 7 costs more steps than it saves (2,128 and 856). In the fast regime of noisy runs
// (simulator.cpp) a restart at every jump keeps Adams at orders <= 6: caps 10 and 12 gave the same
// steps there (ct and fxt under noise 1e-6 held 1e-2, 16,308 / 23,574).
constexpr int kAdamsMaxOrder = 8;

}  // namespace

// One CVODE memory with its solvers: Adams-Moulton with fixed-point iteration, or BDF with a
// dense direct solver.
struct CvodeMemory {
  void* mem = nullptr;
  SUNMatrix J = nullptr;
  SUNLinearSolver LS = nullptr;
  SUNNonlinearSolver NLS = nullptr;

  CvodeMemory() = default;
  CvodeMemory(const CvodeMemory&) = delete;
  CvodeMemory& operator=(const CvodeMemory&) = delete;
  ~CvodeMemory() {
    if (mem) CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (NLS) SUNNonlinSolFree(NLS);
    if (J) SUNMatDestroy(J);
  }
};

struct CvodeIntegrator::Impl {
  CvodeMemory configured;
  std::unique_ptr<CvodeMemory> stiff;  // BDF, only with settings.stiff_alternative
  CvodeMemory* active = &configured;
  void* mem = nullptr;  // active->mem
  CvodeSettings settings;
  long retired_steps = 0, retired_rhs = 0;  // of stiff memories freed by use_stiff
};

void CvodeIntegrator::create(CvodeMemory& m, bool bdf, const CvodeSettings& settings) {
  const int n = system_.dimension();
  SundialsState& sun = *sun_;
  m.mem = CVodeCreate(bdf ? CV_BDF : CV_ADAMS, sun.ctx);
  if (!m.mem) throw std::runtime_error("CVODE: CVodeCreate failed");
  check(CVodeInit(m.mem, SundialsState::rhs, 0.0, sun.y), "CVodeInit");
  check(CVodeSetUserData(m.mem, &sun), "CVodeSetUserData");
  if (uses_weight_function_)
    check(CVodeWFtolerances(m.mem, SundialsState::error_weights), "CVodeWFtolerances");
  else
    check(CVodeSVtolerances(m.mem, settings.rtol, sun.atol), "CVodeSVtolerances");
  check(CVodeSetErrHandlerFn(m.mem, SundialsState::error_handler, &sun),
        "CVodeSetErrHandlerFn");
  // ptsim counts steps itself (IntegratorSettings::max_steps); in one-step mode this limit only
  // bounds the internal work of a single call.
  check(CVodeSetMaxNumSteps(m.mem, 100000), "CVodeSetMaxNumSteps");
  check(CVodeSetMaxHnilWarns(m.mem, -1), "CVodeSetMaxHnilWarns");
  // A restart that keeps the last step size (reset's initial_step) may meet a transient many
  // decades faster than the step (a jump of noise through the time-varying baseline's frozen gain
  // ~1e12): CVODE cuts h by 10 per failure after the third, so 7 failures (its default) give up
  // after ~4 decades. 30 allow ~27 decades. A run that succeeds with 7 is unchanged by this.
  check(CVodeSetMaxErrTestFails(m.mem, kMaxErrorTestFailures), "CVodeSetMaxErrTestFails");
  if (!bdf) check(CVodeSetMaxOrd(m.mem, kAdamsMaxOrder), "CVodeSetMaxOrd");
  if (settings.max_step > 0) check(CVodeSetMaxStep(m.mem, settings.max_step), "CVodeSetMaxStep");
  if (bdf) {
    m.J = SUNDenseMatrix(n, n, sun.ctx);
    m.LS = SUNLinSol_Dense(sun.y, m.J, sun.ctx);
    if (!m.J || !m.LS) throw std::runtime_error("CVODE: dense linear solver creation failed");
    check(CVodeSetLinearSolver(m.mem, m.LS, m.J), "CVodeSetLinearSolver");
  } else {
    // Adams with functional (fixed-point) iteration: the non-stiff pairing; CVODE's default
    // Newton iteration would need a linear solver.
    m.NLS = SUNNonlinSol_FixedPoint(sun.y, 0, sun.ctx);
    if (!m.NLS) throw std::runtime_error("CVODE: SUNNonlinSol_FixedPoint failed");
    check(CVodeSetNonlinearSolver(m.mem, m.NLS), "CVodeSetNonlinearSolver");
  }
  const int nr = system_.root_count();
  if (nr > 0) {
    check(CVodeRootInit(m.mem, nr, SundialsState::roots), "CVodeRootInit");
    std::vector<int> dirs = system_.root_directions();
    check(CVodeSetRootDirection(m.mem, dirs.data()), "CVodeSetRootDirection");
    check(CVodeSetNoInactiveRootWarn(m.mem), "CVodeSetNoInactiveRootWarn");
  }
}

CvodeIntegrator::CvodeIntegrator(OdeSystem& system, const CvodeSettings& settings)
    : Integrator(system, settings),
      impl_(std::make_unique<Impl>()),
      uses_weight_function_(settings.tolerances_between_steps || system.graded_tolerances()) {
  create(impl_->configured, settings.bdf, settings);
  impl_->settings = settings;
  impl_->mem = impl_->configured.mem;
}

// A fresh BDF memory at every switch: CVodeReInit of one that integrated an earlier run left
// something of that run in it (the runs of a sweep depended on the thread count: the fast-mode
// plant's CV_CONV_FAILURE moved between runs), and a run must depend on its own data only.
void CvodeIntegrator::use_stiff(bool on) {
  if (on && !can_use_stiff())
    throw std::logic_error("CvodeIntegrator: no stiff alternative was configured");
  if (on && impl_->active != impl_->stiff.get()) {
    if (impl_->stiff) {
      long steps = 0, rhs = 0;
      CVodeGetNumSteps(impl_->stiff->mem, &steps);
      CVodeGetNumRhsEvals(impl_->stiff->mem, &rhs);
      impl_->retired_steps += steps;
      impl_->retired_rhs += rhs;
    }
    impl_->stiff = std::make_unique<CvodeMemory>();
    create(*impl_->stiff, true, impl_->settings);
  }
  impl_->active = on ? impl_->stiff.get() : &impl_->configured;
  impl_->mem = impl_->active->mem;
}

bool CvodeIntegrator::stiff_active() const { return impl_->active == impl_->stiff.get(); }

bool CvodeIntegrator::can_use_stiff() const {
  return impl_->settings.stiff_alternative && !impl_->settings.bdf;
}

CvodeIntegrator::~CvodeIntegrator() = default;

void CvodeIntegrator::restart(double s0, double initial_step) {
  check(CVodeReInit(impl_->mem, s0, sun_->y), "CVodeReInit");
  // The optional input persists across re-initialisations: set it every time (0 = estimate).
  check(CVodeSetInitStep(impl_->mem, initial_step), "CVodeSetInitStep");
}

Integrator::Advance CvodeIntegrator::advance(double s_limit, double& s_out) {
  check(CVodeSetStopTime(impl_->mem, s_limit), "CVodeSetStopTime");
  realtype s_ret = s_out;
  Advance a;
  a.flag = CVode(impl_->mem, s_limit, sun_->y, &s_ret, CV_ONE_STEP);
  // CVODE's CV_TOO_CLOSE, as ARK_TOO_CLOSE in ErkIntegrator::advance (the reason in
  // integrator.hpp, advance()).
  if (a.flag == CV_TOO_CLOSE) {
    s_out = s_limit;
    a.flag = CV_TSTOP_RETURN;
    a.stop_time = true;
    return a;
  }
  if (a.flag < 0) return a;
  s_out = s_ret;
  a.stop_time = a.flag == CV_TSTOP_RETURN;
  a.root = a.flag == CV_ROOT_RETURN;
  if (a.root) check(CVodeGetRootInfo(impl_->mem, roots_found_.data()), "CVodeGetRootInfo");
  return a;
}

// Tolerances that change between steps, and graded tolerances (OdeSystem::tolerance_factors), are
// CVODE's error-weight function SundialsState::error_weights, which it calls before every step
// with the current state; sun_->rtol and sun_->atol hold the tolerances.
void CvodeIntegrator::apply_tolerances(double rtol) {
  sun_->rtol = rtol;
  if (uses_weight_function_) return;  // SundialsState::error_weights reads them from the next step
  for (const CvodeMemory* m : {&impl_->configured, impl_->stiff.get()})
    if (m) check(CVodeSVtolerances(m->mem, rtol, sun_->atol), "CVodeSVtolerances");
}

std::string CvodeIntegrator::flag_name(int flag) const {
  return SundialsState::take_name(CVodeGetReturnFlagName(flag));
}

void CvodeIntegrator::dense(double s, Eigen::Ref<math::Vector> out, int derivative) const {
  check(CVodeGetDky(impl_->mem, s, derivative, sun_->scratch), "CVodeGetDky");
  const double* data = N_VGetArrayPointer(sun_->scratch);
  for (int i = 0; i < out.size(); ++i) out[i] = data[i];
}

double CvodeIntegrator::last_step() const {
  realtype h = 0;
  CVodeGetLastStep(impl_->mem, &h);
  return h;
}

Integrator::Counters CvodeIntegrator::counters() const {
  Counters c;
  c.steps = impl_->retired_steps;
  c.rhs = impl_->retired_rhs;
  for (const CvodeMemory* m : {&impl_->configured, impl_->stiff.get()}) {
    if (!m) continue;
    long steps = 0, rhs = 0;
    CVodeGetNumSteps(m->mem, &steps);
    CVodeGetNumRhsEvals(m->mem, &rhs);
    c.steps += steps;
    c.rhs += rhs;
  }
  return c;
}

CvodeSettings cvode_settings(const IntegratorSettings& integrator, int dimension) {
  CvodeSettings settings;
  settings.bdf = integrator.method == IntegrationMethod::bdf;
  settings.rtol = integrator.rtol;
  settings.compact_vector_operations = integrator.compact_vector_operations;
  settings.atol.assign(static_cast<std::size_t>(dimension), integrator.atol);
  return settings;
}

}  // namespace ptsim::simulation
