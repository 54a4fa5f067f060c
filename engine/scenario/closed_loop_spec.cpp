#include "scenario/closed_loop_spec.hpp"

#include <sstream>
#include <stdexcept>

#include "simulation/homogeneous_coordinates.hpp"

namespace ptsim::scenario {

namespace {

std::string format_number(double x) {
  std::ostringstream o;
  o.precision(6);
  o << x;
  return o.str();
}

// max |A_ij| * T above which a failing design is blamed on the plant's time scale: the paper's
// examples have 1; a plant with an eigenvalue 7000 / T already defeats the SDP (measured).
constexpr double kLargeTimeScaleRatio = 1e3;

}  // namespace

std::string initial_norm_problem(double norm) {
  if (norm >= kMinInitialNorm && norm <= kMaxInitialNorm) return "";
  return "expected ||x0|| in [" + format_number(kMinInitialNorm) + ", " +
         format_number(kMaxInitialNorm) + "] (the supported range of initial states), got " +
         format_number(norm);
}

simulation::ClosedLoopSpec loop_settings(const Scenario& s) {
  simulation::ClosedLoopSpec spec;
  spec.controller = s.controller;
  spec.disturbance = s.disturbance;
  spec.noise = s.noise;
  spec.integrator = s.integrator;
  spec.output = s.output;
  spec.delay = s.delay;
  spec.sampling = s.sampling;
  spec.horizon = s.horizon;
  return spec;
}

simulation::PlantShape plant_shape(const Scenario& s) { return {s.T, s.A.rows(), s.B.cols()}; }

simulation::ClosedLoopSpec closed_loop_spec(const Scenario& s) {
  simulation::ClosedLoopSpec spec = loop_settings(s);
  const std::string where = s.source_path.empty() ? std::string("scenario") : s.source_path;
  // The settings before the design: T out of range would give a design that looks valid.
  try {
    simulation::validate_settings(spec, plant_shape(s));
  } catch (const simulation::SpecError& e) {
    throw math::InputError(where + ": " + e.what());
  }
  for (std::size_t i = 0; i < s.initial_states.size(); ++i)
    if (const std::string p = initial_norm_problem(s.initial_states[i].stableNorm()); !p.empty())
      throw math::InputError(where + ": initial_states[" + std::to_string(i) + "]: " + p);
  // A design that fails on a plant whose A acts far faster than T: say so, since the design's
  // own message (a rank found under a tolerance, an SDP without solution) names a symptom.
  const double time_scale_ratio = s.A.size() > 0 ? s.A.cwiseAbs().maxCoeff() * s.T : 0.0;
  const std::string cause =
      time_scale_ratio > kLargeTimeScaleRatio
          ? " (the likely cause: max |A_ij| * T = " + format_number(time_scale_ratio) +
                ", A acts on time scales far shorter than T, beyond the precision of the "
                "design's rank test and SDP; rescale the plant or choose a shorter T)"
          : "";
  try {
    spec.design = s.gains ? design::complete_design(s.A, s.B, s.T, s.gains->K0, s.gains->Gd,
                                                    s.gains->X, s.gains->K)
                          : design::design_prescribed_time(s.A, s.B, s.T);
  } catch (const math::InputError& e) {
    throw math::InputError(where + ": design: " + e.what() + cause);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(where + ": design: " + e.what() + cause);
  }
  // The certificate also covers the coordinates the simulators integrate in (as ptsim design's;
  // the continuous, delayed and sampled loops all evaluate the feedback in xi):
  // a design whose simulator representation misses the settling rate, or that the simulator's
  // coordinates reject, is refused here, before any run.
  std::string rejection;
  simulation::HomogeneousCoordinates::certify_integrated(spec.design, rejection);
  if (!spec.design.certificate.valid()) {
    std::ostringstream msg;
    msg << where << ": design: the " << (s.gains ? "given gains fail" : "computed design fails")
        << " the certificate of Theorem 1: " << design::failure_summary(spec.design.certificate);
    if (!rejection.empty()) msg << "; the simulator rejects it: " << rejection;
    msg << cause;
    // Gains from the file are bad input; a design computed from an admissible (A, B, T) that
    // fails its certificate is a failure of the computation (exit 1, as `ptsim design`).
    if (s.gains) throw math::InputError(msg.str());
    throw std::runtime_error(msg.str());
  }
  const std::string cancellation = linear_cancellation_problem(spec.design);
  if (!cancellation.empty()) throw math::InputError(where + ": plant.A, T: " + cancellation);
  return spec;
}

std::string linear_cancellation_problem(const design::PrescribedTimeDesign& design) {
  const double cancellation =
      simulation::HomogeneousCoordinates::from_design(design).linear_cancellation;
  if (cancellation <= kMaxLinearCancellation) return "";
  return "the feedback's term K0 x cancels the part of A that is not homogeneous (eq. hom_A0), "
         "T ||B K0|| = " + format_number(cancellation) +
         " in the simulator's coordinates; expected at most " +
         format_number(kMaxLinearCancellation) +
         " (the supported range of A against T: beyond it the cancellation's rounding exceeds the "
         "settling time's error estimate); choose a shorter T or rescale the plant's time";
}

}  // namespace ptsim::scenario
