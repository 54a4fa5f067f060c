#pragma once
// The SUNDIALS pieces both integrators share (integrator.hpp): the context, the state, scratch
// and tolerance vectors, the message of the last error, and the callbacks that forward to an
// OdeSystem. CVODE's and ARKODE's right-hand side, root, error-weight and error-handler callbacks
// have the same signatures, so one set serves both; their user data is this state. Internal to
// the simulation module.

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <cmath>
#include <cstdlib>
#include <string>

#include "simulation/integrator.hpp"

namespace ptsim::simulation {

// Error-test failures allowed in one step, for both methods: a restart that keeps the last step
// size may meet a transient many decades faster than the step (each method's file says how many
// decades 30 failures cover).
constexpr int kMaxErrorTestFailures = 30;

struct SundialsState {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr, scratch = nullptr, atol = nullptr;
  std::string last_error;  // written by error_handler
  // The callbacks' user data is this state: the system they forward to, and the tolerances of
  // error_weights() (rtol here, atol in `atol`).
  OdeSystem* system = nullptr;
  double rtol = 0;

  SundialsState() = default;
  SundialsState(const SundialsState&) = delete;
  SundialsState& operator=(const SundialsState&) = delete;
  ~SundialsState() {
    if (y) N_VDestroy(y);
    if (scratch) N_VDestroy(scratch);
    if (atol) N_VDestroy(atol);
    if (ctx) SUNContext_Free(&ctx);
  }

  // The solvers' *GetReturnFlagName allocate the name they return; this copies and frees it.
  static std::string take_name(char* name) {
    std::string copy = name ? name : "unknown flag";
    free(name);
    return copy;
  }

  static int rhs(realtype s, N_Vector y, N_Vector dy, void* state) {
    return static_cast<SundialsState*>(state)->system->rhs(s, N_VGetArrayPointer(y),
                                                           N_VGetArrayPointer(dy));
  }
  static int roots(realtype s, N_Vector y, realtype* g, void* state) {
    return static_cast<SundialsState*>(state)->system->roots(s, N_VGetArrayPointer(y), g);
  }
  // CVODE's error weights from the current rtol and atol, for tolerances that change between
  // steps or are graded by the state: component i's weight 1 / (f_i(y) (rtol |y_i| + atol_i)),
  // f_i = OdeSystem::tolerance_factors where the system grades its tolerances, else 1 (then the
  // same arithmetic as CVODE's own, cvEwtSetSV: N_VAbs, N_VLinearSum(rtol, |y|, 1, atol),
  // N_VInv). CVodeSVtolerances after the first step leaves CVODE's weight function without its
  // data (SUNDIALS 6 sets it at the first step after a (re)init only), so an integrator with
  // changing tolerances gives this function instead (CVodeWFtolerances), which reads them here.
  static int error_weights(N_Vector y, N_Vector ewt, void* data) {
    const SundialsState& state = *static_cast<SundialsState*>(data);
    const double* v = N_VGetArrayPointer(y);
    const double* atol = N_VGetArrayPointer(state.atol);
    double* w = N_VGetArrayPointer(ewt);
    const sunindextype n = N_VGetLength(y);
    const bool graded = state.system->graded_tolerances();
    if (graded) state.system->tolerance_factors(v, w);
    for (sunindextype i = 0; i < n; ++i) {
      const double tolerance = state.rtol * std::abs(v[i]) + atol[i];
      const double graded_tolerance = graded ? w[i] * tolerance : tolerance;
      if (!(graded_tolerance > 0)) return -1;
      w[i] = 1.0 / graded_tolerance;
    }
    return 0;
  }
  static void error_handler(int, const char* module, const char* function, char* msg,
                            void* state) {
    static_cast<SundialsState*>(state)->last_error = std::string(module) + "/" + function + ": " + msg;
  }
};

}  // namespace ptsim::simulation
