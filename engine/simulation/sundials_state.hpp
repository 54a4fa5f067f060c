#pragma once
// The SUNDIALS pieces both integrators share (integrator.hpp): the context, the state, scratch
// and tolerance vectors, the message of the last error, and the callbacks that forward to an
// OdeSystem. CVODE's and ARKODE's right-hand side, root and error-handler callbacks have the same
// signatures, so one set serves both. Internal to the simulation module.

#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>

#include <cstdlib>
#include <string>

#include "simulation/integrator.hpp"

namespace ptsim::simulation {

struct SundialsState {
  SUNContext ctx = nullptr;
  N_Vector y = nullptr, scratch = nullptr, atol = nullptr;
  std::string last_error;  // written by error_handler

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

  static int rhs(realtype s, N_Vector y, N_Vector dy, void* system) {
    return static_cast<OdeSystem*>(system)->rhs(s, N_VGetArrayPointer(y), N_VGetArrayPointer(dy));
  }
  static int roots(realtype s, N_Vector y, realtype* g, void* system) {
    return static_cast<OdeSystem*>(system)->roots(s, N_VGetArrayPointer(y), g);
  }
  static void error_handler(int, const char* module, const char* function, char* msg,
                            void* state) {
    static_cast<SundialsState*>(state)->last_error = std::string(module) + "/" + function + ": " + msg;
  }
};

}  // namespace ptsim::simulation
