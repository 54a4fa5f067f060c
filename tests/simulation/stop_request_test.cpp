// RunSimulator::set_stop (simulator.hpp): a stop request ends a run in every phase family with
// status interrupted, and what the run recorded is a prefix of the uninterrupted run's. The
// independent check is the uninterrupted run itself: its samples up to the stop, bitwise. A
// request that never fires changes nothing (bitwise), and the simulator's next run after an
// interrupted one is the uninterrupted run again (nothing of the cut run is left behind).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <string>

#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

const std::string kOscillator =
    "plant:\n  A: [[0, 1], [-1, 0]]\n  B: [[0], [1]]\nT: 1.0\n"
    "design:\n  K0: [[1, 0]]\n  Gd: [[2, 0], [0, 1]]\n  X: [[1, -2], [-2, 5.5]]\n"
    "  K: [[-5.5, -3]]\ninitial_states:\n  - [0.2, 0]\noutput: {sample_period: 0.001}\n"
    "seed: 1\n";
const std::string kHeldNoise = "noise: {kind: random, amplitude: 0.001, period: 0.01}\n";

ClosedLoopSpec spec_of(const std::string& extra, bool error_estimate = false) {
  const std::string text = kOscillator + extra + "integrator: {error_estimate: " +
                           (error_estimate ? "true" : "false") + "}\n";
  return scenario::closed_loop_spec(scenario::load_scenario_text(text, "inline.yaml"));
}

bool same_bits(const Eigen::Ref<const Matrix>& a, const Eigen::Ref<const Matrix>& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * a.size()) == 0;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The t of "... interrupted at t = <t>" (printed to 6 significant digits).
double stop_time(const std::string& message) {
  const auto pos = message.rfind("interrupted at t = ");
  if (pos == std::string::npos) return std::nan("");
  return std::strtod(message.c_str() + pos + 19, nullptr);
}

// Runs the spec's first x0 three ways (no request; a request counting its polls and never
// firing; one firing at the given fraction of those polls) and checks the cut run against the
// whole one.
void expect_prefix(const std::string& extra, double fraction = 0.5) {
  SCOPED_TRACE(extra);
  const ClosedLoopSpec spec = spec_of(extra);
  auto sim = make_simulator(spec);
  const Vector x0 = (Vector(2) << 0.2, 0).finished();
  const RunResult whole = sim->run(x0, 7);
  ASSERT_TRUE(reached_horizon(whole.status)) << whole.message;

  long polls = 0;
  sim->set_stop([&polls] {
    ++polls;
    return false;
  });
  const RunResult counted = sim->run(x0, 7);
  EXPECT_EQ(counted.status, whole.status);
  EXPECT_TRUE(same_bits(counted.x, whole.x)) << "a request that never fires changed the run";
  EXPECT_TRUE(same_bits(counted.settling_time, whole.settling_time));
  EXPECT_EQ(counted.steps, whole.steps);
  EXPECT_EQ(counted.rhs_evaluations, whole.rhs_evaluations);
  // Polled at least every few accepted steps or sub-steps (kStopPollSubsteps, kStopPollInstants).
  ASSERT_GE(polls, 4);

  const long fire_at = static_cast<long>(fraction * static_cast<double>(polls));
  long seen = 0;
  sim->set_stop([&seen, fire_at] { return ++seen > fire_at; });
  const RunResult cut = sim->run(x0, 7);
  ASSERT_EQ(cut.status, RunStatus::interrupted) << cut.message;
  // One poll sees the request; the delayed loop's plant and predictor loop poll once each.
  EXPECT_GE(seen, fire_at + 1);
  EXPECT_LE(seen, fire_at + 2) << "the run went on polling after the request fired";
  const double t_stop = stop_time(cut.message);
  ASSERT_TRUE(std::isfinite(t_stop)) << cut.message;
  EXPECT_GT(t_stop, 0.0);
  EXPECT_LT(t_stop, spec.horizon);
  const Eigen::Index K = cut.t.size();
  ASSERT_GT(K, 0);
  ASSERT_LT(K, whole.t.size());
  // The samples reached are the whole run's, bitwise; they end at the stop: the last one at or
  // before t_stop, the whole run's next one after it (6 digits of t in the message: 1e-5).
  EXPECT_TRUE(same_bits(cut.t, whole.t.head(K)));
  EXPECT_TRUE(same_bits(cut.x, whole.x.leftCols(K)));
  EXPECT_TRUE(same_bits(cut.x_measured, whole.x_measured.leftCols(K)));
  EXPECT_TRUE(same_bits(cut.u, whole.u.leftCols(K)));
  EXPECT_TRUE(same_bits(cut.r, whole.r.head(K)));
  EXPECT_LE(cut.t[K - 1], t_stop * (1 + 1e-5));
  EXPECT_GT(whole.t[K], t_stop * (1 - 1e-5));
  EXPECT_LE(cut.steps, whole.steps);
  EXPECT_LE(cut.max_abs_u, whole.max_abs_u);

  sim->set_stop({});
  const RunResult again = sim->run(x0, 7);
  EXPECT_TRUE(same_bits(again.x, whole.x)) << "the interrupted run left state behind";
  EXPECT_TRUE(same_bits(again.settling_time, whole.settling_time));
  EXPECT_EQ(again.steps, whole.steps);
}

// The polar phase: u_ct without noise (arrival at t = 1, then the origin), nominal and under a
// matched sinusoid (530 steps; stopped at t = 0.997).
TEST(StopRequest, PolarPhase) {
  expect_prefix("controller: {kind: ct}\nhorizon: 1.5\n", 0.25);  // 5 steps in the rotating frame
  expect_prefix("controller: {kind: ct}\nhorizon: 1.5\n"
                "disturbance: {kind: sinusoid, amplitude: 0.01, frequency: 3}\n");
}

// The physical phase: u_ct under held noise hands over to physical time near T; the stop at 0.9
// of the polls is there (t = 1.34).
TEST(StopRequest, PhysicalPhase) {
  expect_prefix("controller: {kind: ct}\nhorizon: 1.5\n" + kHeldNoise, 0.9);
}

// The linear phase (lin under held noise: the exact propagator from t = 0, sub-steps polled).
TEST(StopRequest, LinearPhase) { expect_prefix("controller: {kind: lin}\nhorizon: 1.5\n" + kHeldNoise); }

// The time-varying baseline before its freeze under held noise (exact in s), then linear.
TEST(StopRequest, TimeVaryingPhase) {
  expect_prefix("controller: {kind: tv}\nhorizon: 1.5\n" + kHeldNoise, 0.3);
}

// The delayed loop (tau = 0.5): the predictor loop and the plant's closed form, and the plant by
// CVODE under a disturbance.
TEST(StopRequest, DelayedLoop) {
  expect_prefix("controller: {kind: ct}\ndelay: {tau: 0.5}\nhorizon: 2.0\n");
  expect_prefix("controller: {kind: ct}\ndelay: {tau: 0.5}\nhorizon: 2.0\n"
                "disturbance: {kind: sinusoid, amplitude: 0.01, frequency: 3}\n");
}

// The sampled loop: exact holds (polled per kStopPollInstants instants) and CVODE holds under a
// disturbance.
TEST(StopRequest, SampledLoop) {
  expect_prefix("controller: {kind: ct}\nsampling: {scheme: explicit, period: 0.001}\nhorizon: 1.5\n");
  expect_prefix("controller: {kind: ct}\nsampling: {scheme: consistent, period: 0.01}\nhorizon: 1.5\n"
                "disturbance: {kind: sinusoid, amplitude: 0.01, frequency: 3}\n");
}

// With the error estimate the companion run polls too: stopped there, the run (complete) is
// interrupted, since its estimate is not known; its samples are the whole run's.
TEST(StopRequest, CompanionRunOfTheEstimate) {
  const ClosedLoopSpec spec = spec_of("controller: {kind: ct}\nhorizon: 1.5\n", true);
  auto sim = make_simulator(spec);
  const Vector x0 = (Vector(2) << 0.2, 0).finished();
  const RunResult whole = sim->run(x0, 7);
  ASSERT_EQ(whole.status, RunStatus::settled);
  ASSERT_TRUE(std::isfinite(whole.settling_time_error_estimate));
  auto primary = make_simulator(spec_of("controller: {kind: ct}\nhorizon: 1.5\n", false));
  long primary_polls = 0, polls = 0;
  primary->set_stop([&] { return ++primary_polls < 0; });
  primary->run(x0, 7);
  sim->set_stop([&] { return ++polls < 0; });
  sim->run(x0, 7);
  ASSERT_GT(polls, primary_polls + 2);  // the companion polled
  long seen = 0;
  const long fire_at = (primary_polls + polls) / 2;
  sim->set_stop([&] { return ++seen > fire_at; });
  const RunResult cut = sim->run(x0, 7);
  EXPECT_EQ(cut.status, RunStatus::interrupted);
  EXPECT_NE(cut.message.find("companion run of the error estimate interrupted at t = "),
            std::string::npos)
      << cut.message;
  EXPECT_TRUE(same_bits(cut.x, whole.x));
}

}  // namespace
}  // namespace ptsim::simulation
