// Fidelity of noisy runs on the plant library (scenarios/plant_*.yaml) against the independent
// reference of noise_reference.hpp (issue 12, item 3): the run's held noise rebuilt from its seed
// and the same closed loop integrated in physical time in the plant's coordinates by BDF, fresh
// at every jump, at two tolerances whose spread bounds its error; tv after its freeze in closed
// form. The oscillator's cases: noise_fidelity_test.cpp.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <initializer_list>
#include <map>
#include <string>
#include <vector>

#include "noise_reference.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"
#include "simulation/seeds.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using testing::Agreement;
using testing::compare_with_reference;
using testing::describe;

struct Plant {
  ClosedLoopSpec spec;  // the scenario's design and integrator settings
  Vector x0;            // the scenario's initial state
};

// The plant's scenario with the engine's design (closed_loop_spec), designed once per plant.
const Plant& library_plant(const std::string& name) {
  static std::map<std::string, Plant> plants;
  auto it = plants.find(name);
  if (it == plants.end()) {
    const auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) + "/scenarios/plant_" +
                                                name + ".yaml");
    it = plants.emplace(name, Plant{scenario::closed_loop_spec(s), s.initial_states.front()}).first;
  }
  return it->second;
}

// The plant's scenario at prescribed time T instead of its own (designed anew).
Plant library_plant_at(const std::string& name, double T) {
  auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) + "/scenarios/plant_" +
                                        name + ".yaml");
  s.T = T;
  return Plant{scenario::closed_loop_spec(s), s.initial_states.front()};
}

// Held noise of amplitude `relative` ||x0|| on every component, held `period`, over the
// horizon 2 T, under `kind`. Samples on every jump and in the middle of every hold (x is
// continuous across a jump), uniform in t (not the scenario's log_to_T).
ClosedLoopSpec noisy(const Plant& p, control::ControllerKind kind, double relative, double period) {
  ClosedLoopSpec spec = p.spec;
  spec.controller.kind = kind;
  spec.horizon = 2.0 * spec.design.T;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(p.x0.size(), relative * p.x0.norm());
  spec.noise.signal.period = period;
  spec.output.sampling = OutputSampling::uniform;
  spec.output.sample_period = 0.5 * period;
  spec.output.final_window = 0.5;
  return spec;
}

// The ten-integrator chain is measured (DISABLED_MeasureEveryPlantAndLaw), in the suite only
// relative to sup ||x|| (TenIntegratorChainKeepsItsStepsInTheCentredPolarCoordinates):
// under these noises its state swings to 5e10-7e10 ||x0|| (gains up to ~1e12), where neither
// the run nor the reference resolves 1e-7 ||x0|| (ct and fxt: worst 167 and 65 ||x0|| = 2.8e-9
// and 9e-10 sup ||x||, reference spreads 36 and 16 ||x0||, i.e. not 10x below; lin 0.6 ||x0||,
// spread 3 ||x0||), at 3 s per case; tv stops at max_steps at t = 0.971 / 0.938.
const char* const kPlantNames[] = {"double_integrator", "triple_integrator", "spacecraft_attitude",
                                   "cart_pole",         "fast_mode",         "dc_motor",
                                   "stiff",             "integrator_chain_10"};

struct NoiseCase {
  double relative, period;  // amplitude / ||x0||, hold period (T = 1)
};
const NoiseCase kNoiseCases[] = {{1e-3, 1e-2}, {1e-2, 2e-2}};

// The measurement behind the cases below: every plant x law x noise case, printed as a table
// (worst difference in ||x0||, or in sup ||x|| for tv, the reference's spread, steps, seconds).
// Not part of the suite (minutes); run with `build/tests/simulation/simulation_noise_fidelity_tests
// --gtest_also_run_disabled_tests --gtest_filter='*DISABLED_Measure*'`.
// PTSIM_FIDELITY_PLANT=name restricts it to one plant.
TEST(NoiseFidelityPlants, DISABLED_MeasureEveryPlantAndLaw) {
  const char* only = std::getenv("PTSIM_FIDELITY_PLANT");
  for (const char* name : kPlantNames) {
    if (only && std::string(only) != name) continue;
    const auto t_design = std::chrono::steady_clock::now();
    const Plant& p = library_plant(name);
    std::printf("%s: design %.2f s, ||x0|| = %.3g\n", name,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t_design).count(),
                p.x0.norm());
    for (auto kind : {control::ControllerKind::ct, control::ControllerKind::fxt,
                      control::ControllerKind::lin, control::ControllerKind::tv}) {
      // PTSIM_FIDELITY_NOISE=relative:period: that noise case instead of kNoiseCases.
      std::vector<NoiseCase> noises(std::begin(kNoiseCases), std::end(kNoiseCases));
      if (const char* n = std::getenv("PTSIM_FIDELITY_NOISE")) {
        NoiseCase one{};
        if (std::sscanf(n, "%lf:%lf", &one.relative, &one.period) == 2) noises = {one};
      }
      for (const NoiseCase& c : noises) {
        const auto t0 = std::chrono::steady_clock::now();
        ClosedLoopSpec spec = noisy(p, kind, c.relative, c.period);
        testing::ReferenceSettings reference;
        reference.rtol = 1e-2 * spec.integrator.rtol;
        reference.atol = 1e-4 * spec.integrator.atol;
        reference.max_steps = 2'000'000;
        if (const char* r = std::getenv("PTSIM_FIDELITY_REF_RTOL")) {
          reference.rtol = std::atof(r);
          reference.atol = 1e-2 * reference.rtol;
        }
        // PTSIM_FIDELITY_RUN_RTOL: the run's rtol only (the reference keeps its own), to see
        // whether a difference is the run's integration error (it then scales with rtol).
        if (const char* r = std::getenv("PTSIM_FIDELITY_RUN_RTOL")) spec.integrator.rtol = std::atof(r);
        if (const char* k = std::getenv("PTSIM_FIDELITY_LAW"); k && control::to_string(kind) != k) continue;
        const Agreement a = compare_with_reference(spec, p.x0, 7, reference);
        const double seconds =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double scale = kind == control::ControllerKind::tv ? a.sup_x : p.x0.norm();
        std::printf("  %-20s %-4s %g:%g  %-14s worst %.2e (t = %.4f) spread %.2e [%s]  steps %ld rhs %ld ref %ld"
                    " sup|x|/|x0| %.2g  %.2f s%s%s\n",
                    name, control::to_string(kind).c_str(), c.relative, c.period,
                    to_string(a.status), a.worst / scale, a.worst_time, a.reference_spread / scale,
                    kind == control::ControllerKind::tv ? "sup|x|" : "|x0|", a.run_steps, a.run_rhs,
                    a.reference_steps, a.sup_x / p.x0.norm(), seconds, a.reference_ok ? "" : "  reference: ",
                    a.reference_ok ? "" : a.reference_failure.c_str());
        if (!a.message.empty()) std::printf("      %s\n", a.message.c_str());
        {
          double at_jumps = 0, mid_hold = 0;  // samples k even lie on jumps, odd in mid-hold
          for (Eigen::Index k = 0; k < a.difference.size(); ++k)
            (k % 2 ? mid_hold : at_jumps) = std::max(k % 2 ? mid_hold : at_jumps, a.difference[k] / scale);
          std::printf("      at jumps %.2e, mid-hold %.2e\n", at_jumps, mid_hold);
        }
        // PTSIM_FIDELITY_TRACE: |x - x_ref| / scale at every 10th sample.
        if (std::getenv("PTSIM_FIDELITY_TRACE"))
          for (Eigen::Index k = 0; k < a.difference.size(); k += (std::abs(a.t[k] - 1.0) < 0.03 ? 1 : 10))
            std::printf("      t = %.4f  %.3e\n", a.t[k], a.difference[k] / scale);
        std::fflush(stdout);
      }
    }
  }
}


using control::ControllerKind;

struct Case {
  const char* plant;
  ControllerKind kind;
  NoiseCase noise;
  double reference_rtol = 0;  // the reference's (0: its default, 1e-2 times the run's)
};

std::string name_of(const Case& c) {
  char text[120];
  std::snprintf(text, sizeof text, "%s %s noise %g ||x0|| held %g", c.plant,
                control::to_string(c.kind).c_str(), c.noise.relative, c.noise.period);
  return text;
}

// The run of `c` against the reference (seed 7), with the assertions every case shares: the
// reference completes, the run reaches the horizon (not_settled: noise keeps x off the origin).
Agreement checked_agreement(const Case& c) {
  const Plant& p = library_plant(c.plant);
  testing::ReferenceSettings reference;
  reference.rtol = c.reference_rtol;
  reference.atol = 1e-2 * c.reference_rtol;
  const Agreement a =
      compare_with_reference(noisy(p, c.kind, c.noise.relative, c.noise.period), p.x0, 7, reference);
  EXPECT_TRUE(a.reference_ok) << a.reference_failure;
  EXPECT_EQ(a.status, RunStatus::not_settled) << a.message;
  return a;
}

// The size the bounds are relative to: ||x0|| (issue 12's bound for ct, fxt, lin) or sup ||x||
// over the horizon (tv's, and the fast-mode plant's, below).
enum class Scale { initial_state, largest_state };

// Every case agrees with the reference to `bound` times the scale, and the reference's own error
// (the spread of its two tolerances) is 10x below that.
void expect_agreement(std::initializer_list<Case> cases, Scale scale, double bound) {
  for (const Case& c : cases) {
    const Agreement a = checked_agreement(c);
    SCOPED_TRACE(name_of(c) + ": " + describe(a));
    const double size = scale == Scale::initial_state ? library_plant(c.plant).x0.norm() : a.sup_x;
    EXPECT_LT(a.reference_spread, 0.1 * bound * size);
    EXPECT_LT(a.worst, bound * size);
  }
}

// One case within `max_steps` and within the 1e-7 ||x0|| of the reference over the whole
// horizon, the reference's spread 10x below (issue 12, items 2 and 3).
void expect_steps_and_agreement(const Case& c, long max_steps) {
  const Agreement a = checked_agreement(c);
  SCOPED_TRACE(name_of(c) + ": " + describe(a));
  const double size = library_plant(c.plant).x0.norm();
  EXPECT_LE(a.run_steps, max_steps);
  EXPECT_LT(a.reference_spread, 1e-8 * size);
  EXPECT_LT(a.worst, 1e-7 * size);
}

// u_ct, u_fxt and lin on six plants of the library, a chain of two and three integrators, a MIMO
// plant (spacecraft attitude, m = 3), an unstable one (cart-pole, the pole's 4.65/s), a damped one
// with physical units (dc motor) and a stiff one (eigenvalues 0, -1, -1000, BDF), under noise
// 1e-3 ||x0|| held T/100 and 1e-2 ||x0|| held T/50, horizon 2 T: the polar phase with the one-step
// method restarted at every jump, the hand-over, and after T the measurement-centred physical
// phase (lin: the linear phase, exact per hold). Bound 1e-7 ||x0|| (issue 12, item 3): the run's
// error is ~rtol per step relative to the state (rtol 1e-12, 100-15,000 steps: <= 1.5e-8
// ||x0||), and after T the loop contracts differences towards the held value's rest point. The
// reference's own error (the spread of its two tolerances) must be 10x below the bound.
// Measured (worst, in ||x0||; first / second noise): double integrator ct 1.5e-9 / 7.5e-10, fxt
// 6.2e-10 / 1.4e-9, lin 1.4e-12 / 7.6e-13; triple integrator ct 5.7e-9 / 2.7e-9, fxt - / 4.2e-9,
// lin 1.2e-11 / 5.2e-12; spacecraft ct 6.4e-10 / 1.0e-9, fxt 3.1e-9 / 1.1e-9, lin 6.4e-13 /
// 6.1e-13; cart-pole ct - / 6.4e-9, lin 1.8e-11 / 2.2e-11; dc motor ct - / 2.9e-9, fxt - /
// 3.4e-9, lin 4.8e-11 / 3.9e-11; stiff ct 3.8e-8 / 1.4e-8, fxt 9.5e-9 / 9.1e-9, lin 1.3e-11 /
// 8.2e-12; reference spreads <= 2.5e-9 ||x0||; 100-14,800 run steps, 6,600-236,000 reference
// steps. The cases marked -: StateAtTheJumpRoot below.
TEST(NoiseFidelityPlants, DiscontinuousAndLinearLawsAgreeWithThePhysicalTimeReference) {
  const NoiseCase small = kNoiseCases[0], large = kNoiseCases[1];
  expect_agreement({
      {"double_integrator", ControllerKind::ct, small},   {"double_integrator", ControllerKind::ct, large},
      {"double_integrator", ControllerKind::fxt, small},  {"double_integrator", ControllerKind::fxt, large},
      {"double_integrator", ControllerKind::lin, small},  {"double_integrator", ControllerKind::lin, large},
      {"triple_integrator", ControllerKind::ct, small},   {"triple_integrator", ControllerKind::ct, large},
      {"triple_integrator", ControllerKind::fxt, large},
      {"triple_integrator", ControllerKind::lin, small},  {"triple_integrator", ControllerKind::lin, large},
      {"spacecraft_attitude", ControllerKind::ct, small}, {"spacecraft_attitude", ControllerKind::ct, large},
      {"spacecraft_attitude", ControllerKind::fxt, small}, {"spacecraft_attitude", ControllerKind::fxt, large},
      {"spacecraft_attitude", ControllerKind::lin, small}, {"spacecraft_attitude", ControllerKind::lin, large},
      {"cart_pole", ControllerKind::ct, large},
      {"cart_pole", ControllerKind::lin, small},          {"cart_pole", ControllerKind::lin, large},
      {"dc_motor", ControllerKind::ct, large},            {"dc_motor", ControllerKind::fxt, large},
      {"dc_motor", ControllerKind::lin, small},           {"dc_motor", ControllerKind::lin, large},
      {"stiff", ControllerKind::ct, small},               {"stiff", ControllerKind::ct, large},
      {"stiff", ControllerKind::fxt, small},              {"stiff", ControllerKind::fxt, large},
      {"stiff", ControllerKind::lin, small},              {"stiff", ControllerKind::lin, large},
  }, Scale::initial_state, 1e-7);
}

// The cases that were over the bound above: a jump of the held noise is a root of the polar
// loop found inside a step of the one-step method (simulator.hpp, "The method"), and the state
// there was ARKODE's cubic Hermite interpolant, whose error ~h^4 rtol does not control: 1.3e-7
// (cart-pole ct), 3.9e-7 and 1.1e-7 (cart-pole fxt), 1.9e-7 and 1.7e-7 (dc motor ct, fxt), 2.2e-7
// (triple integrator fxt) ||x0||, not shrinking with the run's rtol (cart-pole fxt 3.9e-7 /
// 4.2e-8 / 1.1e-7 at rtol 1e-12 / 1e-13 / 3e-14). The state at a root is now a step of the
// method from the step's start plus a Newton correction of the root's location
// (ErkIntegrator::restep_to_root). Measured: 6.1e-9, 1.7e-8, 4.1e-9, 3.6e-9, 3.2e-9, 4.5e-9
// ||x0|| (the re-step alone, without the correction: 5.9e-9, 2.3e-8, 7.8e-9, 3.6e-9, 3.2e-9,
// 1.3e-8), reference spreads <= 2.2e-9; steps unchanged (cart-pole, triple integrator fxt) or
// within -0.5% (dc motor ct 2,310 -> 2,299), right-hand sides +1.9-13% (a re-step per root).
TEST(NoiseFidelityPlants, StateAtTheJumpRootOfTheOneStepMethodAgreesWithTheReference) {
  const NoiseCase small = kNoiseCases[0], large = kNoiseCases[1];
  expect_agreement({
      {"cart_pole", ControllerKind::ct, small},  {"cart_pole", ControllerKind::fxt, small},
      {"cart_pole", ControllerKind::fxt, large}, {"dc_motor", ControllerKind::ct, small},
      {"dc_motor", ControllerKind::fxt, small},  {"triple_integrator", ControllerKind::fxt, small},
  }, Scale::initial_state, 1e-7);
}

// Held values of the centred phase that do not end at their rest point (simulator.cpp,
// kCentredSlowLoosening): on a plant of order 3 under noise 1e-6 ||x0|| held T/100 the jump's
// homogeneous size r_hat ~ 1e-2 (the noise^(1/3)) makes each transient (~r_hat T) as long as the
// hold, so about half of the held values after T end before their rest point and hand their error
// on. Their tolerance followed the absolute rule alone, which reached its cap (~8e-6 relative to
// x_hat) where the swing fell 1e6-fold below ||x0||: 1.26e-6 ||x0|| off the reference at t =
// 1.375 (main fb7864b, 11,221 steps), 12x the bound. Bounded by the fast regime's transient rule
// at the jump: 1.96e-8 at 11,195 steps (main cb290ad: 4.0e-8 at t = 1.33 at 5,807 steps, the
// error growing after T; simulator.cpp, kCentredPolarLooseningDop853). The reference (BDF in the
// plant's coordinates, fresh at every jump) is independent of the engine's phases; bound 1e-7
// ||x0|| (issue 12, item 3).
// The steps stay over issue 12's budget (6,000; README, Known limits): the bound must not cost
// more than main's count plus 2 %.
// The margin (simulator.cpp, kFxtSlowToleranceCap): 4.0e-8 ||x0|| at t = 1.325 (main 4b97dcb,
// 5,719 steps), in a held value ending before its rest point at a tolerance factor 1.4e4; with
// u_fxt's cap on that factor 1.5e-8 (5,831 steps). Bound a quarter of the requirement (4x margin,
// the reference's spread 4.5e-10 ||x0|| 50x below it).
TEST(NoiseFidelityPlants, HeldValuesEndingBeforeTheirRestPointKeepTheTransientAccuracy) {
  const Case c{"dc_motor", ControllerKind::fxt, {1e-6, 1e-2}};
  const Agreement a = checked_agreement(c);
  SCOPED_TRACE(name_of(c) + ": " + describe(a));
  const double x0 = library_plant(c.plant).x0.norm();
  EXPECT_LT(a.reference_spread, 1e-8 * x0);
  EXPECT_LT(a.worst, 0.25e-7 * x0);
  EXPECT_LE(a.run_steps, 11'221 * 102 / 100);
}

// The cart-pole under small noise after T (tools/plant_audit.py, noise 1e-6 ||x0|| held T/100:
// 39,152 steps, budget 6,000): its slowest component (cart position, homogeneous weight 4 of
// the chain) carries the noise at the state's homogeneous size r ~ (1e-6)^(1/4) ~ 0.03, while
// its fastest (the velocities along B) stays ~r ||x0||, 1e5 times the noise: the Euclidean
// hand-over test ||x|| <= kNoiseHandover ||q1|| never fired, and the polar phase centred on x = 0
// integrated the loop about x_hat = 0 at rtol relative to x until the horizon. The hand-over
// after T now also fires where the noise is 1 / kNoiseHandover of the state in its own
// homogeneous scale (PolarClosedLoop::handover_function). Checked: the run within the budget
// 2,000 + 20 x 200 held values and within the 1e-7 ||x0|| of the physical-time
// reference (its spread 10x below), for ct and pt (pt's law is ct's with another name here).
// Since that test applies before T for ct and pt under long holds as well (below) this run hands
// over at t ~ 0.95 (measured 1,956 steps, 4.1e-10 ||x0||; 2,358 -> 1,930 in the audit, seed 1).
// The cart-pole under ct and pt with `noise` over 2 T: within issue 12's budget 2,000 + 20 x the
// held values, the 1e-7 ||x0|| of the reference, its spread 10x below.
void expect_cart_pole_within_budget_and_bound(NoiseCase noise) {
  const long held_values = std::lround(2.0 / noise.period);  // T = 1, horizon 2 T
  for (const ControllerKind kind : {ControllerKind::ct, ControllerKind::pt})
    expect_steps_and_agreement({"cart_pole", kind, noise}, 2000 + 20 * held_values);
}

TEST(NoiseFidelityPlants, CartPoleUnderSmallNoiseHandsOverAfterT) {
  expect_cart_pole_within_budget_and_bound({1e-6, 1e-2});
}

// The same homogeneous-scale hand-over before T for u_pt and u_ct (PolarClosedLoop::
// handover_function; before, after T only): under noise 1e-6 ||x0|| held T/10 the cart-pole's
// slowest component reaches the noise's homogeneous size at t ~ 0.956 (seed 1), and up to T the
// polar phase centred on x = 0 resolved the law about x_hat = 0 in its last held value (673 steps
// for 0.9 -> T), then CVODE's Adams started afresh at the hand-over at T (644 steps for T -> 1.1):
// 2,608 steps over 2 T (tools/plant_audit.py, seed 1: 2,614), over the budget 2,000 + 20 x 20
// held values. Handed over there: 1,951 (audit 2,039); with the hand-over's held value in the
// centred polar coordinates (simulator.cpp, "The hand-over's held value") 1,717 (audit 1,728).
// Checked: the budget, and the agreement with the physical-time reference (BDF in the plant's
// coordinates, fresh at every jump; the engine's phases play no part in it) over the whole
// horizon within the 1e-7 ||x0|| (measured 2.9e-9, before 2.3e-10), its spread 10x
// below (1.6e-9).
TEST(NoiseFidelityPlants, CartPoleUnderSmallLongHeldNoiseHandsOverBeforeT) {
  expect_cart_pole_within_budget_and_bound({1e-6, 1e-1});
}

// The ten-integrator chain under fxt, noise 1e-6 ||x0|| held T/100 (centred_polar_integrator.cpp,
// kThetaRange): theta's components on the unit sphere of its P_T reach ~1e3, and DOP853 in the
// centred polar coordinates stepped at the rounding of the loop's right-hand side, ~1,000 steps
// per held value while ||x_hat|| >~ N0: 6,555 steps over 2 T (tools/plant_audit.py, seed 1), over
// the budget 2,000 + 20 x 200; their tolerance relative to their range: 2,699 (seed 7: 2,718).
// Neither the run nor the reference resolves 1e-7 ||x0|| here (sup ||x|| ~ 6e10 ||x0||, above):
// checked against the physical-time reference relative to sup ||x||, 1e-8 (measured 7.8e-10 at
// the reference's spread 6.0e-10, which is 10x below the bound), and the budget.
TEST(NoiseFidelityPlants, TenIntegratorChainKeepsItsStepsInTheCentredPolarCoordinates) {
  const Case c{"integrator_chain_10", ControllerKind::fxt, {1e-6, 1e-2}};
  const Agreement a = checked_agreement(c);
  SCOPED_TRACE(name_of(c) + ": " + describe(a));
  EXPECT_GT(a.sup_x, 1e9 * library_plant(c.plant).x0.norm()) << "why the bound is relative to sup ||x||";
  EXPECT_LE(a.run_steps, 2000 + 20 * 200);
  EXPECT_LT(a.reference_spread, 1e-9 * a.sup_x);
  EXPECT_LT(a.worst, 1e-8 * a.sup_x);
}

// u_fxt does not depend on t (eq. FxT_hom_control): on the cart-pole under noise 1e-6 ||x0|| held
// 1e-2 its state reaches the noise's homogeneous size at its fixed-time arrival before T, and the
// homogeneous-scale hand-over applies at all times (PolarClosedLoop::handover_function): 23,679
// steps over 2 T with the test after T only, 6,839 now. Checked: the agreement with the
// physical-time reference over the whole horizon within the 1e-7 ||x0|| (measured on main
// c20b503: 1.44e-8 at t = 0.37, less after T; on cb290ad 3.0e-8 at 4,425 steps; the 9.2e-6 at
// t = 1.56 measured before the cartpole merge is not reproduced there), its spread 10x below
// (4.0e-9), and the steps within 2x
// the budget 2,000 + 20 x 200.
TEST(NoiseFidelityPlants, CartPoleUnderSmallNoiseFixedTimeLawHandsOverBeforeT) {
  expect_steps_and_agreement({"cart_pole", ControllerKind::fxt, {1e-6, 1e-2}},
                             2 * (2000 + 20 * 200));
}

// u_fxt on the triple integrator under noise 1e-6 ||x0|| held T/100 (tools/plant_audit.py at T =
// 1: 6,327 steps, over the budget 2,000 + 20 x 200 = 6,000): its fixed-time arrival hands over
// before T (t = 0.92 in the audit's run), and the held values after it are DOP853's in the
// centred polar coordinates, whose steps stood at one size in runs of 2-8 steps in ARKODE's
// default band of growth factors [1, 1.5] (erk_integrator.cpp, kFreeStepGrowth). Without the
// band: 6,372 -> 5,462 steps (seed 7), worst difference from the physical-time reference 2.1e-8
// -> 7.2e-9 ||x0|| (its spread 8.4e-10; main cb290ad: 1.4e-8 at 5,146 steps).
// Checked: the budget, the 1e-7 ||x0|| over the whole horizon and the spread 10x below.
TEST(NoiseFidelityPlants, FixedTimeLawOnTheTripleIntegratorUnderSmallNoiseWithinBudget) {
  expect_steps_and_agreement({"triple_integrator", ControllerKind::fxt, {1e-6, 1e-2}},
                             2000 + 20 * 200);
}

// u_ct's hand-over before T (simulator.cpp, kHandoverTransientAccuracy): on the dc motor under
// noise 1e-6 ||x0|| held T/10 the polar phase hands over at t = 0.9938, where the law still drives
// x_hat to its singular point x_hat = 0 by T; at the absolute rule's tolerance (~5e-8 relative to
// x_hat there) the run was 1.27e-7 ||x0|| off the reference at t = T, in the current (3,541
// steps); the transient rule at the hand-over's r_hat: 2.4e-9 at 3,637 steps. Checked: the issue's
// 1e-7 ||x0|| over the whole horizon, the reference's spread 10x below, and the steps within 3 %
// of the 3,541 before (the budget 2,000 + 20 x 20 is not met: README, Known limits). The
// reference at rtol 3e-15 (atol 3e-17): at the default 1e-14 its spread was 1.8e-8 ||x0|| (sup
// ||x|| = 39 ||x0||), at 3e-15 / 1e-15 4.8e-10 / 1.5e-10, the run's difference 2.40e-9 / 2.45e-9
// / 2.47e-9 from the three.
TEST(NoiseFidelityPlants, ContinuousLawHandingOverBeforeTKeepsTheTransientAccuracy) {
  const Case c{"dc_motor", ControllerKind::ct, {1e-6, 1e-1}, 3e-15};
  const Agreement a = checked_agreement(c);
  SCOPED_TRACE(name_of(c) + ": " + describe(a));
  const double size = library_plant(c.plant).x0.norm();
  EXPECT_LT(a.reference_spread, 1e-8 * size);
  EXPECT_LT(a.worst, 1e-7 * size);
  EXPECT_LE(a.run_steps, 3'541 * 103 / 100);
}

// The fast-mode plant (open-loop eigenvalues ~7000 and 6, the input acting on the fast mode
// through a coupling of 1): its design cancels the fast mode with K0 = (-4.9e7, -7006), so noise
// of 1e-3 ||x0|| on x_1 alone moves u by ~5e4 and swings the state out to 2e6 ||x0|| (6e7 under
// 1e-2): sup ||x|| >> ||x0||, and every method's accuracy is relative to the state it integrates
// (rtol x sup ||x|| = 6e-5 ||x0||), so the bound 1e-7 ||x0|| is not reachable by any
// integration at rtol 1e-12; the bound here is 1e-8 sup ||x||, the reference's spread 10x below
// it. Measured worst: ct 2.7e-10 / 2.6e-9, lin 3.7e-10 / 5.7e-10, fxt (the second noise) 5.0e-10
// sup ||x||; spreads <= 2.2e-10 sup ||x||. fxt under the first noise stays near ||x0|| (sup
// 22 ||x0||) and agrees to 5.9e-8 ||x0||, but its reference costs 1.5 million steps (3.7 s):
// measured outside the suite (DISABLED_MeasureEveryPlantAndLaw).
TEST(NoiseFidelityPlants, FastModePlantAgreesRelativeToItsLargestState) {
  const NoiseCase small = kNoiseCases[0], large = kNoiseCases[1];
  const Case swing{"fast_mode", ControllerKind::ct, small};
  EXPECT_GT(checked_agreement(swing).sup_x, 1e6 * library_plant("fast_mode").x0.norm())
      << "why the bound is relative to sup ||x||";
  expect_agreement({swing,
                    {"fast_mode", ControllerKind::ct, large},
                    {"fast_mode", ControllerKind::lin, small},
                    {"fast_mode", ControllerKind::lin, large},
                    {"fast_mode", ControllerKind::fxt, large}},
                   Scale::largest_state, 1e-8);
}

// The time-varying baseline at its default freeze (1e-6 T before T): bound 1e-6 sup ||x|| (issue
// 12, item 3: its gain, growing like (T - t)^-n up to the freeze, amplifies every difference).
// Before the freeze the reference is BDF in t, fresh at every jump; after it the frozen loop in
// closed form (noise_reference.hpp). Measured worst: double integrator 2.6e-10 / 3.1e-10,
// spacecraft 2.1e-10 / 1.2e-10, fast mode 1.1e-10 / 1.4e-10 sup ||x||; spreads <= 4.9e-11 sup
// ||x||; 1,140-4,911 run steps. On the stiff plant and the triple integrator under the first
// noise (the second: the skipped test below) the reference's BDF at rtol 1e-14 does not reach
// the freeze: > 2,000,000 steps, stalled at T - t ~ 1.5e-5 T with steps of ~1e-12 T (the gain
// there ~1e16; neither integrating x_hat = x + q1 instead of x nor a constant balancing of x
// cured it; cause not established), 1e-12 neither, 1e-11 reaches it with a spread of 7.5e-7 sup
// ||x||. There it runs at rtol 1e-10 (37,000-43,000 steps), spread 6.2e-8 and 3.7e-8 sup ||x||,
// 10x below the bound; measured worst 6.2e-8 and 3.0e-8 sup ||x|| (15,116 and 14,626 run steps).
// The dc motor under that noise agrees to 1.5e-7 sup ||x|| (11,705 run steps), but the
// reference's spread there (1.8e-7 at rtol 1e-10) is not 10x below the bound: not checked.
TEST(NoiseFidelityPlants, TimeVaryingBaselineAgreesWithTheReference) {
  const NoiseCase small = kNoiseCases[0], large = kNoiseCases[1];
  expect_agreement({
      {"double_integrator", ControllerKind::tv, small},   {"double_integrator", ControllerKind::tv, large},
      {"spacecraft_attitude", ControllerKind::tv, small}, {"spacecraft_attitude", ControllerKind::tv, large},
      {"fast_mode", ControllerKind::tv, small},           {"fast_mode", ControllerKind::tv, large},
      {"stiff", ControllerKind::tv, small, 1e-10},        {"triple_integrator", ControllerKind::tv, small, 1e-10},
  }, Scale::largest_state, 1e-6);
}

// The time-varying baseline under noise 1e-2 ||x0|| held T/50 on the triple integrator: the run
// stopped at max_steps (200,000) at t = 0.999998, before its freeze, when it stepped in t; it is
// now exact per held value in s = -ln(1 - t/T) before the freeze (simulator.cpp, the tv phase),
// and this is the physical-time BDF reference's check of that formulation on a plant other than
// the oscillator. The reference (rtol 1e-10, as for the stiff plant and the triple integrator above) was
// run over the whole horizon: 571,000 steps, spread 1.9e-8 sup ||x||, 50x below the bound.
// Left out (the reference is not good enough to judge them):
// the cart-pole under both noises (reference over the horizon: > 2,000,000 steps before the
// freeze at rtol 1e-14 and 1e-10), the dc motor and the stiff plant under this noise (reference
// spreads 2.7e-7 and 4.6e-7 sup ||x|| at rtol 1e-10, not 10x below the bound).
//
// Measured on the merged engine (the tv phase in s): worst 3.7e-4 = 1.6e-7 sup ||x|| (at t = T),
// 101 steps; the reference's spread 2.3e-4 = 1.03e-7 sup ||x||, just over the 10x margin the
// other cases keep (the spread is largest at the freeze, where BDF in t loses the gain's digits).
// The claim is the bound on the run's error, |x - x_true| <= |x - x_ref| + |x_ref - x_true|,
// with the reference's error bounded by its spread: worst + spread < 1e-6 sup ||x|| (measured
// 2.7e-7, 3.7x below), and the spread itself at most a fifth of the bound.
TEST(NoiseFidelityPlants, TimeVaryingBaselineReachesTheHorizonOnTheTripleIntegrator) {
  const Case c{"triple_integrator", ControllerKind::tv, kNoiseCases[1], 1e-10};
  const Agreement a = checked_agreement(c);
  SCOPED_TRACE(name_of(c) + ": " + describe(a));
  EXPECT_LT(a.reference_spread, 0.2e-6 * a.sup_x);
  EXPECT_LT(a.worst + a.reference_spread, 1e-6 * a.sup_x);
}

// The time-varying baseline at its default freeze on the plants where, stepped in t, it stopped
// at the step limit before its freeze (tools/plant_audit.py, T = 1): the triple integrator, the
// cart-pole and the ten-integrator chain. The engine solves the loop before the freeze exactly per
// held value in s = -ln(1 - t/T), z = d(s) x_hat (a Pade exponential of an augmented matrix,
// linear_segment_propagator.hpp); the reference here (ReferenceSettings::in_s) solves the same
// (s, z) system per hold by an eigendecomposition in long double (double: its spread), because
// BDF in t loses the gain's digits near the freeze (on the cart-pole it does not reach the
// freeze at rtol 1e-14 or 1e-10). It shares the transformation to (s, z) with the engine; that
// transformation is checked against the physical-time BDF reference on the triple integrator
// (above) and the oscillator (noise_fidelity_test.cpp). Bound 1e-6 sup ||x|| (issue 12 item 3),
// budget 2,000 + 20 per held value (item 2), the horizon reached (item 6). Measured (worst / sup
// ||x||, steps = held values): triple 1e-3:1e-2 3.0e-8, 201; triple 1e-1:1e-1 2.5e-8, 21;
// cart-pole 1e-3:1e-1 9.4e-8, 21. The chain (1e-6:1e-2) is checked for budget and horizon only:
// lambda runs from 1 to 10, so z = d(s) x_hat spans ~e^{9 s} (1e54 at the freeze) and neither the
// engine nor the reference keeps a digit of the small components there (the reference's
// long-double and double solutions differ by 2.9e35 where sup ||x|| is 6.8e21; README, Known
// limits).
TEST(NoiseFidelityPlants, TimeVaryingBaselineWhereSteppingInTStoppedBeforeTheFreeze) {
  struct TvCase {
    const char* plant;
    NoiseCase noise;
    bool fidelity;  // false: budget and horizon only
  };
  for (const TvCase& c : {TvCase{"triple_integrator", {1e-3, 1e-2}, true},
                          TvCase{"triple_integrator", {1e-1, 1e-1}, true},
                          TvCase{"cart_pole", {1e-3, 1e-1}, true},
                          TvCase{"integrator_chain_10", {1e-6, 1e-2}, false}}) {
    const Plant& p = library_plant(c.plant);
    ClosedLoopSpec spec = noisy(p, ControllerKind::tv, c.noise.relative, c.noise.period);
    ASSERT_EQ(spec.controller.tv_freeze_fraction, 1e-6);
    const double held_values = spec.horizon / c.noise.period;
    spec.integrator.max_steps = static_cast<long>(2000 + 20 * held_values);
    testing::ReferenceSettings reference;
    reference.in_s = true;
    const Agreement a = compare_with_reference(spec, p.x0, 7, reference);
    SCOPED_TRACE(name_of({c.plant, ControllerKind::tv, c.noise}) + ": " + describe(a));
    ASSERT_TRUE(a.reference_ok) << a.reference_failure;
    ASSERT_EQ(a.status, RunStatus::not_settled) << a.message;  // the horizon reached
    EXPECT_LE(a.run_steps, 2000 + 20 * held_values);
    if (!c.fidelity) continue;
    EXPECT_LT(a.reference_spread, 1e-7 * a.sup_x);
    EXPECT_LT(a.worst, 1e-6 * a.sup_x);
  }
}

// A long prescribed time: the stiff plant (eigenvalues 0, -1, -1000, BDF configured) at T = 100
// (P_T ~ d(-ln T)^2 makes ||x0|| = 3.1e-3 in its norm, while the noise 1e-3 ||x0||_2 on every
// component is 0.09 ||x0|| there), noise 1e-3 ||x0|| held T/100, the first 20 held values. A
// configured BDF is no longer kept under held noise where the plant's spectral radius times the
// horizon was large (simulator.cpp, kExplicitPolarTolerance: the loop's linear part A + B K0 is
// nilpotent). Measured (seed 7; worst difference from the reference in ||x0||, steps; BDF ->
// now): fxt 4.3e-8 at 6,830 -> 9.3e-11 at 5,545; ct 4.1e-7 at 5,829 -> 2.8e-8 at 4,383 (BDF's
// restarts at order 1 after every jump, over the bound 1e-7 ||x0|| of issue 12 item 3). The step
// bounds lie between; both are over the budget of 2,400 for 20 held values (bench/README.md,
// "Noisy runs against the step budget"). The reference at 1e-3 / 1e-2 times the run's rtol: at
// the default 1e-2 / 1e-1 its spread on fxt over 30 held values was 1.3e-7 ||x0||, not 10x below
// the bound.
TEST(NoiseFidelityPlants, StiffPlantAtLongPrescribedTimeAgreesWithTheReference) {
  struct LongCase {
    const char* plant;
    ControllerKind kind;
    long max_steps;
  };
  for (const LongCase& c : {LongCase{"stiff", ControllerKind::fxt, 6'200},
                            LongCase{"stiff", ControllerKind::ct, 5'000}}) {
    const Plant p = library_plant_at(c.plant, 100.0);
    ClosedLoopSpec spec = noisy(p, c.kind, 1e-3, 1.0);
    spec.horizon = 20.0;
    testing::ReferenceSettings reference;
    reference.rtol = 1e-3 * spec.integrator.rtol;
    reference.atol = 1e-5 * spec.integrator.atol;
    const Agreement a = compare_with_reference(spec, p.x0, 7, reference);
    SCOPED_TRACE(std::string(c.plant) + " " + control::to_string(c.kind) + ": " + describe(a));
    ASSERT_TRUE(a.reference_ok) << a.reference_failure;
    ASSERT_EQ(a.status, RunStatus::not_settled) << a.message;
    EXPECT_LT(a.reference_spread, 1e-8 * p.x0.norm());
    EXPECT_LT(a.worst, 1e-7 * p.x0.norm());
    EXPECT_LE(a.run_steps, c.max_steps);
  }
}

// A sample a hair before a hand-over at T (Run::emit_physical_samples): the polar phase's time is
// a component of its state, so on the DC motor (ct, noise 1e-3 ||x0|| held 1e-2, seed 1, the
// scenario's log_to_T samples, DOP853 in the fixed frame) it handed over at T - 3e-12 and left the
// sample at T - 2.8e-12 to the physical phase, before its first step: the run stopped with
// "CVodeGetDky failed: CV_BAD_T". Checked: the run reaches the horizon with every sample, and the
// sample just before T agrees with the first sample after it to the state's change over that
// instant (the law is continuous in x away from x_hat = 0; bound 1e-6 ||x0||, the gap is ~1e-11 T
// of a state moving at ~||x0|| / T).
TEST(NoiseFidelityPlants, SampleJustBeforeAHandOverAtTIsTakenAtThePhysicalPhasesStart) {
  const Plant& p = library_plant("dc_motor");
  ClosedLoopSpec spec = p.spec;
  spec.controller.kind = ControllerKind::ct;
  spec.horizon = 2.0 * spec.design.T;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(p.x0.size(), 1e-3 * p.x0.norm());
  spec.noise.signal.period = 1e-2;
  spec.integrator.max_steps = 10'000'000;
  Simulator simulator(spec);
  const RunResult r = simulator.run(p.x0, 1);
  ASSERT_NE(r.status, RunStatus::solver_failure) << r.message;
  ASSERT_EQ(r.t[r.t.size() - 1], spec.horizon);
  const double T = spec.design.T;
  Eigen::Index before = -1;
  for (Eigen::Index k = 0; k + 1 < r.t.size(); ++k)
    if (r.t[k] < T && r.t[k + 1] >= T) before = k;
  ASSERT_GE(before, 0);
  EXPECT_LT(T - r.t[before], 1e-9 * T) << "the case: a sample within rounding of T";
  EXPECT_LT((r.x.col(before) - r.x.col(before + 1)).norm(), 1e-6 * p.x0.norm());
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// fxt from ||x0|| far below the unit ball at a long prescribed time: the DC motor
// (scenarios/plant_dc_motor.yaml, x0 = (1, 0, 0)) at T = 100 has ||x0|| = 6.3e-5 in P_T, while
// u_fxt is homogeneous about c = max(||x0||, 1) = 1; noise 1e-3 ||x0|| held T / 100, the first 60
// held values. With the rest points' component scales in ||x0|| their eigenvector condition was
// 3e3-8e4 and the linearised solution (bound ~kappa^3, rest_point.hpp) never took over; in c
// (PhysicalClosedLoop::component_scales) kappa ~1.5. Ground truth: the physical-time reference
// (noise_reference.hpp) at 1e-3 / 1e-5 of the run's rtol / atol, as the stiff plant's test above.
// Measured (seed 7; scales in ||x0|| -> in c): steps 55,475 -> 39,382, worst difference 3.3e-10
// -> 3.7e-10 ||x0||, reference spread 6.6e-11 ||x0||. The step bound lies between (both over the
// issue's 2,000 + 20 per held value = 3,200); the accuracy bound is issue 12 item 3's 1e-7 ||x0||.
// The DC motor at T = 100 under u_fxt, noise 1e-3 ||x0|| held T / 100, seed 7, over `horizon`,
// against the physical-time reference at `reference` times the run's rtol (and 1e-2 of that times
// its atol): the cases below.
Agreement dc_motor_fxt_at_long_prescribed_time(double horizon, double reference) {
  const Plant p = library_plant_at("dc_motor", 100.0);
  ClosedLoopSpec spec = noisy(p, control::ControllerKind::fxt, 1e-3, 1.0);
  spec.horizon = horizon;
  testing::ReferenceSettings settings;
  settings.rtol = reference * spec.integrator.rtol;
  settings.atol = 1e-2 * reference * spec.integrator.atol;
  const Agreement a = compare_with_reference(spec, p.x0, 7, settings);
  EXPECT_TRUE(a.reference_ok) << a.reference_failure;
  EXPECT_EQ(a.status, RunStatus::not_settled) << a.message;
  EXPECT_LT(a.reference_spread, 1e-8 * p.x0.norm());
  EXPECT_LT(a.worst, 1e-7 * p.x0.norm()) << describe(a);
  return a;
}

TEST(NoiseFidelityPlants, DcMotorFxtAtLongPrescribedTimeAgreesWithTheReference) {
  const Agreement a = dc_motor_fxt_at_long_prescribed_time(60.0, 1e-3);
  EXPECT_LE(a.run_steps, 45'000) << describe(a);
}

// The rest point's frame (centred_polar_integrator.hpp, "The rest point's frame") where it pays
// most: the dc motor under u_fxt at T = 100, noise 1e-3 ||x0|| held T/100, from T over 20 held
// values (horizon 1.2 T: the reference's cost). Each held value rings into its rest point, a focus
// with ~100 turns per held value and 2.6 turns per e-folding (tools/plant_audit.py at T = 100:
// 121,522 steps over 2 T before the frame, 60,553 with it); from the rest point found by Newton
// the held value is integrated in the frame of its linearisation, an exact change of variables.
// The reference (BDF in the plant's coordinates, fresh at every jump) knows nothing of rest
// points or frames; bound 1e-7 ||x0|| (issue 12, item 3), the reference at 3e-3 of the run's
// rtol (at the default 1e-2 its spread was 1.5e-8 ||x0||, not 10x below the bound). Measured: worst 1.66e-9
// ||x0|| (t = 91.5), spread 5.6e-10, 36,443 steps (reference 3,176,676), 27 s.
TEST(NoiseFidelityPlants, RestPointFrameAtLongPrescribedTimeAgreesWithTheReference) {
  const Agreement a = dc_motor_fxt_at_long_prescribed_time(120.0, 3e-3);
  // main 54541da (before the frame): 73,805 steps on the same run (its scenario file). Main
  // 4b97dcb 26,178 steps, 1.5e-8 ||x0||; with the rebase's proposed step (RestPointFrameSteps...
  // below) 24,999, 2.6e-8 ||x0|| (t = 91.5), spread 2.5e-9.
  EXPECT_LE(a.run_steps, 40'000) << describe(a);
}

// The rest point's frame moves its origin with the state (kRestFrameRebase), restarting the
// one-step method there: the restart takes the step the controller proposed after the last one,
// not the last step itself, which froze the steps at the end of the frame (runs of 20-30 equal
// steps in t per held value on the dc motor at T = 100). Where it pays most: the cart-pole under
// u_fxt at T = 100, noise 1e-6 ||x0|| held T / 100, over 2 T (tools/plant_audit.py's cell; ~56 of
// its ~115 steps per held value after T in the frame). Measured (seed 7): 24,005 -> 21,432 steps;
// the bound between them (both over the budget 6,000). The frame's accuracy with it:
// RestPointFrameAtLongPrescribedTime... above (dc motor); this run against the physical-time
// reference over its first 20 (the reference's BDF fails at t = 20.7 on the audit's seed) 3.4e-11
// -> 7.1e-11 ||x0||, below the reference's spread 4.5e-10.
TEST(NoiseFidelityPlants, RestPointFrameStepsGrowAcrossItsRebases) {
  const Plant p = library_plant_at("cart_pole", 100.0);
  ClosedLoopSpec spec = noisy(p, control::ControllerKind::fxt, 1e-6, 1.0);
  spec.output.keep_samples = false;
  Simulator sim(spec);
  const RunResult res = sim.run(p.x0, 7);
  EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LE(res.steps, 23'000);
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// A scenario file of tools/plant_audit.py (PTSIM_FIDELITY_SCENARIO, e.g. a cell at T = 100)
// against the physical-time reference: worst difference in ||x0||, spread, steps. Horizon
// PTSIM_FIDELITY_HORIZON (default the scenario's), reference at 1e-3 / 1e-5 of the run's rtol /
// atol as the long-T tests above. Not part of the suite.
TEST(NoiseFidelityPlants, DISABLED_MeasureScenarioFile) {
  const char* file = std::getenv("PTSIM_FIDELITY_SCENARIO");
  if (!file) GTEST_SKIP() << "PTSIM_FIDELITY_SCENARIO not set";
  const auto s = scenario::load_scenario_file(file);
  ClosedLoopSpec spec = scenario::closed_loop_spec(s);
  const Vector x0 = s.initial_states.front();
  if (const char* h = std::getenv("PTSIM_FIDELITY_HORIZON")) spec.horizon = std::atof(h);
  spec.output.sampling = OutputSampling::uniform;
  spec.output.sample_period = 0.5 * spec.noise.signal.period;
  spec.output.final_window = 0.5;
  testing::ReferenceSettings reference;
  reference.rtol = 1e-3 * spec.integrator.rtol;
  reference.atol = 1e-5 * spec.integrator.atol;
  if (const char* r = std::getenv("PTSIM_FIDELITY_REF_RTOL")) {
    reference.rtol = std::atof(r);
    reference.atol = 1e-2 * reference.rtol;
  }
  const Agreement a = compare_with_reference(spec, x0, run_seed(s.seed, 0), reference);
  std::printf("%s: worst %.2e ||x0|| (t = %.4g) spread %.2e steps %ld ref %ld %s\n", file,
              a.worst / x0.norm(), a.worst_time, a.reference_spread / x0.norm(), a.run_steps,
              a.reference_steps, a.reference_ok ? "" : a.reference_failure.c_str());
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// The run of `spec` over [0, horizon] against the physical-time reference at (rtol, 1e-2 rtol):
// within issue 12 item 3's 1e-7 ||x0||, the reference's spread 10x below it.
void expect_within_requirement_to(ClosedLoopSpec spec, const Plant& p, std::uint64_t seed,
                                  double horizon, double rtol, const std::string& what) {
  spec.horizon = horizon;
  testing::ReferenceSettings reference;
  reference.rtol = rtol;
  reference.atol = 1e-2 * rtol;
  const Agreement a = compare_with_reference(spec, p.x0, seed, reference);
  SCOPED_TRACE(what + ": " + describe(a));
  ASSERT_TRUE(a.reference_ok) << a.reference_failure;
  ASSERT_EQ(a.status, RunStatus::not_settled) << a.message;
  EXPECT_LT(a.reference_spread, 1e-8 * p.x0.norm());
  EXPECT_LT(a.worst, 1e-7 * p.x0.norm());
}

// The run of `spec` over its horizon reaches it (not_settled) within `limit` steps.
void expect_steps_at_most(const ClosedLoopSpec& spec, const Plant& p, std::uint64_t seed,
                          long limit) {
  Simulator simulator(spec);
  const RunResult r = simulator.run(p.x0, seed);
  ASSERT_EQ(r.status, RunStatus::not_settled) << r.message;
  EXPECT_LE(r.steps, limit);
}

// The fast regime's transient accuracy in the requirement's norm (simulator.cpp,
// kNoisyTransientAccuracy, "The requirement's norm"): the double integrator at T = 100, where
// ||x0|| = 1 is N0 = 1.5e-3 in P_T, under u_fxt and noise 1e-3 ||x0|| held T/100 (the audit's
// cell, tools/plant_audit.py --T 100, run seed of its master seed 1). Its state reaches the noise
// at t = 2.9 and every later held value ends at its rest point. Ground truth: the physical-time
// reference (noise_reference.hpp) over the first 20 held values, at rtol 1e-14 (its spread 10x
// below the bound; at 1e-15 it does not reach t = 14); bound issue 12 item 3's 1e-7 ||x0||.
// Measured: 1.45e-12 ||x0|| (spread 6.8e-12) with the rule in N0 (main 54541da) and now, the
// worst at the hand-over (t = 3), not in the fast regime. Cost over the horizon 2 T: 17,799 ->
// 10,957 steps (the factor ~20 on tau); the bound lies between (both over the budget 6,000).
TEST(NoiseFidelityPlants, FastRegimeTransientAccuracyIsInTheRequirementsNormAtLongT) {
  const Plant p = library_plant_at("double_integrator", 100.0);
  ClosedLoopSpec spec = noisy(p, ControllerKind::fxt, 1e-3, 1.0);
  const std::uint64_t seed = run_seed(1, 0);
  expect_steps_at_most(spec, p, seed, 12'500);
  expect_within_requirement_to(spec, p, seed, 20.0, 1e-14, "double_integrator fxt");
}

// The default step limit under short holds (closed_loop_spec.hpp, default_step_limit): the
// spacecraft attitude (MIMO, m = 3) under u_fxt, noise 1e-6 ||x0|| held 1e-4 T over 2 T, the
// audit's cell (tools/plant_audit.py --noise 1e-6:1e-4, run seed of its master seed 1). Issue 12's
// budget is 2,000 + 20 x 20,000 held values = 402,000 steps; the fixed cap of 200,000 before
// stopped the run at t = 1.379 (solver_failure), within that budget. Checked: the default limit
// is 10x the budget, the run reaches the horizon with it, needs more than the old cap (the case)
// and stays within the budget (measured 317,076 steps). Cost only: the reference at 20,000 jumps
// is out of the suite's reach; this path's agreement is the 1e-2 / 1e-3 holds' above. The case
// is the one-step method in t (centred_short_holds false): by default this run now keeps the
// centred polar coordinates (simulator.cpp, kShortHoldTransients), 37,152 steps, below the old cap.
TEST(NoiseFidelityPlants, ShortHoldsRunToTheHorizonUnderTheDefaultStepLimit) {
  const Plant& p = library_plant("spacecraft_attitude");
  ClosedLoopSpec spec = noisy(p, ControllerKind::fxt, 1e-6, 1e-4);
  spec.output.sample_period = 1e-3;  // the audit's output (and fewer samples)
  spec.integrator.centred_short_holds = false;
  ASSERT_EQ(spec.integrator.max_steps, 0) << "the library's scenario leaves the default";
  const long budget = 2000 + 20 * 20'000;
  EXPECT_EQ(default_step_limit(spec), 10 * budget);
  Simulator simulator(spec);
  EXPECT_EQ(simulator.spec().integrator.max_steps, 10 * budget);
  const RunResult r = simulator.run(p.x0, run_seed(1, 0));
  ASSERT_EQ(r.status, RunStatus::not_settled) << r.message;
  EXPECT_EQ(r.t[r.t.size() - 1], spec.horizon);
  EXPECT_GT(r.steps, kDefaultStepLimit);
  EXPECT_LE(r.steps, budget);
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// Holds of 1e-3 T take the longer holds' path (simulator.cpp, kOneStepMaxHold: Adams and the
// centred polar coordinates, not the one-step method in t): the audit's 81 pt / ct / fxt runs
// at holds 1e-3 2,470,044 -> 680,969 steps. The double integrator under u_ct, noise 1e-3 ||x0||
// held 1e-3 T over 2 T (2,000 held values): within issue 12's budget 2,000 + 20 x 2,000 and its
// 1e-7 ||x0|| of the physical-time reference (BDF in the plant's coordinates, fresh at every
// jump; the engine's phases play no part in it), its spread 10x below. Measured (seed 7): 2,077
// steps, 3.6e-11 ||x0|| (spread 8.9e-11); the one-step method in t took 5,580 on the audit's
// seed 1 (2,101 now), so the step bound 3,000 lies between. On cells whose reference does not
// finish (noise 1e-6 held 1e-3: its BDF stops at 1e7 steps before t = 1) the two paths agree
// with each other over 2 T to 3e-17 / 7.9e-9 / 1.1e-11 / 1.1e-8 ||x0|| (oscillator fxt, double
// integrator ct, attitude fxt, dc motor ct; ptsim run, audit files, samples every 1e-3 T).
TEST(NoiseFidelityPlants, HoldsOfAThousandthOfTTakeTheLongerHoldsPath) {
  expect_steps_and_agreement({"double_integrator", ControllerKind::ct, {1e-3, 1e-3}}, 3000);
}

// Holds between 1e-4 and 1e-3 T take the longer holds' path as well (simulator.cpp,
// kOneStepMaxHold: Adams and the centred polar coordinates, not the one-step method in t): at
// holds 2e-4 and 5e-4 T it took fewer steps in all 72 audit runs measured (tools/plant_audit.py,
// 6 plants, ct / fxt, noise 1e-6 / 1e-3 / 1e-1 ||x0||). The double integrator under u_fxt, noise
// 1e-3 ||x0|| held 5e-4 T over 2 T (4,000 held values): 4,045 steps on this path, 7,398 on the
// one-step method (seed 7; the audit's seed 1 4,110 / 7,451), so the step bound 5,500 lies
// between; and within issue 12's 1e-7 ||x0|| of the physical-time reference (BDF in the plant's
// coordinates, fresh at every jump; the engine's phases play no part in it) over the whole
// horizon, its spread 10x below. Measured: 1.7e-11 ||x0|| (the one-step method 6.3e-9), spread
// 3.9e-10.
TEST(NoiseFidelityPlants, HoldsBetweenATenThousandthAndAThousandthOfTTakeTheLongerHoldsPath) {
  expect_steps_and_agreement({"double_integrator", ControllerKind::fxt, {1e-3, 5e-4}}, 5500);
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// The requirement's norm on the held values that do not start at a rest point (simulator.cpp,
// "The requirement's norm", Run::tune_physical): at T = 100 N0 is 6.3e-5 ||x0|| (dc motor) and
// 3.1e-3 ||x0|| (stiff) in P_T, and the absolute and transient rules of those held values asked
// for errors far below the requirement in ||x0||. The audit's cells (tools/plant_audit.py --T 100,
// noise 1e-6 ||x0|| held T/100, u_pt, run seed of its master seed 1): before the factor 7,133 /
// 6,985 steps over 2 T, over issue 12 item 2's budget 2,000 + 20 x 200 = 6,000 (the bound here);
// with it 4,318 / 5,162. Ground truth for the accuracy: the physical-time reference
// (noise_reference.hpp) at rtol 1e-13 over 15 held values after T (over the whole horizon 2 T,
// measured: 1.0e-8 / 2.5e-8 ||x0||; before 2.8e-10 / 7.6e-10); bound issue 12 item 3's
// 1e-7 ||x0||, the reference's spread 10x below it.
TEST(NoiseFidelityPlants, HeldValuesWithoutARestPointTakeTheRequirementsNormAtLongT) {
  for (const char* name : {"dc_motor", "stiff"}) {
    const Plant p = library_plant_at(name, 100.0);
    ClosedLoopSpec spec = noisy(p, ControllerKind::pt, 1e-6, 1.0);
    const std::uint64_t seed = run_seed(1, 0);
    {
      Simulator simulator(spec);
      const RunResult r = simulator.run(p.x0, seed);
      ASSERT_EQ(r.status, RunStatus::not_settled) << name << ": " << r.message;
      EXPECT_LE(r.steps, 6'000) << name;
    }
    expect_within_requirement_to(spec, p, seed, 115.0, 1e-13, name);
  }
}

// u_ct's linear region (simulator.cpp, kLinearRegionMargin): the ten-integrator chain at T = 100
// under noise 1e-3 ||x0|| held T/100 (the audit's cell, tools/plant_audit.py --T 100, run seed of
// its master seed 1) hands over at t = 0 and keeps ||x_hat / c||_d ~ 1e2..1e4 over the whole
// horizon, where u_ct = (K0 + K_T) x_hat: its held values are solved exactly instead of in the
// centred polar coordinates (there 9,365 steps, ~47 per held value, and 2.2e-4 ||x0|| off the
// reference at t = 150.5; now 238). Checked: issue 12's budget (2,000 + 20 x 200), and the
// physical-time reference over 2 T (BDF in the plant's coordinates, fresh at every jump, rtol
// 1e-14: measured 6.5e-10 ||x0||, spread 2.4e-9) within the 1e-7 ||x0||.
TEST(NoiseFidelityPlants, ContinuousLawInItsLinearRegionIsSolvedExactlyPerHeldValue) {
  const Plant p = library_plant_at("integrator_chain_10", 100.0);
  ClosedLoopSpec spec = noisy(p, ControllerKind::ct, 1e-3, 1.0);
  const std::uint64_t seed = run_seed(1, 0);
  expect_steps_at_most(spec, p, seed, 2'000 + 20 * 200);
  expect_within_requirement_to(spec, p, seed, 200.0, 1e-14, "integrator_chain_10 ct");
}

// The rest point's frame keeps its steps growing across its rebases (centred_polar_integrator.cpp,
// kRestFrameRebase: the restart takes the controller's proposed step, not the last one, which froze
// the frame's steps at their first rebase; RestPointFrameStepsGrowAcrossItsRebases above under
// u_fxt, here with the reference): the cart-pole under u_ct at T = 100, noise 1e-6 ||x0||
// held T/100 (the audit's cell, run seed of master seed 1), ~100 held values after T in the frame,
// none reaching its rest point's linearisation. Measured: 7,379 -> 6,969 steps (over the budget
// 6,000 still: ~20 turns of the focus per held value), 1.9e-8 -> 3.8e-8 ||x0|| from the
// physical-time reference over 2 T (rtol 1e-15, spread 5.6e-10).
TEST(NoiseFidelityPlants, RestPointFrameStepsGrowAcrossItsRebasesUnderTheContinuousLaw) {
  const Plant p = library_plant_at("cart_pole", 100.0);
  ClosedLoopSpec spec = noisy(p, ControllerKind::ct, 1e-6, 1.0);
  const std::uint64_t seed = run_seed(1, 0);
  expect_steps_at_most(spec, p, seed, 7'200);
  expect_within_requirement_to(spec, p, seed, 200.0, 1e-15, "cart_pole ct");
}

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// Short holds in the law's scale (simulator.cpp, kShortHoldTransients): the fast-mode plant under
// u_fxt, whose c = 1 is ~1,600 ||x0||_P, noise 1e-3 ||x0|| held 1e-4 T, over 0.1 T (1,000 held
// values: the reference's cost). Its held values' transients are ~8.6 holds long in c, so the run
// keeps the centred polar coordinates instead of the one-step method in t (over 2 T, audit seed
// 1: 835,546 -> 175,325 steps, budget 402,000). Checked: issue 12's budget over this horizon
// (2,000 + 20 x 1,000), and the physical-time reference (BDF in the plant's coordinates, fresh
// at every jump: noise_reference.hpp), which knows nothing of either path, within 1e-8 sup ||x||
// (the bound of FastModePlantAgreesRelativeToItsLargestState above: the noise swings the state
// out to ~50 ||x0||, and every method's accuracy is relative to the state it integrates), its
// spread 10x below, and within the 1e-7 ||x0||. Measured (seed 7): 9,108 steps (main
// cb290ad, the one-step method in t: 41,987 over the same horizon, over this budget of 22,000),
// worst 3.7e-8 ||x0|| = 7.8e-10 sup ||x||, spread 2.0e-8 ||x0||, reference 306,930 steps, 1.9 s.
TEST(NoiseFidelityPlants, FixedTimeLawUnderShortHoldsKeepsTheCentredCoordinatesOfItsScale) {
  const Plant& p = library_plant("fast_mode");
  ClosedLoopSpec spec = noisy(p, control::ControllerKind::fxt, 1e-3, 1e-4);
  spec.horizon = 0.1;
  spec.output.final_window = 0.05;
  const Agreement a = compare_with_reference(spec, p.x0, 7, testing::ReferenceSettings{});
  SCOPED_TRACE(describe(a));
  EXPECT_TRUE(a.reference_ok) << a.reference_failure;
  EXPECT_EQ(a.status, RunStatus::not_settled) << a.message;
  EXPECT_LE(a.run_steps, 2'000 + 20 * 1'000);
  EXPECT_LT(a.reference_spread, 1e-9 * a.sup_x);
  EXPECT_LT(a.worst, 1e-8 * a.sup_x);
  EXPECT_LT(a.worst, 1e-7 * p.x0.norm());
  // The one-step method in t on the same run (the method before it) is over this budget.
  ClosedLoopSpec one_step = spec;
  one_step.integrator.centred_short_holds = false;
  EXPECT_GT(Simulator(one_step).run(p.x0, 7).steps, 2'000 + 20 * 1'000);
}

}  // namespace
}  // namespace ptsim::simulation
