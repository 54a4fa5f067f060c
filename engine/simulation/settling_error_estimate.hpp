#pragma once
// The per-run error estimate of the settling time (RunResult::settling_time_error_estimate): how
// far the reported t_s may lie from the settling time of the exact solution of the ideal pair,
// i.e. from T on a nominal run (Theorem thm:PT_hom_control).
//
//   estimate = kCompanionSafety |t_s - t_s'|            integration error of t
//            + settling_time_error_bound                 arrival extrapolation (simulator.hpp)
//            + settling_rate_error_integrated * T        the design's residual (certificate.hpp)
//
// t_s' is the settling time of a companion run of the same loop (same x0, seed, phases and
// events) with rtol and atol divided by kCompanionTighten (rtol floored at kMinCompanionRtol, the
// last tolerance at which CVODE still reaches it in double precision). With tolerance
// proportionality err(tol) ~ c tol^p, p > 1/2 (CVODE's local error control), the companion's
// error is at most 1/10 of the run's, so |t_s - t_s'| >= 0.9 |err|; kCompanionSafety = 2 covers
// that loss and the non-asymptotic scatter of err(tol) (measured in
// tests/simulation/settling_error_estimate_test.cpp). The rate error bounds the relative
// deviation of d||x||_d/dt from -1/T along the flow of the integrated matrices, so the exact
// settling time of those matrices lies within T (1 +- e) (certificate.hpp).
//
// Cost: one more run at the tighter tolerance (no samples kept): `ptsim run` takes 1.3x - 3.1x
// the CPU time without it (median 2.1x; README, "Accuracy of the settling time"). NaN when the run did not settle; +infinity when the
// companion run did not settle or failed (the integration error then is not known).

#include <memory>

#include "simulation/simulator.hpp"

namespace ptsim::simulation {

inline constexpr double kCompanionTighten = 100.0;
inline constexpr double kMinCompanionRtol = 1e-15;
inline constexpr double kCompanionSafety = 2.0;

// The companion's spec: tolerances tightened as above, no samples kept, no estimate of its own.
ClosedLoopSpec companion_spec(const ClosedLoopSpec& spec);

// The settling-rate error of the representation the simulator integrates (the xi coordinates of
// HomogeneousCoordinates; the certificate's settling_rate_error_integrated when present).
double integrated_settling_rate_error(const design::PrescribedTimeDesign& design);

// The estimate from the run, its companion and the rate error (formula above).
// design_error = settling-rate error times T (the bound of the exact settling time's distance
// from T).
double settling_time_error_estimate(const RunResult& run, const RunResult& companion,
                                    double design_error);

// A RunSimulator that runs `primary` and, when it settled, the companion, and fills in
// settling_time_error_estimate. make_simulator() returns one when integrator.error_estimate is on.
class EstimatingSimulator final : public RunSimulator {
 public:
  EstimatingSimulator(std::unique_ptr<RunSimulator> primary, std::unique_ptr<RunSimulator> companion,
                      double design_error);
  RunResult run(const Vector& x0, std::uint64_t seed) override;
  const ClosedLoopSpec& spec() const override { return primary_->spec(); }
  // Both runs poll it; a companion stopped makes the run interrupted (its estimate is not known).
  void set_stop(StopRequest stop) override;

 private:
  std::unique_ptr<RunSimulator> primary_, companion_;
  double design_error_;
};

}  // namespace ptsim::simulation
