// Unmatched disturbances near the origin (engine/simulation/simulator.cpp, "Unmatched
// disturbances near the origin"): under q2 outside range(B) the law cannot cancel, the state
// tracks a moving rest point of size ~T ||q2|| / ||x0||, stiff for Adams in the polar time, and
// passes through x = 0 where q2 crosses zero. Before, these runs stopped at the step limit (the
// 4x2 plant at t = 3 pi / 5, fxt at pi / 5; the unstable oscillator at t = 1.26, the fast-mode
// plant at t = 1.00-1.05); now they must reach the horizon, and their trajectory must follow an
// independent reference.
//
// The reference is a second method: tools/unmatched_reference.py, scipy's Radau in physical time
// on the plant's own coordinates, x' = A x + B u(x) + g sin 5t, with the law evaluated in Python
// (tools/disturbed_reference.py's Law: no polar coordinates, no regularised time, no code of the
// engine) on the gains of the same design, rtol 1e-12, atol 1e-16 ||x0||. At the zeros of q2 met
// near x = 0 it skips +-1e-6 T (+-1e-5 T on the fast-mode plant, where Radau needs more room):
// there the law's time scale collapses and no method in t steps through (t + h = t); the
// loop's contraction forgets the skip long before the next sample (1e-6 vs 1e-7: samples
// unchanged to 4.8e-15 ||x0||). Its own error: at rtol 1e-11 / atol 1e-15 it agrees with the
// values below to 3.7e-12 ||x0|| (4x2, ct). The samples compared are the engine's at
// t = 0.5 ... 2.0, including the two on either side of each zero of q2 (0.62 / 0.63, 1.25 / 1.26,
// 1.88 / 1.89: after the passage through x = 0, so a wrong exit from the origin shows there).
//
// Tolerance: 1e-9 of the trajectory's scale max(||x0||, sup ||x||), the requirement of
// disturbed_reference_test.cpp for matched runs (the run's accuracy is ~rtol ||x0|| per step of
// the graded polar phase; its global error on these plants at rtol 1e-12 is measured below).
// The fast-mode plant swings out to 5.5e6 ||x0|| before T (its gains are ~1e8): its scale is
// that swing. Measured (max error / scale at these samples): 4x2 ct 1.2e-11, 4x2 fxt 4.1e-11,
// double integrator 4.7e-11, unstable oscillator 2.5e-11, fast-mode 3.9e-10; over all samples
// (every 0.01 T) 2.5e-11 / 2.1e-10 / 1.1e-10 / 5.6e-11 ||x0|| for the first four, of which the
// engine before this change, where it ran at all (before its step limit), had the same 1.1e-10
// and 5.6e-11 (double integrator, unstable oscillator) and 7.7e-11 (4x2 fxt, before pi/5).
// Steps (rtol 1e-12, horizon 2 T): each case must stay below 30,000 (the default cap 200,000 was
// reached before): measured 4,495 / 9,612 / 4,020 / 3,989 / 3,726.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "design/prescribed_time_design.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

struct Sample {
  double t;
  std::vector<double> x;
};

struct Case {
  const char* name;
  ClosedLoopSpec spec;
  Vector x0;
  double sup_x;  // sup ||x|| over the reference's samples (every 0.01 T)
  std::vector<Sample> samples;
};

Matrix matrix(Eigen::Index rows, Eigen::Index cols, std::initializer_list<double> values) {
  Matrix M(rows, cols);
  auto it = values.begin();
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = 0; j < cols; ++j) M(i, j) = *it++;
  return M;
}

// u = `kind` on the engine's design of (A, B) at T = 1, q2 = g sin 5t on every component (unmatched),
// horizon 2, samples every 0.01 (the reference ran on the `ptsim run` file of the same scenario:
// plant, law, x0 and q2 as here, the engine's design).
ClosedLoopSpec unmatched_spec(const Matrix& A, const Matrix& B, control::ControllerKind kind,
                              double g) {
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, 1.0);
  spec.controller.kind = kind;
  spec.horizon = 2.0;
  spec.output.sample_period = 0.01;
  spec.disturbance.matched = false;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(A.rows(), g);
  spec.disturbance.signal.frequency = 5.0;
  spec.disturbance.signal.phase = 0.0;
  return spec;
}

const Matrix kMimoA = matrix(4, 4, {0, 1, 0, 0, 2, 0, 1, 0, 0, 0, 0, 1, 1, 0, -3, 0.5});
const Matrix kMimoB = matrix(4, 2, {0, 0, 1, 0, 0, 0, 0, 1});

Vector vec(std::initializer_list<double> v) {
  Vector x(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double e : v) x[i++] = e;
  return x;
}

std::vector<Case> cases() {
  const Vector mimo_x0 = vec({0.3, -0.2, 0.1, 0.4});
  const double mimo_g = 0.01 * mimo_x0.norm();
  const Matrix A2 = matrix(2, 2, {0, 1, 0, 0}), B2 = matrix(2, 1, {0, 1});
  std::vector<Case> c;
  // The audit's 4x2 plant, q2 = 0.01 ||x0|| sin 5t on every component.
  c.push_back({"4x2 ct", unmatched_spec(kMimoA, kMimoB, control::ControllerKind::ct, mimo_g),
               mimo_x0, 0.7045076739918569, {
      {0.50, {0.0481308780770643, -0.5198670220588921, 0.0695290552314229, -0.37821049147442243}},
      {0.62, {-0.0014486939247052204, -0.29048920359952246, 0.02568629862509552, -0.3314137379076828}},
      {0.63, {-0.00423382638384929, -0.2666304363853896, 0.022425940614079706, -0.320660297782595}},
      {1.00, {-2.2402654257682445e-05, 0.009601962355847486, -3.074943901007825e-05, 0.010080241355948347}},
      {1.25, {-1.2925891651516646e-08, 0.0001856238427547636, -1.2925891651516694e-08, 0.00018562384275476362}},
      {1.26, {3.1504754849430198e-09, -9.022000448463924e-05, 3.1504754849430305e-09, -9.022000448463926e-05}},
      {1.50, {9.996411282891254e-06, -0.005099433040043408, 9.996411282891291e-06, -0.005099433040043407}},
      {1.88, {7.207113182260645e-09, -0.00013860877208731457, 7.20711318226067e-09, -0.00013860877208731463}},
      {1.89, {-7.087943247865047e-09, 0.0001353224018580199, -7.087943247865072e-09, 0.00013532240185801987}},
      {2.00, {-3.3166688823800018e-06, 0.002928302986250271, -3.3166688823800136e-06, 0.002928302986250271}}}});
  c.push_back({"4x2 fxt", unmatched_spec(kMimoA, kMimoB, control::ControllerKind::fxt, mimo_g),
               mimo_x0, 1.2432919597929715, {
      {0.50, {-0.000763694045272506, 0.17293465063537114, -0.0012772571216308275, 0.11083015346203012}},
      {0.62, {6.543144962530141e-09, -0.00022931893198113037, 6.543144962530167e-09, -0.00022931893198113037}},
      {0.63, {-2.6294325959279694e-10, 4.57356420790223e-05, -2.62943259592798e-10, 4.57356420790223e-05}},
      {1.00, {-3.461751815775517e-06, 0.005262346909399018, -3.46175181577553e-06, 0.005262346909399018}},
      {1.25, {-4.166135214944569e-09, 0.0001829850238987321, -4.1661352149445836e-09, 0.00018298502389873215}},
      {1.26, {1.0517085685079336e-09, -9.146810865468518e-05, 1.0517085685079373e-09, -9.146810865468517e-05}},
      {1.50, {3.294400962719242e-06, -0.005125325435121423, 3.2944009627192547e-06, -0.005125325435121423}},
      {1.88, {2.3229531696129618e-09, -0.00013663791950123261, 2.3229531696129704e-09, -0.00013663791950123261}},
      {1.89, {-2.3660891330624196e-09, 0.00013719423240346178, -2.3660891330624283e-09, 0.00013719423240346178}},
      {2.00, {-1.1030908902056595e-06, 0.0029626827355399396, -1.1030908902056635e-06, 0.0029626827355399396}}}});
  // The double integrator from (1, 0), q2 = 0.01 sin 5t.
  c.push_back({"double integrator ct", unmatched_spec(A2, B2, control::ControllerKind::ct, 0.01),
               vec({1, 0}), 2.2439812584487346, {
      {0.50, {0.23217859963542387, -2.018049132047944}},
      {0.62, {0.029000317513870666, -1.2832585724266692}},
      {0.63, {0.01658958678356291, -1.1987182056394419}},
      {1.00, {-6.645657329131069e-06, 0.009536940493895484}},
      {1.25, {-1.010248873143067e-08, 0.00033483536431149505}},
      {1.26, {2.5361524483604723e-09, -0.0001666308323164327}},
      {1.50, {7.96080418201862e-06, -0.009350140797692827}},
      {1.88, {5.632931973918678e-09, -0.0002500271842236635}},
      {1.89, {-5.7057458045795126e-09, 0.00024993187883670735}},
      {2.00, {-2.661660705105021e-06, 0.005399063237498211}}}});
  // An unstable oscillator (eigenvalues 1 +- 2i) under pt, q2 = 1e-3 sin 5t.
  c.push_back({"unstable oscillator pt",
               unmatched_spec(matrix(2, 2, {1, 2, -2, 1}), B2, control::ControllerKind::pt, 1e-3),
               vec({1, 0}), 2.010487222625717, {
      {0.50, {-0.07523903205687539, -0.9525819778446313}},
      {0.62, {-0.17652261447355463, 0.2493734382104188}},
      {0.63, {-0.1724018262768175, 0.3364121499458257}},
      {1.00, {-3.1823665779834134e-08, 0.0004830636111882172}},
      {1.25, {-3.759845521179055e-11, 1.6595289939486926e-05}},
      {1.26, {9.64983925817557e-12, -8.404085865339896e-06}},
      {1.50, {3.0044530450912534e-08, -0.00046895946962559256}},
      {1.88, {2.0964241911982894e-11, -1.2391952776115622e-05}},
      {1.89, {-2.1709624534318358e-11, 1.2605390624882938e-05}},
      {2.00, {-1.0103893014007632e-08, 0.0002719376796593584}}}});
  // The fast-mode plant A = [[-1e4, 1], [0, 0]] from (1, 1), q2 = 1e-3 sin 5t.
  c.push_back({"fast mode ct",
               unmatched_spec(matrix(2, 2, {-1e4, 1, 0, 0}), B2, control::ControllerKind::ct, 1e-3),
               vec({1, 1}), 12742376.027939511, {
      {0.50, {-191.74540014658552, -1911938.9997472297}},
      {0.62, {254.19007683100375, 2543208.1114391997}},
      {0.63, {264.9295078140263, 2650135.458964748}},
      {1.00, {-1.2373368041329311e-11, 0.0009588005775784102}},
      {1.25, {-1.4818239242738163e-14, 3.3179072828799566e-05}},
      {1.26, {3.8186738042434756e-15, -1.6813860017266823e-05}},
      {1.50, {2.485847928275071e-11, -0.0009376517286564284}},
      {1.88, {2.1359330410009602e-10, -2.272155656607509e-05}},
      {1.89, {-8.643123857775137e-15, 2.5219275269157414e-05}},
      {2.00, {-5.410129756345785e-12, 0.0005439669072244692}}}});
  return c;
}

TEST(UnmatchedDisturbance, RunsReachTheHorizonAndFollowTheReference) {
  for (const Case& c : cases()) {
    SCOPED_TRACE(c.name);
    const RunResult res = make_simulator(c.spec)->run(c.x0, 1);
    ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
    EXPECT_LT(res.steps, 30000);
    const double scale = std::max(c.x0.norm(), c.sup_x);
    double error = 0.0;
    for (const Sample& s : c.samples) {
      // The engine's sample k is at k * 0.01 exactly.
      const auto k = static_cast<Eigen::Index>(std::lround(s.t / c.spec.output.sample_period));
      ASSERT_NEAR(res.t[k], s.t, 1e-15);
      Vector ref(static_cast<Eigen::Index>(s.x.size()));
      for (std::size_t i = 0; i < s.x.size(); ++i) ref[static_cast<Eigen::Index>(i)] = s.x[i];
      error = std::max(error, (res.x.col(k) - ref).norm() / scale);
    }
    EXPECT_LE(error, 1e-9);
    std::printf("[ %s ] steps %ld, max error / scale %.2g\n", c.name, res.steps, error);
  }
}

// A run depends on its own data only: on one simulator, a run after another is bitwise the run
// on a fresh one (the runs of a sweep share a simulator per thread). The polar phase's BDF is a
// fresh CVODE memory at every switch: re-initialising the one an earlier run had used left
// something of that run in it, and in a 12-run sweep of the fast-mode plant three runs (which
// ones depended on the thread count) failed with CV_CONV_FAILURE. The pair is the first two runs
// of that sweep's pt cell (||x0|| 29, then 0.04).
TEST(UnmatchedDisturbance, RunAfterAnotherRunIsBitwiseTheFreshRun) {
  const ClosedLoopSpec spec = unmatched_spec(matrix(2, 2, {-1e4, 1, 0, 0}), matrix(2, 1, {0, 1}),
                                             control::ControllerKind::pt, 1e-3);
  const Vector first = vec({-24.850355114320877, 15.046279230360806});
  const Vector second = vec({0.034141478286600115, 0.01974995647396372});
  const RunResult fresh = make_simulator(spec)->run(second, 2);
  auto shared = make_simulator(spec);
  const RunResult before = shared->run(first, 1);
  const RunResult after = shared->run(second, 2);
  EXPECT_EQ(before.status, RunStatus::not_settled) << before.message;
  ASSERT_EQ(fresh.status, RunStatus::not_settled) << fresh.message;
  EXPECT_EQ(after.status, fresh.status) << after.message;
  EXPECT_EQ(after.steps, fresh.steps);
  ASSERT_EQ(after.x.cols(), fresh.x.cols());
  EXPECT_TRUE((after.x.array() == fresh.x.array()).all());
}

}  // namespace
}  // namespace ptsim::simulation
