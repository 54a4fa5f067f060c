#pragma once
// The feedback gains of a design, for tests that build a law straight from a design (one helper
// for the control tests: the sanitizer suite's unity build joins their files).
#include "control/controller.hpp"
#include "design/prescribed_time_design.hpp"

namespace ptsim::control::testing {

inline FeedbackGains gains_of(const design::PrescribedTimeDesign& d) {
  return {d.K0, d.KT, d.PT, d.Gd, d.T};
}

}  // namespace ptsim::control::testing
