// Tests of the sampled-data loop (simulation/sampled_simulator.hpp) with the explicit and the
// consistent discretization (control/sampled_feedback.hpp), delay-free and with the sampled
// predictor. Ground truths:
//  - Theorem thm:PT_hom_control / thm:PT_predictor: the continuous loop settles at exactly T
//    (T + tau); the consistent scheme must land at the first sampling instant >= T (+ tau);
//  - the identity y_k = x_{k+N} of the sampled predictor in the nominal loop (exact ZOH algebra);
//  - the paper's counter-example after Theorem thm:PT_predictor (phi != 0);
//  - a second method for the plant: exact ZOH steps written out in the test vs CVODE;
//  - the continuous closed form (control::HomogeneousFlow) for the sampled trajectory;
//  - on n >= 3 plants (triple integrator, a seeded random n = 4 pair, the cart-pole) designed by
//    ptsim: the ZOH recursion of the run's own inputs with a Taylor-series ZOH in long double
//    (independent of math::zero_order_hold's Pade exponential), the open-loop least-norm landing
//    sequence solved in long double, and the continuous loop (CVODE) for the first input.
// Tolerances are stated per test with their reason.

#include "simulation/sampled_simulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "math/homogeneous_norm.hpp"
#include "math/zero_order_hold.hpp"
#include "simulation/nominal_closed_form.hpp"

#include <unsupported/Eigen/MatrixFunctions>

namespace ptsim::simulation {
namespace {

ClosedLoopSpec sampled_spec(const design::PrescribedTimeDesign& d, SamplingScheme scheme,
                            double h, double tau = 0.0) {
  ClosedLoopSpec spec;
  spec.design = d;
  spec.controller.kind = control::ControllerKind::ct;
  spec.sampling = {scheme, h};
  spec.delay.tau = tau;
  spec.horizon = 1.5 * d.T + tau;
  spec.output.sample_period = h;  // one dense sample per instant: x.col(k) = x(t_k)
  spec.output.final_window = 0.1 * d.T;
  return spec;
}

std::vector<Vector> initial_states() {
  std::vector<Vector> out;
  Vector a(2), b(2);
  a << 0.2, 0;
  b << 0.7, 0;
  out.push_back(a);
  out.push_back(b);
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  for (double magnitude : {1e-3, 1.0, 1e3, 1e5}) {
    Vector x(2);
    x << g(rng), g(rng);
    out.push_back(magnitude * x / x.norm());
  }
  return out;
}

// The consistent scheme on the paper's oscillator, T = 1, h = 0.01: the state is at machine
// precision from t = k_land h = 1.00 on (required: 1e-15 ||x0|| at T + h = 1.01; the
// landing phase reaches it one sample earlier, at the first instant >= T), and not before: at
// 0.99 it is still a finite fraction of ||x0||. Level 1e-15 ||x0||: the landing step cancels
// O(||x0||) terms, leaving a few ulps (measured ~3e-18 ||x0||). Homogeneity makes the loop
// invariant under x0 -> s x0, so magnitudes up to 1e5 behave alike.
TEST(SampledSimulator, ConsistentSchemeLandsOnTheOriginAtTheFirstInstantAfterT) {
  const auto d = design::paper_oscillator_design(1.0);
  SampledSimulator sim(sampled_spec(d, SamplingScheme::consistent, 0.01));
  for (const Vector& x0 : initial_states()) {
    const RunResult res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled) << res.message;
    EXPECT_EQ(res.settling_time, 1.0) << "x0 = " << x0.transpose();
    ASSERT_EQ(res.t.size(), 151);
    EXPECT_GT(res.x.col(99).norm(), 1e-3 * x0.norm()) << "not at the origin before T";
    for (Eigen::Index k = 100; k < res.t.size(); ++k)
      EXPECT_LE(res.x.col(k).norm(), 1e-15 * x0.norm()) << "t = " << res.t[k];
  }
}

// Before the landing phase the consistent scheme follows the continuous closed loop to first
// order in h: each receding-horizon plan lands on the flow from the current state nn samples
// ahead, but only its first input is applied, so the state drifts along the flow by O(h) in time
// (the landing phase then removes the drift). Ground truth: the continuous trajectory from x0
// (HomogeneousFlow, exact). Measured max ||x_k - x(t_k)|| / ||x0|| over t <= 0.9: 0.73 h for
// h = 0.01 and 0.74 h for h = 0.005: first order (ratio 2 when h halves); bound 1.0 h.
TEST(SampledSimulator, ConsistentSchemeFollowsTheContinuousTrajectory) {
  const auto d = design::paper_oscillator_design(1.0);
  double previous = 0;
  for (double h : {0.01, 0.005}) {
    SampledSimulator sim(sampled_spec(d, SamplingScheme::consistent, h));
    Vector x0(2);
    x0 << 0.2, 0;
    const RunResult res = sim.run(x0, 1);
    double worst = 0;
    for (Eigen::Index k = 0; res.t[k] <= 0.9 + 1e-12; ++k)
      worst = std::max(worst, (res.x.col(k) - nominal_closed_form(d, x0, res.t[k])).norm());
    worst /= x0.norm();
    EXPECT_LT(worst, 1.0 * h) << "h = " << h;
    if (previous > 0) {
      EXPECT_NEAR(worst / previous, 0.5, 0.1) << "not first order in h";
    }
    previous = worst;
  }
}

// The explicit scheme (hold u_ct(x_k)) stalls in an O(h) neighbourhood: the law has degree 0 at
// the origin, so each held input overshoots by O(h). Measured residual sup ||x|| over the last
// 0.1 T: 5.8 h ||x0|| for h = 0.01; halving h halves it (ratio 2 +- 0.5), which is what O(h)
// means; the consistent scheme's residual is 0 on the same window.
TEST(SampledSimulator, ExplicitSchemeStallsAtOrderH) {
  const auto d = design::paper_oscillator_design(1.0);
  Vector x0(2);
  x0 << 0.2, 0;
  std::vector<double> residual;
  for (double h : {0.01, 0.005}) {
    SampledSimulator sim(sampled_spec(d, SamplingScheme::explicit_hold, h));
    const RunResult res = sim.run(x0, 1);
    EXPECT_EQ(res.status, RunStatus::not_settled);
    const double rel = res.final_residual / (h * x0.norm());
    EXPECT_GT(rel, 0.5) << "h = " << h;
    EXPECT_LT(rel, 20.0) << "h = " << h;
    residual.push_back(res.final_residual);
  }
  EXPECT_NEAR(residual[0] / residual[1], 2.0, 0.5);
}

// A MIMO pair (n = 3, m = 2, controllability index 2) designed by ptsim at T = 3, h = 0.03: the
// consistent scheme lands at k_land h = 3 (least-norm inputs, R_2 is 3 x 4). Level 1e-13 ||x0||:
// rounding of the landing step (measured ~1e-16).
TEST(SampledSimulator, ConsistentSchemeLandsForAMimoDesign) {
  Matrix A(3, 3), B(3, 2);
  A << 0.2, 1, 0, -1, 0, 0.5, 0.3, 0, -0.4;
  B << 0, 0, 1, 0, 0, 1;
  const auto d = design::design_prescribed_time(A, B, 3.0);
  SampledSimulator sim(sampled_spec(d, SamplingScheme::consistent, 0.03));
  Vector x0(3);
  x0 << 1, -2, 0.5;
  const RunResult res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::settled);
  EXPECT_EQ(res.settling_time, 100 * 0.03);
  for (Eigen::Index k = 100; k < res.t.size(); ++k)
    EXPECT_LE(res.x.col(k).norm(), 1e-13 * x0.norm()) << "t = " << res.t[k];
  EXPECT_GT(res.x.col(99).norm(), 1e-4 * x0.norm());
}

// The paper's delay experiment: tau = 0.5 = 50 h, h = 0.01, T = 1, x0 = (0.2, 0) and (0.7, 0):
// the predictor equals the future state, y_k = x_{k+N} (exact ZOH algebra; tolerance 1e-13
// ||x0||: the predictor sum accumulates N = 50 products of O(||x0||) terms), and x lands at
// k_land h + tau = 1.5.
TEST(SampledSimulator, SampledPredictorSettlesAtTPlusTau) {
  const auto d = design::paper_oscillator_design(1.0);
  const double h = 0.01, tau = 0.5;
  SampledSimulator sim(sampled_spec(d, SamplingScheme::consistent, h, tau));
  for (double a : {0.2, 0.7}) {
    Vector x0(2);
    x0 << a, 0;
    const RunResult res = sim.run(x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled);
    EXPECT_EQ(res.settling_time, 1.5);
    ASSERT_EQ(res.y.cols(), res.t.size());
    const Eigen::Index N = 50;
    for (Eigen::Index k = 0; k + N < res.t.size(); ++k)
      EXPECT_LT((res.y.col(k) - res.x.col(k + N)).norm(), 1e-13 * x0.norm()) << "t = " << res.t[k];
    EXPECT_GT(res.x.col(149).norm(), 1e-3 * x0.norm()) << "not at the origin before T + tau";
  }
}

// The counter-example after Theorem thm:PT_predictor: with phi = const != 0, x0* = -e^{-A tau}
// integral e^{-A theta} B phi gives y0 = 0 and x(tau) = 0 (settles at tau), while 2 x0* gives
// y0 = -integral != 0 and settles at T + tau: two non-zero initial states, two settling times.
// (The integral is the sampled one, sum_j Ad^{j-1} Bd phi, exact for the held phi.)
TEST(SampledSimulator, NonzeroInitialControlBreaksTheConstantSettlingTime) {
  const auto d = design::paper_oscillator_design(1.0);
  const double h = 0.01, tau = 0.5;
  auto spec = sampled_spec(d, SamplingScheme::consistent, h, tau);
  spec.delay.initial_control = InitialControlKind::constant;
  spec.delay.phi_value = Vector::Constant(1, 1.0);
  const auto zoh = math::zero_order_hold(d.A, d.B, h);
  Vector integral = Vector::Zero(2);
  Matrix Ad_pow = Matrix::Identity(2, 2);
  for (int j = 1; j <= 50; ++j) {
    integral += Ad_pow * zoh.Bd * 1.0;
    Ad_pow = zoh.Ad * Ad_pow;
  }
  const Vector x_star = -Ad_pow.inverse() * integral;  // Ad^50 = e^{A tau}
  SampledSimulator sim(spec);
  const RunResult one = sim.run(x_star, 1), two = sim.run(2 * x_star, 1);
  ASSERT_EQ(one.status, RunStatus::settled);
  ASSERT_EQ(two.status, RunStatus::settled);
  EXPECT_EQ(one.settling_time, 0.5);
  EXPECT_EQ(two.settling_time, 1.5);
}

// Second method for the plant: with a matched constant disturbance the simulator integrates with
// CVODE between instants; the same loop written out with exact ZOH steps (the disturbance is one
// more constant input) must agree up to T. Tolerance 2e-10 ||x0||: CVODE at rtol 1e-12 restarted
// at each of 100 instants accumulates ~4e-11 ||x0|| (measured). After T the explicit law
// chatters at the origin, where its degree-0 discontinuity amplifies any difference to O(h):
// there the two methods legitimately part, so they are compared on [0, T].
TEST(SampledSimulator, CvodeBetweenInstantsAgreesWithExactZohForAConstantDisturbance) {
  const auto d = design::paper_oscillator_design(1.0);
  const double h = 0.01, dist = 0.3;
  auto spec = sampled_spec(d, SamplingScheme::explicit_hold, h);
  spec.disturbance.signal.kind = plant::SignalKind::constant;
  spec.disturbance.signal.amplitude = Vector::Constant(1, dist);
  Vector x0(2);
  x0 << 0.7, 0;
  SampledSimulator sim(spec);
  const RunResult res = sim.run(x0, 1);
  ASSERT_NE(res.status, RunStatus::solver_failure) << res.message;
  EXPECT_GT(res.rhs_evaluations, 0) << "the CVODE path was not used";

  auto law = control::make_controller(spec.controller, {d.K0, d.KT, d.PT, d.Gd, d.T});
  control::ControllerWorkspace ws = law->make_workspace();
  law->reset(x0, ws);
  const auto zoh = math::zero_order_hold(d.A, d.B, h);
  Vector x = x0, u(1);
  double worst = 0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    if (res.t[k] <= 1.0) worst = std::max(worst, (res.x.col(k) - x).norm());
    law->control(k * h, x, u, ws);
    x = zoh.Ad * x + zoh.Bd * (u + Vector::Constant(1, dist));
  }
  EXPECT_LT(worst, 2e-10 * x0.norm());
}

// The matched disturbance B sin(5 t) of the paper's delay experiment becomes unmatched for the
// predictor (e^{A tau} B sin(5 t), eq. system_y_pert): it is not rejected (no settling), only
// ISS holds, so the residual is bounded. Bound: 10 x the disturbance amplitude (measured 0.68
// for x0 = (0.2, 0) and 0.42 for (0.7, 0), amplitude 1).
TEST(SampledSimulator, MatchedDisturbanceIsNotRejectedWithADelay) {
  const auto d = design::paper_oscillator_design(1.0);
  auto spec = sampled_spec(d, SamplingScheme::consistent, 0.01, 0.5);
  spec.horizon = 2.0;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Constant(1, 1.0);
  spec.disturbance.signal.frequency = 5.0;
  SampledSimulator sim(spec);
  for (double a : {0.2, 0.7}) {
    Vector x0(2);
    x0 << a, 0;
    const RunResult res = sim.run(x0, 1);
    EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
    EXPECT_GT(res.final_residual, 1e-3);
    EXPECT_LT(res.final_residual, 10.0);
  }
}

// Statistics are taken at the instants, so they do not depend on whether samples are kept.
TEST(SampledSimulator, OutcomesDoNotDependOnKeptSamples) {
  const auto d = design::paper_oscillator_design(1.0);
  auto spec = sampled_spec(d, SamplingScheme::consistent, 0.01);
  spec.output.sample_period = 0.001;
  SampledSimulator with(spec);
  spec.output.keep_samples = false;
  SampledSimulator without(spec);
  Vector x0(2);
  x0 << 0.3, -0.1;
  const RunResult a = with.run(x0, 5), b = without.run(x0, 5);
  EXPECT_EQ(a.settling_time, b.settling_time);
  EXPECT_EQ(a.final_residual, b.final_residual);
  EXPECT_EQ(a.max_abs_u, b.max_abs_u);
  ASSERT_EQ(a.epsilon_settling_times.size(), b.epsilon_settling_times.size());
  for (std::size_t j = 0; j < a.epsilon_settling_times.size(); ++j) {  // NaN: level not reached
    const double ta = a.epsilon_settling_times[j], tb = b.epsilon_settling_times[j];
    EXPECT_TRUE(ta == tb || (std::isnan(ta) && std::isnan(tb))) << ta << " vs " << tb;
  }
  EXPECT_EQ(b.t.size(), 0);
}

// The epsilon-settling times of a sampled run, against a direct computation from the kept
// samples: r(t_k) = ||x_k/||x0|| ||_d by a separate HomogeneousNorm (cold start, the solver's
// own definition, eq. hom_norm_Rn), then inf{t_k : r(t_j) <= eps for all j >= k}. The loop takes
// r from the feedback's own norm evaluation when the measurement is the state and c = ||x0||
// (nominal ct, explicit or consistent), from the norm's bracket once that is below every level,
// and solves for it otherwise (noise; fxt with ||x0|| < 1, whose c = 1): every path must give
// the same times. Exact equality: the times are sampling instants, and the two norm values
// differ by <= 1e-14 relative, which cannot move a comparison unless r is that close to a level
// (the levels 1e-3, 1e-6, 1e-9, 1e-12 are crossed between instants).
TEST(SampledSimulator, EpsilonSettlingTimesAgreeWithAnIndependentNormOfTheSamples) {
  const auto d = design::paper_oscillator_design(1.0);
  const math::HomogeneousNorm norm(math::Dilation(d.Gd), d.PT);
  struct Case {
    const char* name;
    SamplingScheme scheme;
    control::ControllerKind kind;
    double magnitude, noise;
  };
  for (const Case c : {Case{"consistent ct", SamplingScheme::consistent, control::ControllerKind::ct, 0.2, 0},
                       Case{"consistent ct large", SamplingScheme::consistent, control::ControllerKind::ct, 1e3, 0},
                       Case{"consistent ct noise", SamplingScheme::consistent, control::ControllerKind::ct, 0.7, 1e-4},
                       Case{"consistent fxt", SamplingScheme::consistent, control::ControllerKind::fxt, 0.2, 0},
                       Case{"explicit ct", SamplingScheme::explicit_hold, control::ControllerKind::ct, 0.7, 0}}) {
    ClosedLoopSpec spec = sampled_spec(d, c.scheme, 0.01);
    spec.controller.kind = c.kind;
    spec.output.epsilons = {1e-3, 1e-6, 1e-9, 1e-12};
    if (c.noise > 0) {
      spec.noise.signal.kind = plant::SignalKind::random;
      spec.noise.signal.amplitude = Vector::Constant(2, c.noise);
      spec.noise.signal.period = 0.01;
    }
    SampledSimulator sim(spec);
    Vector x0(2);
    x0 << c.magnitude, 0.3 * c.magnitude;
    const RunResult res = sim.run(x0, 5);
    ASSERT_NE(res.status, RunStatus::solver_failure) << c.name << ": " << res.message;
    const double N0 = std::sqrt(x0.dot(d.PT * x0));
    ASSERT_EQ(res.t.size(), 151) << c.name;
    for (std::size_t j = 0; j < res.epsilons.size(); ++j) {
      double since = std::numeric_limits<double>::quiet_NaN();
      for (Eigen::Index k = 0; k < res.t.size(); ++k) {
        const double r = norm.evaluate(Vector(res.x.col(k) / N0)).value;
        if (r <= res.epsilons[j]) {
          if (std::isnan(since)) since = res.t[k];
        } else {
          since = std::numeric_limits<double>::quiet_NaN();
        }
      }
      if (std::isnan(since)) {
        EXPECT_TRUE(std::isnan(res.epsilon_settling_times[j])) << c.name << " eps " << res.epsilons[j];
      } else {
        EXPECT_EQ(res.epsilon_settling_times[j], since) << c.name << " eps " << res.epsilons[j];
      }
    }
  }
}

TEST(SampledSimulator, BadSpecsAreRejected) {
  const auto d = design::paper_oscillator_design(1.0);
  auto spec = sampled_spec(d, SamplingScheme::consistent, 0.01);
  spec.controller.kind = control::ControllerKind::tv;
  EXPECT_THROW(SampledSimulator{spec}, math::InputError);  // consistent needs a homogeneous law
  spec = sampled_spec(d, SamplingScheme::consistent, 0.01, 0.505);
  EXPECT_THROW(SampledSimulator{spec}, math::InputError);  // tau not a multiple of h
  spec = sampled_spec(d, SamplingScheme::consistent, 2.0);
  EXPECT_THROW(SampledSimulator{spec}, math::InputError);  // h > T
  spec = sampled_spec(d, SamplingScheme::continuous, 0.01);
  EXPECT_THROW(SampledSimulator{spec}, math::InputError);
}


// ---- n >= 3 plants, landing samples, first input ---------------------------------------------

using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
using LVector = Eigen::Matrix<long double, Eigen::Dynamic, 1>;

// The ZOH pair by its Taylor series in long double: Ad = sum (hA)^k / k!, Bd = sum h^{k+1} A^k B /
// (k+1)!, summed until the term is below 1e-30 of the sum (||h A|| <= 0.5 here: < 40 terms).
// Independent of math::zero_order_hold (Van Loan's augmented exponential by Pade in double).
struct LongZoh {
  LMatrix Ad, Bd;
};
LongZoh taylor_zoh(const Matrix& A, const Matrix& B, double h) {
  const LMatrix Al = A.cast<long double>(), Bl = B.cast<long double>();
  const Eigen::Index n = A.rows();
  LongZoh z{LMatrix::Identity(n, n), LMatrix::Zero(n, B.cols())};
  LMatrix term = LMatrix::Identity(n, n);  // (hA)^k / k!
  for (int k = 0; k < 200; ++k) {
    z.Bd += (static_cast<long double>(h) / (k + 1)) * term * Bl;
    term = (static_cast<long double>(h) / (k + 1)) * (Al * term);
    z.Ad += term;
    if (term.norm() < 1e-30L * z.Ad.norm()) break;
  }
  return z;
}

struct Plant {
  std::string name;
  Matrix A, B;
  Vector x0;
};

// The cart-pole linearised about upright, states (x, x', theta, theta'), M = 1 kg cart, m = 0.1 kg
// pole of length l = 0.5 m, g = 9.81 m/s^2; unstable eigenvalue sqrt((M + m) g / (M l)) = 4.65/s.
Plant cart_pole() {
  const double M = 1.0, m = 0.1, l = 0.5, g = 9.81;
  Plant p{"cart-pole", Matrix::Zero(4, 4), Matrix::Zero(4, 1), Vector(4)};
  p.A(0, 1) = 1;
  p.A(1, 2) = -m * g / M;
  p.A(2, 3) = 1;
  p.A(3, 2) = (M + m) * g / (M * l);
  p.B(1, 0) = 1 / M;
  p.B(3, 0) = -1 / (M * l);
  p.x0 << 0.1, 0, 0.2, 0;  // 10 cm, 0.2 rad
  return p;
}

std::vector<Plant> plants_n3_and_more() {
  std::vector<Plant> out;
  Plant triple{"triple integrator", Matrix::Zero(3, 3), Matrix::Zero(3, 1), Vector(3)};
  triple.A(0, 1) = triple.A(1, 2) = 1;
  triple.B(2, 0) = 1;
  triple.x0 << 1, -0.5, 0.3;
  out.push_back(triple);
  // A seeded random pair, entries N(0, 1) (controllable with probability 1).
  std::mt19937 rng(4);
  std::normal_distribution<double> gauss;
  Plant random{"random n = 4", Matrix(4, 4), Matrix(4, 1), Vector(4)};
  for (Eigen::Index i = 0; i < 16; ++i) random.A(i) = gauss(rng);
  for (Eigen::Index i = 0; i < 4; ++i) random.B(i) = gauss(rng);
  for (Eigen::Index i = 0; i < 4; ++i) random.x0(i) = gauss(rng);
  out.push_back(random);
  out.push_back(cart_pole());
  return out;
}

// Nominal consistent runs at T = 1, h = 0.01 (k_land = 100) on n >= 3 plants designed by ptsim,
// over a horizon 2 T (100 instants after the landing):
//  * the settling time (arrival judged on ||x_k|| / ||x0||) is the first instant >= T, exactly
//    1.00 (Theorem thm:PT_hom_control: the continuous loop settles at T; the landing makes the
//    sampled one arrive at k_land h), and the state is not at the origin one instant earlier
//    (> 1e-4 ||x0||: a finite fraction);
//  * after T the state stays at the landing's rounding residue: the correction at the origin does
//    not swing it through larger states (the dead-beat did: 1e-17 -> 1.5e-11 ||x0||). The residue
//    is the rounding of the last landing steps, which cancel states of size S = max ||x_k|| over
//    the landing samples (S = 1.1, 46 and 18 ||x0|| here: the designs' trajectories swing): bound
//    1e-15 S at every instant (measured <= 4.6e-16 S), and 1e-14 ||x0|| where S is O(||x0||)
//    (triple integrator, cart-pole; measured 1.6e-17 and 6.9e-15 ||x0||). The random pair
//    (S = 46 ||x0||) lands at 1.3e-14 ||x0||: its bound is the first one only;
//  * the states are the ZOH response of the run's own inputs: the recursion x_{k+1} = Ad x_k +
//    Bd u_k with the long-double Taylor ZOH agrees to 5e-9 ||x0||: per step the two differ by the
//    double rounding ~1e-16 (||Ad x|| + ||Bd u||) <~ 2e-15 ||x0||, amplified by ||Ad^k|| up to
//    e^{4.65 * 2} ~ 1e4 (the cart-pole's unstable mode over the horizon), over 200 steps: 4e-9
//    worst case; measured 5.8e-11 (cart-pole), 3.9e-13 and 5.4e-15.
TEST(SampledSimulator, ConsistentSchemeStaysAtTheOriginAfterLandingOnPlantsOfOrderThreeAndFour) {
  const double T = 1.0, h = 0.01;
  for (const Plant& p : plants_n3_and_more()) {
    const auto d = design::design_prescribed_time(p.A, p.B, T);
    auto spec = sampled_spec(d, SamplingScheme::consistent, h);
    spec.horizon = 2.0 * T;
    SampledSimulator sim(spec);
    const RunResult res = sim.run(p.x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled) << p.name << ": " << res.message;
    EXPECT_EQ(res.settling_time, 100 * h) << p.name;
    ASSERT_EQ(res.t.size(), 201) << p.name;
    const double x0n = p.x0.norm();
    EXPECT_GT(res.x.col(99).norm(), 1e-4 * x0n) << p.name << ": at the origin before T";
    double S = 0, worst_after = 0;
    for (Eigen::Index k = 100 - 4; k < 100; ++k) S = std::max(S, res.x.col(k).norm());  // nn = 4
    for (Eigen::Index k = 100; k < res.t.size(); ++k)
      worst_after = std::max(worst_after, res.x.col(k).norm());
    EXPECT_LE(worst_after, 1e-15 * S) << p.name;
    if (S <= 20 * x0n) {
      EXPECT_LE(worst_after, 1e-14 * x0n) << p.name;
    }

    const auto zoh = taylor_zoh(p.A, p.B, h);
    LVector x = p.x0.cast<long double>();
    double worst_recursion = 0;
    for (Eigen::Index k = 0; k < res.t.size(); ++k) {
      worst_recursion = std::max(
          worst_recursion, static_cast<double>((x - res.x.col(k).cast<long double>()).norm()) / x0n);
      x = zoh.Ad * x + zoh.Bd * res.u.col(k).cast<long double>();
    }
    EXPECT_LT(worst_recursion, 5e-9) << p.name;
  }
}

// landing_samples L = k_land (= 100): the whole run is one least-norm landing from x0, so the
// inputs must be the open-loop least-norm sequence U* = R^T (R R^T)^{-1} (-Ad^L x0) of the
// 100-step problem (re-solving at each sample follows it: the tail of a least-norm plan is the
// least-norm plan from the state it reaches). Ground truth: U* solved in long double from the
// Taylor ZOH. Tolerance 1e-9 max|U*|: the simulator re-solves each step in double with a
// pseudo-inverse of R_j (cond(R_100) ~ 1e5 on the cart-pole: ~1e-11 relative per solve).
TEST(SampledSimulator, FullLandingFollowsTheOpenLoopLeastNormSequence) {
  const double T = 1.0, h = 0.01;
  const Plant p = cart_pole();
  const auto d = design::design_prescribed_time(p.A, p.B, T);
  auto spec = sampled_spec(d, SamplingScheme::consistent, h);
  spec.sampling.landing_samples = 100;
  SampledSimulator sim(spec);
  const RunResult res = sim.run(p.x0, 1);
  ASSERT_EQ(res.status, RunStatus::settled) << res.message;
  EXPECT_EQ(res.settling_time, 1.0);

  const auto zoh = taylor_zoh(p.A, p.B, h);
  const int L = 100;
  LMatrix R(4, L), Ad_pow = LMatrix::Identity(4, 4);
  for (int j = L - 1; j >= 0; --j) {  // column j multiplies u_j: Ad^{L-1-j} Bd
    R.col(j) = Ad_pow * zoh.Bd;
    Ad_pow = zoh.Ad * Ad_pow;
  }  // Ad_pow = Ad^L
  const LMatrix W = R * R.transpose();
  const LVector U = R.transpose() * W.ldlt().solve(-(Ad_pow * p.x0.cast<long double>()));
  const double u_max = static_cast<double>(U.cwiseAbs().maxCoeff());
  for (int k = 0; k < L; ++k)
    EXPECT_NEAR(res.u(0, k), static_cast<double>(U(k)), 1e-9 * u_max) << "k = " << k;
  EXPECT_NEAR(res.max_abs_u, u_max, 1e-9 * u_max);
}

// Longer landings on the cart-pole (x0 = (0.1 m, 0, 0.2 rad, 0), T = 1, h = 0.01): the default
// L = nn = 4 corrects the flow phase's O(h) drift in 4 samples with inputs ~ drift / h^4; L = 5
// and 8 spread it (measured max|u| over the landing samples: 263, 112 and 24 N); from L = 8 the
// run's max|u| is the flow phase's (36 N; the continuous law's is 35 N). L = 100 = k_land makes
// the whole run one least-norm landing: 25 N. Bounds: the measured values with margins that keep
// the ordering, which is what the option is for. Every L lands at exactly T and stays below
// 1e-14 ||x0|| (the landing window's states are <= 18 ||x0||: see the test above; measured
// <= 7.9e-15). L = nn given explicitly is the default bit for bit (the same code path).
TEST(SampledSimulator, LongerLandingReducesTheCartPoleInputs) {
  const double T = 1.0, h = 0.01;
  const Plant p = cart_pole();
  const auto d = design::design_prescribed_time(p.A, p.B, T);
  RunResult default_run;
  std::vector<double> landing_u;
  for (int L : {0, 4, 5, 8, 100}) {
    auto spec = sampled_spec(d, SamplingScheme::consistent, h);
    spec.horizon = 2.0 * T;
    spec.sampling.landing_samples = L;
    SampledSimulator sim(spec);
    const RunResult res = sim.run(p.x0, 1);
    ASSERT_EQ(res.status, RunStatus::settled) << "L = " << L;
    EXPECT_EQ(res.settling_time, 1.0) << "L = " << L;
    for (Eigen::Index k = 100; k < res.t.size(); ++k)
      EXPECT_LE(res.x.col(k).norm(), 1e-14 * p.x0.norm()) << "L = " << L << ", t = " << res.t[k];
    if (L == 0) {
      default_run = res;
      continue;
    }
    if (L == 4) {
      EXPECT_EQ(res.x, default_run.x);
      EXPECT_EQ(res.u, default_run.u);
    }
    double u_max = 0;
    for (Eigen::Index k = 100 - L; k < 100; ++k) u_max = std::max(u_max, std::abs(res.u(0, k)));
    landing_u.push_back(u_max);
  }
  EXPECT_GT(landing_u[0], 200.0);  // L = 4: 263 N
  EXPECT_LT(landing_u[1], 0.5 * landing_u[0]);  // L = 5: 112 N
  EXPECT_LT(landing_u[2], 0.3 * landing_u[1]);  // L = 8: 24 N
  EXPECT_LT(landing_u[3], 30.0);  // L = 100: 25 N, the whole run
}

// The first input follows u_ct's flow: at k = 0, ||x_0/c||_d = 1 and the continuous ct loop
// immediately enters ||x/c||_d < 1, where it is the homogeneous law; the plan must aim at the
// continuous trajectory x(nn h). Ground truth: the continuous loop integrated by CVODE (the
// delay-free Simulator, rtol 1e-12) gives x(2 h); the first input of the least-norm plan is
// u_0 = [first row of R_2^{-1}] (x(2h) - Ad^2 x0) with the long-double Taylor ZOH. Tolerance
// 1e-6 |u_0|: the plan divides x(2h)'s integration error (~1e-12 ||x0||) by ~h^2. The linear
// flow e^{(A + B (K0 + K_T)) 2h} x0, which the plan used to aim at, differs from it at second
// order in h, i.e. by O(1) in u_0: the test checks that its u_0 is more than 1e-3 |u_0| away.
TEST(SampledSimulator, FirstInputFollowsTheContinuousFlow) {
  const auto d = design::paper_oscillator_design(1.0);
  const double h = 0.01;
  Vector x0(2);
  x0 << 0.2, 0;
  SampledSimulator sampled(sampled_spec(d, SamplingScheme::consistent, h));
  const RunResult res = sampled.run(x0, 1);

  auto cont_spec = sampled_spec(d, SamplingScheme::continuous, h);
  Simulator continuous(cont_spec);
  const RunResult cont = continuous.run(x0, 1);
  ASSERT_EQ(cont.t[2], 2 * h);
  const auto zoh = taylor_zoh(d.A, d.B, h);
  LMatrix R(2, 2);
  R.col(0) = zoh.Ad * zoh.Bd;
  R.col(1) = zoh.Bd;
  const LMatrix Ad2 = zoh.Ad * zoh.Ad;
  const LVector x0l = x0.cast<long double>();
  auto first_input = [&](const Vector& target) {
    return static_cast<double>((R.inverse() * (target.cast<long double>() - Ad2 * x0l))(0));
  };
  const double u0 = first_input(cont.x.col(2));
  EXPECT_NEAR(res.u(0, 0), u0, 1e-6 * std::abs(u0));
  const Matrix A_lin = d.A + d.B * (d.K0 + d.KT);
  const double u0_linear = first_input((2 * h * A_lin).exp() * x0);
  EXPECT_GT(std::abs(u0_linear - u0), 1e-3 * std::abs(u0));
}

// landing_samples outside [nn, k_land] or with the explicit scheme: an InputError naming the field.
TEST(SampledSimulator, BadLandingSamplesAreRejectedWithTheirRange) {
  const auto d = design::paper_oscillator_design(1.0);  // nn = 2, k_land = 100 at h = 0.01
  for (const auto& [scheme, L] : {std::pair{SamplingScheme::consistent, 1},
                                  std::pair{SamplingScheme::consistent, 101},
                                  std::pair{SamplingScheme::consistent, -1},
                                  std::pair{SamplingScheme::explicit_hold, 3}}) {
    auto spec = sampled_spec(d, scheme, 0.01);
    spec.sampling.landing_samples = L;
    try {
      SampledSimulator sim(spec);
      ADD_FAILURE() << "L = " << L << " accepted";
    } catch (const math::InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("sampling.landing_samples"), std::string::npos) << what;
      if (scheme == SamplingScheme::consistent && L > 0) {
        EXPECT_NE(what.find("[2, 100]"), std::string::npos) << what;
      }
    }
  }
}

}  // namespace
}  // namespace ptsim::simulation
