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
// that swing. Measured (max error / scale at these samples): 4x2 ct 1.2e-11, 4x2 fxt 2.1e-12
// (4.1e-11 while its BDF switch came on the initial swing, below), double integrator 4.7e-11,
// unstable oscillator 2.5e-11, fast-mode 3.9e-10; over all samples
// (every 0.01 T) 2.5e-11 / 2.1e-10 / 1.1e-10 / 5.6e-11 ||x0|| for the first four, of which the
// engine before this change, where it ran at all (before its step limit), had the same 1.1e-10
// and 5.6e-11 (double integrator, unstable oscillator) and 7.7e-11 (4x2 fxt, before pi/5).
// Steps (rtol 1e-12, horizon 2 T): each case must stay below 30,000 (the default cap 200,000 was
// reached before): measured 4,434 / 8,499 / 3,953 / 3,918 / 3,483 (2026-12-24, audit branch).
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "design/prescribed_time_design.hpp"
#include "simulation/seeds.hpp"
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
  double tolerance = 1e-9;  // of the trajectory's scale (below)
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
  // The switch to BDF at the rest point only (stiff_rest_point: |d rho/d sigma| < 0.1), not on
  // the initial swing outwards (d rho/d sigma = +1.38 at t = 0.146, where it switched before):
  // 2.1e-12 of the scale, 4.1e-11 before.
  c.back().tolerance = 1e-11;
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
    EXPECT_LE(error, c.tolerance);
    std::printf("[ %s ] steps %ld, max error / scale %.2g\n", c.name, res.steps, error);
  }
}

// A held (random) unmatched q2: amplitude 1e-3 on every component, uniform, held 0.01 T (a new
// value every 0.01, 200 over the horizon 2 T), the shipped x0 of the plant library, rtol 1e-12,
// `ptsim run` of the scenario (seed 1: run seed run_seed(1, 0)). Each jump starts a transient of
// the law near its singular point towards the held value's rest point (homogeneous size ~1e-3
// relative), ~230-260 steps per held value.
//
// The reference: tools/unmatched_reference.py on the run file (scipy Radau in physical time on the
// plant's coordinates, the law in Python), rtol 1e-12, atol 1e-16 ||x0||, which rebuilds the
// held sequence from the run's seed with its own copy of the engine's generator (SplitMix64 seed,
// std::mt19937_64, libstdc++'s uniform mapping; checked below against plant::Signal, bitwise) and
// stops at every jump k h. Its own error: at rtol 1e-10 it agrees with rtol 1e-12 to 3.3e-13
// ||x0|| (double integrator); the engine at rtol 1e-13 agrees with it to 7.5e-9 ||x0|| (triple
// integrator), the engine with graded_tolerances: false to 7.7e-10 (attitude plant), so the
// reference's error is below those. Its cost: 178,654 / 225,713 / 229,308 steps (893-1,147 per
// held value; 316 at rtol 1e-10): the transients, not the engine, set the work per held value.
//
// Tolerance: 5e-8 of the trajectory's scale max(||x0||, sup ||x||). The graded polar phase
// (simulator.cpp, "The accuracy of disturbed runs") integrates to the absolute accuracy rtol x
// scale per step, and these runs take ~5e4 steps: 5e4 x 1e-12 = 5e-8 is the accumulated bound.
// Measured, max error / scale over every sample (every 0.01 T), and in ||x0||: double integrator
// ct 8.0e-9 (1.8e-8 ||x0||), triple integrator fxt 1.4e-8 (1.5e-7 ||x0||: the run swings out to
// 12.5 ||x0||), attitude plant ct 8.8e-9 (2.0e-8 ||x0||); the error is made before T (after T
// <= 1.5e-9 ||x0||), it is the grading's: with graded_tolerances: false the triple integrator has
// 1.1e-8 ||x0|| (44,233 steps instead of 51,336), the attitude plant 7.7e-10 (78,859 steps).
// The samples checked here include the largest errors (t = 0.92 and 0.93 before the collapse).
struct HeldCase {
  const char* name;
  Matrix A, B;
  control::ControllerKind kind;
  Vector x0;
  double sup_x;               // sup ||x|| over the reference's samples
  std::vector<double> first;  // the reference's first held value xi_0 (its generator)
  std::vector<Sample> samples;
};

ClosedLoopSpec held_spec(const Matrix& A, const Matrix& B, control::ControllerKind kind) {
  ClosedLoopSpec spec = unmatched_spec(A, B, kind, 1e-3);
  spec.disturbance.signal.kind = plant::SignalKind::random;
  spec.disturbance.signal.distribution = plant::RandomDistribution::uniform;
  spec.disturbance.signal.period = 0.01;
  spec.integrator.error_estimate = false;
  return spec;
}

std::vector<HeldCase> held_cases() {
  const Matrix A_att = matrix(6, 6, {0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0, 1,
                                     0, 0, 0, 0, -1, 0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0, 0, 0, 0});
  const Matrix B_att = matrix(6, 3, {0, 0, 0, 0, 0, 0, 0, 0, 0, 0.1, 0, 0, 0, 0.05, 0, 0, 0, 0.04});
  std::vector<HeldCase> c;
  c.push_back({"double integrator ct", matrix(2, 2, {0, 1, 0, 0}), matrix(2, 1, {0, 1}),
               control::ControllerKind::ct, vec({1, 0}), 2.2424651931388833, {0.0005705862116440329, -0.000244286338933492}, {
      {0.10, {0.9567299975030154, -0.8455382199325967}},
      {0.30, {0.6558434698529662, -2.0162245339778826}},
      {0.50, {0.22873270824482558, -2.011880373222372}},
      {0.70, {-0.0461156793242184, -0.5241614350245706}},
      {0.80, {-0.05166290896385226, 0.3556213082998074}},
      {0.90, {-0.003876410067815619, 0.3645329890730109}},
      {0.92, {0.0017551013961182188, 0.19086162455202063}},
      {0.95, {0.003174533263481603, -0.08137665230236564}},
      {0.99, {-0.00012026989212472, 0.03052642129476393}},
      {1.00, {-1.3403117256743856e-08, 0.00038435710357530593}},
      {1.01, {-7.381087562608008e-08, 0.0009019696428404245}},
      {1.10, {-5.655306327643604e-09, 0.0002496757435261781}},
      {1.50, {-2.990932929096066e-08, 0.000574209257878693}},
      {2.00, {2.432856112469099e-09, -0.00016376554934719465}},
  }});
  c.push_back({"triple integrator fxt", matrix(3, 3, {0, 1, 0, 0, 0, 1, 0, 0, 0}),
               matrix(3, 1, {0, 0, 1}), control::ControllerKind::fxt, vec({1, -0.5, 0.3}),
               12.515878159363394, {0.0005705862116440329, -0.000244286338933492, 0.00048669432190724}, {
      {0.10, {0.9370877221069657, -0.8842034889805985, -7.21807648279032}},
      {0.30, {0.5912114856584165, -2.4767085224212693, -4.326681441664}},
      {0.50, {0.12887482833658248, -1.5624159645302556, 12.05601538000642}},
      {0.70, {0.019277112214280752, -0.050754846306774834, -1.4756751534690695}},
      {0.80, {0.004987765705079877, -0.16356462044183206, 2.2536645077957784}},
      {0.90, {9.21978315670704e-05, -0.011638248873869755, 0.6783688969934217}},
      {0.92, {-6.681112828398312e-07, 0.00021557207085789554, -0.13918746333924428}},
      {0.95, {3.440361434149917e-06, -0.0007093192711866221, -0.0073948622915587245}},
      {0.99, {-1.6876368556970009e-06, 0.00040888243017952824, 0.005204793857534173}},
      {1.00, {-2.0201841877638544e-06, 0.0004991109049693926, -0.0005160393149713628}},
      {1.01, {4.216211467767278e-06, -0.0009000394625725165, -0.014036835288630225}},
      {1.10, {-5.046744054051136e-06, 0.0009962139985091618, 0.057700793320303305}},
      {1.50, {2.1596056024482022e-06, -0.00061143642426707, 0.015731656494941026}},
      {2.00, {-3.3507506117475793e-06, 0.0007162583150977774, 0.005435781731184806}},
  }});
  c.push_back({"attitude plant ct", A_att, B_att, control::ControllerKind::ct,
               vec({0.1, -0.05, 0, 0, 0, 0.02}), 0.2507022338445023, {0.0005705862116440329, -0.000244286338933492, 0.00048669432190724, 3.904427919779294e-05, -0.0005519803209076532, -0.0005345453256451116}, {
      {0.10, {0.09563882285578036, -0.04784294316045828, 0.0016851548167040311, -0.08454312281887592, 0.0422693321529458, 0.013770052686856684}},
      {0.30, {0.06552289775779369, -0.03278275221718952, 0.0031272261796118682, -0.20158816519661796, 0.10082954242525718, 0.0008786827191593773}},
      {0.50, {0.02284803267994473, -0.011436263077466388, 0.0022295644665676607, -0.20109364352814996, 0.10065749544111931, -0.008647808460422587}},
      {0.70, {-0.004610213181833412, 0.002309518430158064, 0.0003618596028778619, -0.052393869434341135, 0.026093271183705035, -0.007812169863982369}},
      {0.80, {-0.00521317100669561, 0.0025854045744047784, -0.00013775747969460193, 0.03567399469204433, -0.01773075158372521, -0.0022618772835143347}},
      {0.90, {-0.00040029756787576354, 0.00018000302859525304, -8.734679840473039e-05, 0.0368614541876305, -0.017914798581800687, 0.0023422508961721874}},
      {0.92, {0.0001632727816107137, -0.00010152087334798428, -2.9587374610899612e-05, 0.019539956033949913, -0.009183055329558642, 0.002086587002700574}},
      {0.95, {0.0003337178646967824, -0.0001526476898004778, 9.614052845323777e-06, -0.007993957194573329, 0.003985341687815876, 0.0006790157398909514}},
      {0.99, {-1.110197545444384e-05, 2.9484365528136946e-06, 1.2763043655275092e-07, 0.0024770309256505305, -0.0003814291276814892, -0.0008880471259444042}},
      {1.00, {-1.877102543616652e-08, 1.1419257827129692e-07, 4.413039967666143e-08, 8.033579249286537e-05, -0.00036657470529798467, -0.00013118721481056094}},
      {1.01, {5.15464055279651e-07, -9.041756112743264e-07, 6.601001994544351e-07, -0.0005168786553361417, 0.0009047573624679767, -0.0006607529081364632}},
      {1.10, {4.01341008547682e-09, 2.0288330427781595e-07, -1.7950860918222281e-07, -8.45800647195759e-06, -0.00043308890185177965, 0.0003829432497438415}},
      {1.50, {-6.974927049326579e-07, -8.695707106550293e-07, -1.05754835436148e-06, 0.0006314991697462055, 0.0007799505939346192, 0.0009477282264325343}},
      {2.00, {-7.779729153606271e-07, 5.511883437727167e-07, -4.798621416608069e-07, 0.000837517975146047, -0.0005935590558111449, 0.000515839323835222}},
  }});
  return c;
}

TEST(UnmatchedDisturbance, HeldRandomQ2FollowsTheReference) {
  const std::uint64_t seed = run_seed(1, 0);  // `ptsim run`'s first run, seed: 1
  for (const HeldCase& c : held_cases()) {
    SCOPED_TRACE(c.name);
    const ClosedLoopSpec spec = held_spec(c.A, c.B, c.kind);
    // The reference integrated the engine's held sequence: its first value, bitwise.
    plant::Signal q2(seeded(spec.disturbance.signal, seed, SeedStream::disturbance), c.A.rows());
    q2.prepare(spec.horizon);
    Vector xi0(c.A.rows());
    q2.value(0.0, xi0);
    for (Eigen::Index i = 0; i < xi0.size(); ++i)
      EXPECT_EQ(xi0[i], c.first[static_cast<std::size_t>(i)]) << "component " << i;
    const RunResult res = make_simulator(spec)->run(c.x0, seed);
    ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
    // Measured 47,485 / 51,027 / 50,416 steps; the default cap is 200,000.
    EXPECT_LT(res.steps, 100000);
    const double scale = std::max(c.x0.norm(), c.sup_x);
    double error = 0.0;
    for (const Sample& s : c.samples) {
      const auto k = static_cast<Eigen::Index>(std::lround(s.t / spec.output.sample_period));
      ASSERT_NEAR(res.t[k], s.t, 1e-15);
      Vector ref(static_cast<Eigen::Index>(s.x.size()));
      for (std::size_t i = 0; i < s.x.size(); ++i) ref[static_cast<Eigen::Index>(i)] = s.x[i];
      error = std::max(error, (res.x.col(k) - ref).norm() / scale);
    }
    EXPECT_LE(error, 5e-8);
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
