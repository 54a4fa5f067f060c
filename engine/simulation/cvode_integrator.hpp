#pragma once
// The CVODE (SUNDIALS 6.4) implementation of the integrator interface (integrator.hpp): Adams-
// Moulton with fixed-point iteration for non-stiff loops, BDF with a dense direct solver for stiff
// ones. reset() is CVodeReInit: the multistep history is discarded (what a discontinuity
// requires), so a restart climbs back from order 1; dense output is CVodeGetDky.

#include <memory>

#include "simulation/integrator.hpp"

namespace ptsim::simulation {

struct CvodeSettings : ToleranceSettings {
  bool bdf = false;  // false: Adams-Moulton (non-stiff, orders 1-12); true: BDF with a dense solver
  // Whether set_tolerance_factor may change the tolerances between steps without a reset (the
  // error weights then come from SundialsState::error_weights, the same arithmetic as CVODE's own).
  bool tolerances_between_steps = false;
  // A second CVODE memory with BDF (for a configured Adams), which use_stiff selects: the polar
  // phase of runs under an unmatched disturbance (simulator.cpp, "Unmatched disturbances near
  // the origin").
  bool stiff_alternative = false;
};

struct CvodeMemory;

class CvodeIntegrator final : public Integrator {
 public:
  CvodeIntegrator(OdeSystem& system, const CvodeSettings& settings);
  ~CvodeIntegrator() override;

  double last_step() const override;
  void dense(double s, Eigen::Ref<math::Vector> out, int derivative = 0) const override;
  const char* solver_name() const override { return "CVODE"; }
  // The method of the next reset() on: BDF (can_use_stiff() required) or the configured one.
  // Counters cover both.
  void use_stiff(bool on);
  bool stiff_active() const;
  // Whether a BDF alternative exists (settings.stiff_alternative with a configured Adams).
  bool can_use_stiff() const;

 private:
  Counters counters() const override;
  void restart(double s0, double initial_step) override;
  Advance advance(double s_limit, double& s_out) override;
  std::string flag_name(int flag) const override;
  void apply_tolerances(double rtol) override;

  void create(CvodeMemory& memory, bool bdf, const CvodeSettings& settings);
  struct Impl;
  std::unique_ptr<Impl> impl_;
  // The error weights come from SundialsState::error_weights (tolerances_between_steps, or the
  // system grades its tolerances), not from CVODE's own function.
  bool uses_weight_function_;
};

// The CVODE settings of a closed-loop integration of `dimension` components from the spec's
// integrator block: its method, rtol, and its atol for every component (the simulators scale
// their states so that one absolute tolerance fits every component).
struct IntegratorSettings;
CvodeSettings cvode_settings(const IntegratorSettings& integrator, int dimension);

}  // namespace ptsim::simulation
