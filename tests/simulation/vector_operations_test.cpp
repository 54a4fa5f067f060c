// The solvers' compact vector operations (integrator.cpp, IntegratorSettings::
// compact_vector_operations) against NVECTOR_SERIAL's own, the second implementation: they are
// meant to be the same arithmetic in fewer calls, so every run must be the same bit for bit --
// steps, right-hand sides, settling time, max|u|, residual and every sample. Exact equality is
// the tolerance because any difference in a rounding would change the step sequence of CVODE's
// error control and show as a different run. The runs cover what the operations serve: CVODE
// Adams in the fixed frame under a matched disturbance (graded tolerances and the tail in closed
// form, BM_MatchedDisturbanceRun), in the rotating frame (nominal), fxt in the fixed frame, and a
// noisy run (ARKODE's one-step method on held noise, then CVODE).
#include <gtest/gtest.h>

#include "design/paper_example.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Vector;

ClosedLoopSpec oscillator_spec(control::ControllerKind kind) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.controller.kind = kind;
  spec.horizon = 1.5;
  spec.output.sample_period = 0.01;
  return spec;
}

void expect_same_run(const ClosedLoopSpec& spec, const Vector& x0, const char* name) {
  RunResult res[2];
  for (int compact = 0; compact < 2; ++compact) {
    ClosedLoopSpec s = spec;
    s.integrator.compact_vector_operations = compact == 1;
    res[compact] = Simulator(s).run(x0, 3);
  }
  const RunResult& serial = res[0];
  const RunResult& compact = res[1];
  SCOPED_TRACE(name);
  ASSERT_EQ(compact.status, serial.status);
  EXPECT_GT(serial.steps, 0);
  EXPECT_EQ(compact.steps, serial.steps);
  EXPECT_EQ(compact.rhs_evaluations, serial.rhs_evaluations);
  EXPECT_EQ(compact.reinitializations, serial.reinitializations);
  if (std::isnan(serial.settling_time))
    EXPECT_TRUE(std::isnan(compact.settling_time));
  else
    EXPECT_EQ(compact.settling_time, serial.settling_time);
  EXPECT_EQ(compact.max_abs_u, serial.max_abs_u);
  EXPECT_EQ(compact.final_residual, serial.final_residual);
  ASSERT_GT(serial.t.size(), 0);
  ASSERT_EQ(compact.x.cols(), serial.x.cols());
  EXPECT_TRUE((compact.x.array() == serial.x.array()).all());
  EXPECT_TRUE((compact.u.array() == serial.u.array()).all());
}

TEST(VectorOperations, RunsAreBitForBitThoseOfNvectorSerial) {
  Vector x0(2);
  x0 << 0.7, 0.0;
  {
    ClosedLoopSpec spec = oscillator_spec(control::ControllerKind::ct);
    spec.horizon = 2.0;
    spec.disturbance.matched = true;
    spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
    spec.disturbance.signal.amplitude = Vector::Constant(1, 1.0);
    spec.disturbance.signal.frequency = 5.0;
    expect_same_run(spec, x0, "ct under B sin 5t (fixed frame, graded, tail in closed form)");
  }
  expect_same_run(oscillator_spec(control::ControllerKind::ct), x0, "nominal ct (rotating frame)");
  {
    ClosedLoopSpec spec = oscillator_spec(control::ControllerKind::fxt);
    spec.integrator.frame = IntegrationFrame::fixed;
    Vector x1(2);
    x1 << 0.2, 0.0;
    expect_same_run(spec, x1, "nominal fxt (fixed frame)");
  }
  {
    ClosedLoopSpec spec = oscillator_spec(control::ControllerKind::ct);
    spec.noise.signal.kind = plant::SignalKind::random;
    spec.noise.signal.amplitude = Vector::Constant(2, 1e-6);
    spec.noise.signal.period = 0.01;
    expect_same_run(spec, x0, "ct under held noise 1e-6 (one-step method and CVODE)");
  }
}

}  // namespace
}  // namespace ptsim::simulation
