// Fidelity of noisy runs of the delay-free simulator on the paper's oscillator against an
// independent reference: the run's held noise rebuilt from its seed and the same closed loop
// integrated in physical time in the plant's coordinates by BDF, fresh at every jump, at two
// tolerances whose spread bounds its error; tv after its freeze in closed form
// (noise_reference.hpp). The plant library: noise_fidelity_plants_test.cpp.
#include <gtest/gtest.h>

#include <string>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "noise_reference.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using testing::Agreement;
using testing::compare_with_reference;
using testing::describe;

ClosedLoopSpec noisy_oscillator(control::ControllerKind kind, double amplitude, double period) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.controller.kind = kind;
  spec.horizon = 2.0;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(2, amplitude);
  spec.noise.signal.period = period;
  // Samples on every jump and in the middle of every hold (x is continuous across a jump).
  spec.output.sample_period = 0.5 * period;
  spec.output.final_window = 0.5;
  return spec;
}

// The paper's noise (uniform 1e-2 held 0.01, scenarios/oscillator_noise_x0_0.2.yaml) and a
// smaller noise held longer (1e-3 held 0.02), on the paper's oscillator from x0 = (0.2, 0), over
// the horizon 2 T: the polar phase, the hand-over, and after T the measurement-centred physical
// phase. Tolerance 1e-7 ||x0||: the run's integration error is ~rtol per step relative to the
// state (rtol 1e-12, 4,000-16,000 steps: ~1e-8 ||x0||), and after T the loop contracts every
// difference towards the rest point of the held value, so errors do not pile up over the holds.
// Measured worst differences, in ||x0||: ct 2.2e-8 / 3.7e-9, fxt 1.3e-9 / 4.5e-9, lin 6.8e-10 /
// 1.3e-9 (paper's noise / the smaller one). The reference's own error (the spread of its two
// tolerances, measured <= 1.5e-9 ||x0||) must stay 10x below the tolerance.
// Smaller noise (1e-4 held 0.02) is the fast regime after T, where x_hat rests far below the
// noise: ct agrees there to 6.3e-10 ||x0|| (measured once), but the reference itself, in
// coordinates centred on x = 0, needs 534,000 steps (3 s) for ct and did not finish within 250 s
// for fxt, which is why it is not part of this test.
TEST(NoiseFidelity, DiscontinuousAndLinearLawsAgreeWithAPhysicalTimeReference) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  struct Case {
    double amplitude, period;
  };
  for (auto kind : {control::ControllerKind::ct, control::ControllerKind::fxt,
                    control::ControllerKind::lin}) {
    for (const Case& c : {Case{1e-2, 1e-2}, Case{1e-3, 2e-2}}) {
      const auto spec = noisy_oscillator(kind, c.amplitude, c.period);
      const Agreement a = compare_with_reference(spec, x0, 7);
      SCOPED_TRACE(control::to_string(kind) + " noise " + std::to_string(c.amplitude) + " held " +
                   std::to_string(c.period) + ": " + describe(a));
      ASSERT_TRUE(a.reference_ok);
      ASSERT_EQ(a.status, RunStatus::not_settled);
      EXPECT_LT(a.reference_spread, 1e-8 * x0.norm());
      EXPECT_LT(a.worst, 1e-7 * x0.norm());
    }
  }
}

// Held noise of amplitude 1e-4 (5e-4 ||x0||) and period 1e-4 under u_ct over the horizon 2 T:
// 20,000 held values, each a restart. With CVODE's Adams method every restart rebuilt the order
// from 1 (380,000-396,000 steps, the budget 2,000 + 20 per held value = 402,000 met with no
// margin; 200,000 before t = 0.82 before restarts kept the step size); the one-step method
// (ErkIntegrator, simulator.hpp "Phases") costs ~1 step per held value where the hold limits the
// step: measured 33,894 steps (1.7 per held value), worst difference 5.0e-11 from the reference
// (726,474 BDF steps, spread of its two tolerances 5.3e-10). Bounds: the budget of noisy runs
// (bench/README.md, "Noisy runs against the step budget"), and 2 steps per held value (+ 2,000 for the
// nominal part), which only a method that keeps no history across restarts meets; the trajectory
// is checked against the reference like the cases above.
TEST(NoiseFidelity, NoiseHeldForShortPeriodsStaysWithinTheBudgetAndAgreesWithTheReference) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  auto spec = noisy_oscillator(control::ControllerKind::ct, 1e-4, 1e-4);
  spec.output.sample_period = 1e-2;  // the reference stops at every jump anyway
  const double held_values = spec.horizon / spec.noise.signal.period;
  spec.integrator.max_steps = static_cast<long>(2000 + 20 * held_values);
  const Agreement a = compare_with_reference(spec, x0, 7);
  SCOPED_TRACE(describe(a));
  ASSERT_TRUE(a.reference_ok);
  ASSERT_EQ(a.status, RunStatus::not_settled);
  EXPECT_LE(a.run_steps, spec.integrator.max_steps);
  EXPECT_LT(a.run_steps, 2000 + 2 * held_values);
  EXPECT_LT(a.reference_spread, 1e-8 * x0.norm());
  EXPECT_LT(a.worst, 1e-7 * x0.norm());
}

// The time-varying baseline at its default freeze (1e-6 T before T) under the paper's noise
// (1e-2 held 1e-2) and under 1e-4 held 1e-4. Its gain grows like 1/(T - t) until the freeze,
// which amplifies every difference; hence the tolerance 1e-6 sup ||x||. After the freeze the
// engine solves the loop exactly per segment (the linear phase, one balanced matrix exponential
// per distinct segment length), the reference by the eigendecomposition of the frozen loop in
// long double (FrozenLoopSolution): different methods, different coordinates (the engine works in
// the eigenbasis of G_d, the reference in the plant's). Before the freeze the reference is the
// BDF integration above, fresh at every jump; the engine's there is exact per held value in
// s = -ln(1 - t/T) (simulator.cpp, tv_dilated_). Measured worst differences: 4.9e-12 and 3.6e-11
// sup ||x|| (paper's noise / 1e-4; 1.2e-10 and 1.1e-9 when the engine stepped in t), reference
// spreads 4.7e-12 and 2.2e-10 sup ||x||; before that, the step-by-step physical phase failed
// shortly after T (CVODE's corrector at t = 1.03 on the paper's noise) and this test froze the
// gain 1e-2 T before T. The step budget of a noisy run, 2,000 + 20 per held value, is the run's
// max_steps and is checked (measured 201 of 6,000 and 20,001 of 402,000: one per held value;
// 4,305 and 253,505 stepped in t).
TEST(NoiseFidelity, TimeVaryingBaselineAtItsDefaultFreezeAgreesWithAnIndependentReference) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  struct Case {
    double amplitude, period;
  };
  for (const Case& c : {Case{1e-2, 1e-2}, Case{1e-4, 1e-4}}) {
    auto spec = noisy_oscillator(control::ControllerKind::tv, c.amplitude, c.period);
    ASSERT_EQ(spec.controller.tv_freeze_fraction, 1e-6);
    const double held_values = spec.horizon / c.period;
    spec.integrator.max_steps = static_cast<long>(2000 + 20 * held_values);
    const Agreement a = compare_with_reference(spec, x0, 7);
    SCOPED_TRACE("noise " + std::to_string(c.amplitude) + " held " + std::to_string(c.period) +
                 ": " + describe(a));
    ASSERT_TRUE(a.reference_ok);
    ASSERT_EQ(a.status, RunStatus::not_settled);
    EXPECT_LT(a.reference_spread, 1e-7 * a.sup_x);
    EXPECT_LT(a.worst, 1e-6 * a.sup_x);
    EXPECT_LE(a.run_steps, 2000 + 20 * held_values);
  }
}

// The stiff plant (scenarios/plant_stiff.yaml: eigenvalues 0, -1, -1000) as shipped, with BDF
// configured, under held noise: the one-step methods of held noise replace the configured BDF
// where an explicit method's stability bound costs few steps (simulator.cpp,
// kExplicitStabilitySteps: spectral radius 1000 times the horizon 2 over 3.3, 606 steps). BDF
// restarted at order 1 after every jump: here 17,314 / 17,520 / 3,504 steps, over the budget in
// the first two; measured now 4,297 / 4,371 / 1,796. Checked against the BDF reference above
// (the plant's own coordinates, fresh at every jump, 100x tighter): the fidelity requirement's
// 1e-7 ||x0|| (issue 12 item 3), with the reference's spread 10x below it; measured 3.1e-8 /
// 2.2e-8 / 4.1e-9 ||x0|| (BDF before: 1.3e-8 / 1.0e-8 / 4.3e-9; at the run's own tolerance in
// the polar phase 1.24e-7 for ct, which this test rejects).
TEST(NoiseFidelity, StiffPlantWithBdfConfiguredMeetsTheBudgetAndAgreesWithTheReference) {
  Matrix A(3, 3), B(3, 1);
  A << 0, 1, 0, 0, -1, 1, 0, 0, -1000;
  B << 0, 0, 1000;
  Vector x0(3);
  x0 << 1, 0, 0;
  struct Case {
    control::ControllerKind kind;
    double amplitude, period;
  };
  for (const Case& c : {Case{control::ControllerKind::ct, 1e-3, 1e-2},
                        Case{control::ControllerKind::fxt, 1e-3, 1e-2},
                        Case{control::ControllerKind::pt, 1e-1, 1e-1}}) {
    ClosedLoopSpec spec;
    spec.design = design::design_prescribed_time(A, B, 1.0);
    spec.controller.kind = c.kind;
    spec.integrator.method = IntegrationMethod::bdf;
    spec.horizon = 2.0;
    spec.noise.signal.kind = plant::SignalKind::random;
    spec.noise.signal.amplitude = Vector::Constant(3, c.amplitude);
    spec.noise.signal.period = c.period;
    spec.output.sample_period = 0.5 * c.period;
    spec.output.final_window = 0.5;
    const double held_values = spec.horizon / c.period;
    const Agreement a = compare_with_reference(spec, x0, 1);
    SCOPED_TRACE(control::to_string(c.kind) + " noise " + std::to_string(c.amplitude) + " held " +
                 std::to_string(c.period) + ": " + describe(a));
    ASSERT_TRUE(a.reference_ok);
    ASSERT_EQ(a.status, RunStatus::not_settled);
    EXPECT_LE(a.run_steps, 2000 + 20 * held_values);
    EXPECT_LT(a.reference_spread, 1e-8 * x0.norm());
    EXPECT_LT(a.worst, 1e-7 * x0.norm());
  }
}

}  // namespace
}  // namespace ptsim::simulation
