#include "simulation/cvode_integrator.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <sstream>
#include <stdexcept>

#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

constexpr int kMaxErrorTestFailures = 30;

// Setup calls must succeed; a failure there is a programming or configuration error.
void check(int flag, const char* call) {
  if (flag < 0)
    throw std::runtime_error(std::string("CVODE: ") + call + " failed: " +
                             CVodeGetReturnFlagName(flag));
}

int rhs_trampoline(realtype s, N_Vector y, N_Vector dy, void* user) {
  return static_cast<OdeSystem*>(user)->rhs(s, N_VGetArrayPointer(y), N_VGetArrayPointer(dy));
}

int root_trampoline(realtype s, N_Vector y, realtype* g, void* user) {
  return static_cast<OdeSystem*>(user)->roots(s, N_VGetArrayPointer(y), g);
}

void error_handler(int, const char* module, const char* function, char* msg, void* user) {
  auto* sink = static_cast<std::string*>(user);
  *sink = std::string(module) + "/" + function + ": " + msg;
}

}  // namespace

struct CvodeIntegrator::Impl {
  SUNContext ctx = nullptr;
  void* mem = nullptr;
  N_Vector y = nullptr, scratch = nullptr, atol = nullptr;
  SUNMatrix J = nullptr;
  SUNLinearSolver LS = nullptr;
  SUNNonlinearSolver NLS = nullptr;
  bool initialised = false;
  std::string last_error;

  ~Impl() {
    if (mem) CVodeFree(&mem);
    if (LS) SUNLinSolFree(LS);
    if (NLS) SUNNonlinSolFree(NLS);
    if (J) SUNMatDestroy(J);
    if (y) N_VDestroy(y);
    if (scratch) N_VDestroy(scratch);
    if (atol) N_VDestroy(atol);
    if (ctx) SUNContext_Free(&ctx);
  }
};

CvodeIntegrator::CvodeIntegrator(OdeSystem& system, const CvodeSettings& settings)
    : impl_(std::make_unique<Impl>()), system_(system) {
  const int n = system.dimension();
  if (static_cast<int>(settings.atol.size()) != n)
    throw std::invalid_argument("CvodeIntegrator: atol has the wrong size");
  check(SUNContext_Create(nullptr, &impl_->ctx), "SUNContext_Create");
  impl_->y = N_VNew_Serial(n, impl_->ctx);
  impl_->scratch = N_VNew_Serial(n, impl_->ctx);
  impl_->atol = N_VNew_Serial(n, impl_->ctx);
  if (!impl_->y || !impl_->scratch || !impl_->atol) throw std::runtime_error("CVODE: N_VNew_Serial failed");
  for (int i = 0; i < n; ++i) NV_Ith_S(impl_->atol, i) = settings.atol[i];
  impl_->mem = CVodeCreate(settings.bdf ? CV_BDF : CV_ADAMS, impl_->ctx);
  if (!impl_->mem) throw std::runtime_error("CVODE: CVodeCreate failed");
  N_VConst(0.0, impl_->y);
  check(CVodeInit(impl_->mem, rhs_trampoline, 0.0, impl_->y), "CVodeInit");
  check(CVodeSetUserData(impl_->mem, &system_), "CVodeSetUserData");
  check(CVodeSVtolerances(impl_->mem, settings.rtol, impl_->atol), "CVodeSVtolerances");
  check(CVodeSetErrHandlerFn(impl_->mem, error_handler, &impl_->last_error), "CVodeSetErrHandlerFn");
  // ptsim counts steps itself (IntegratorSettings::max_steps); in one-step mode this limit only
  // bounds the internal work of a single call.
  check(CVodeSetMaxNumSteps(impl_->mem, 100000), "CVodeSetMaxNumSteps");
  check(CVodeSetMaxHnilWarns(impl_->mem, -1), "CVodeSetMaxHnilWarns");
  // A restart that keeps the last step size (reset's initial_step) may meet a transient many
  // decades faster than the step (a jump of noise through the time-varying baseline's frozen gain
  // ~1e12): CVODE cuts h by 10 per failure after the third, so 7 failures (its default) give up
  // after ~4 decades. 30 allow ~27 decades. A run that succeeds with 7 is unchanged by this.
  check(CVodeSetMaxErrTestFails(impl_->mem, kMaxErrorTestFailures), "CVodeSetMaxErrTestFails");
  if (settings.max_step > 0) check(CVodeSetMaxStep(impl_->mem, settings.max_step), "CVodeSetMaxStep");
  if (settings.bdf) {
    impl_->J = SUNDenseMatrix(n, n, impl_->ctx);
    impl_->LS = SUNLinSol_Dense(impl_->y, impl_->J, impl_->ctx);
    if (!impl_->J || !impl_->LS) throw std::runtime_error("CVODE: dense linear solver creation failed");
    check(CVodeSetLinearSolver(impl_->mem, impl_->LS, impl_->J), "CVodeSetLinearSolver");
  } else {
    // Adams with functional (fixed-point) iteration: the non-stiff pairing; CVODE's default
    // Newton iteration would need a linear solver.
    impl_->NLS = SUNNonlinSol_FixedPoint(impl_->y, 0, impl_->ctx);
    if (!impl_->NLS) throw std::runtime_error("CVODE: SUNNonlinSol_FixedPoint failed");
    check(CVodeSetNonlinearSolver(impl_->mem, impl_->NLS), "CVodeSetNonlinearSolver");
  }
  const int nr = system.root_count();
  if (nr > 0) {
    check(CVodeRootInit(impl_->mem, nr, root_trampoline), "CVodeRootInit");
    std::vector<int> dirs = system.root_directions();
    check(CVodeSetRootDirection(impl_->mem, dirs.data()), "CVodeSetRootDirection");
    check(CVodeSetNoInactiveRootWarn(impl_->mem), "CVodeSetNoInactiveRootWarn");
  }
  roots_found_.assign(nr, 0);
  y_.resize(n);
}

CvodeIntegrator::~CvodeIntegrator() = default;

void CvodeIntegrator::reset(double s0, const Eigen::Ref<const math::Vector>& y0,
                            double initial_step) {
  // Statistics accumulate over re-initialisations (CVodeReInit zeroes CVODE's counters).
  steps_before_ = steps();
  rhs_before_ = rhs_evaluations();
  roots_before_ = root_evaluations();
  for (int i = 0; i < y0.size(); ++i) NV_Ith_S(impl_->y, i) = y0[i];
  check(CVodeReInit(impl_->mem, s0, impl_->y), "CVodeReInit");
  // The optional input persists across re-initialisations: set it every time (0 = estimate).
  check(CVodeSetInitStep(impl_->mem, initial_step > 0 ? initial_step : 0.0), "CVodeSetInitStep");
  s_ = s0;
  reached_limit_ = false;
  y_ = y0;
  failure_.clear();
}

CvodeIntegrator::Outcome CvodeIntegrator::step(double s_limit) {
  check(CVodeSetStopTime(impl_->mem, s_limit), "CVodeSetStopTime");
  realtype s_ret = s_;
  const int flag = CVode(impl_->mem, s_limit, impl_->y, &s_ret, CV_ONE_STEP);
  if (flag < 0) {
    failure_ = std::string(CVodeGetReturnFlagName(flag)) + ": " + impl_->last_error;
    return Outcome::failure;
  }
  s_ = s_ret;
  reached_limit_ = flag == CV_TSTOP_RETURN || s_ret == s_limit;
  const double* data = N_VGetArrayPointer(impl_->y);
  for (int i = 0; i < y_.size(); ++i) y_[i] = data[i];
  if (flag == CV_ROOT_RETURN) {
    check(CVodeGetRootInfo(impl_->mem, roots_found_.data()), "CVodeGetRootInfo");
    return Outcome::root;
  }
  return Outcome::step;
}

void CvodeIntegrator::dense(double s, Eigen::Ref<math::Vector> out, int derivative) const {
  check(CVodeGetDky(impl_->mem, s, derivative, impl_->scratch), "CVodeGetDky");
  const double* data = N_VGetArrayPointer(impl_->scratch);
  for (int i = 0; i < out.size(); ++i) out[i] = data[i];
}

double CvodeIntegrator::last_step() const {
  realtype h = 0;
  CVodeGetLastStep(impl_->mem, &h);
  return h;
}

long CvodeIntegrator::steps() const {
  long v = 0;
  CVodeGetNumSteps(impl_->mem, &v);
  return steps_before_ + v;
}
long CvodeIntegrator::rhs_evaluations() const {
  long v = 0;
  CVodeGetNumRhsEvals(impl_->mem, &v);
  return rhs_before_ + v;
}
long CvodeIntegrator::root_evaluations() const {
  long v = 0;
  CVodeGetNumGEvals(impl_->mem, &v);
  return roots_before_ + v;
}

CvodeSettings cvode_settings(const IntegratorSettings& integrator, int dimension) {
  CvodeSettings settings;
  settings.bdf = integrator.method == IntegrationMethod::bdf;
  settings.rtol = integrator.rtol;
  settings.atol.assign(static_cast<std::size_t>(dimension), integrator.atol);
  return settings;
}

std::string failure_text(const CvodeIntegrator& integrator, double t) {
  std::ostringstream msg;
  msg << "CVODE failed at t = " << t << ": " << integrator.failure_message();
  return msg.str();
}

std::string step_limit_text(long max_steps, double t) {
  std::ostringstream msg;
  msg << "max_steps (" << max_steps << ") reached at t = " << t;
  return msg.str();
}

}  // namespace ptsim::simulation
