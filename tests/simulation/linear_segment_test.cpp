// Tests of the linear phase (linear_segment_propagator.hpp; simulator.hpp, "Phases"): loops
// linear and time-invariant between known times solved exactly, checked against the
// eigendecomposition of the closed-loop matrix in long double (no matrix exponential: a second
// method), and the cost of noisy runs against the step budget 2,000 + 20 per held value.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <vector>

#include <Eigen/Eigenvalues>

#include "design/paper_example.hpp"
#include "math/constants.hpp"
#include "math/dilation.hpp"
#include "math/homogeneous_norm.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/linear_segment_propagator.hpp"
#include "simulation/seeds.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

// x' = A x + b + sum_k g_k sin(omega_k t + phi_k) from x0 at t = 0: x(tau) = x_p(tau) +
// V e^{Lambda tau} V^{-1} (x0 - x_p(0)), with the particular solution x_p(t) = -A^{-1} b +
// sum_k Im((i omega_k - A)^{-1} g_k e^{i(omega_k t + phi_k)}) (frequency response, no matrix
// exponential and no oscillator state: a second method), in long double (64-bit mantissa: ~1e-19
// times cond V, ~1e6 for the frozen tv loop, well below the tolerances checked).
// ||a - b|| by a plain loop: GCC 12 reports a false -Warray-bounds for Eigen's vectorised
// (a - b).norm() of these 2-vectors once inlined into the test below (a 16-byte packet read
// past the allocation it cannot see the size of); the loop computes the same norm.
double distance(const Vector& a, const Vector& b) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) sum += (a[i] - b[i]) * (a[i] - b[i]);
  return std::sqrt(sum);
}

class EigenSolution {
 public:
  using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  using LVector = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
  using C = std::complex<long double>;
  using CVector = Eigen::Matrix<C, Eigen::Dynamic, 1>;
  explicit EigenSolution(const Matrix& A,
                         std::vector<LinearSegmentPropagator::Sinusoid> sinusoids = {})
      : A_(A.cast<long double>()), sinusoids_(std::move(sinusoids)) {
    Eigen::EigenSolver<LMatrix> es(A_);
    V_ = es.eigenvectors();
    lambda_ = es.eigenvalues();
  }
  Vector particular(const Vector& b, double t) const {
    LVector x = -A_.partialPivLu().solve(b.cast<long double>());
    for (const auto& s : sinusoids_) {
      const Eigen::Index n = A_.rows();
      Eigen::Matrix<C, Eigen::Dynamic, Eigen::Dynamic> M =
          C(0, s.omega) * Eigen::Matrix<C, Eigen::Dynamic, Eigen::Dynamic>::Identity(n, n) -
          A_.cast<C>();
      const CVector z = M.partialPivLu().solve(s.g.cast<long double>().cast<C>());
      const C phase = std::exp(C(0, static_cast<long double>(s.omega) * t + s.phi));
      x += (z * phase).imag();
    }
    return x.cast<double>();
  }
  Vector at(const Vector& x0, const Vector& b, double tau) const {
    const LVector rest = particular(b, 0.0).cast<long double>();
    CVector c = V_.partialPivLu().solve((x0.cast<long double>() - rest).cast<C>());
    for (Eigen::Index i = 0; i < c.size(); ++i) c[i] *= std::exp(lambda_[i] * static_cast<long double>(tau));
    return (particular(b, tau).cast<long double>() + (V_ * c).real()).cast<double>();
  }

 private:
  LMatrix A_;
  std::vector<LinearSegmentPropagator::Sinusoid> sinusoids_;
  Eigen::Matrix<C, Eigen::Dynamic, Eigen::Dynamic> V_;
  CVector lambda_;
};

// The loop's matrices in the simulator's coordinates (xi, where G_d is diagonal).
struct LinearLoop {
  Matrix A_cl, BK;
};
LinearLoop loop_in_xi(control::ControllerKind kind) {
  const auto c = HomogeneousCoordinates::from_design(design::paper_oscillator_design(1.0));
  control::ControllerOptions options;
  options.kind = kind;
  const Matrix K = control::make_controller(options, c.gains)->linear_gain();
  return {c.A + c.B * K, c.B * K};
}

// One sub-step tau from x0 under the forcing vector u (held part b), by advance (cached) and
// evaluate, against the reference within 1e-10 of max(||x0||, ||x(tau)||) (the callers say why);
// returns advance's state.
Vector expect_step_matches(LinearSegmentPropagator& p, const EigenSolution& exact, const Vector& x0,
                           const Vector& b, const Vector& u, double tau) {
  Vector out(x0.size()), inside(x0.size());
  p.advance(tau, x0, u, out);
  p.evaluate(tau, x0, u, inside);
  const Vector ref = exact.at(x0, b, tau);
  const double scale = std::max(x0.norm(), ref.norm());
  EXPECT_LE((out - ref).norm(), 1e-10 * scale);
  EXPECT_LE((inside - ref).norm(), 1e-10 * scale);
  return out;
}

// One step of the propagator against the eigendecomposition, for the lin loop (eigenvalues
// -1.5 +- 1.8i) and the tv loop frozen at its default 1e-6 T before T (A_cl's entries from 2.3 to
// 2.3e12, eigenvalues ~ -1.5e6 +- 1.8e6i), over sub-steps from 1e-8 to 10, from a state off the
// rest point of a held input (b = B K q). The cached pair is used twice (the same answer).
// Tolerance 1e-10 of max(||x0||, ||x(tau)||): the exponential's scaling and squaring rounds at
// every squaring, ~log2(rho tau) of them (25 for the tv loop at tau = 10, 1.5e7 decay times);
// measured for tv 1.9e-16 up to tau = 1e-6, 8.6e-12 up to tau = 1, 5.0e-11 at tau = 10 (the
// rest point, where the pair F = integral e^{A_cl s} ds carries it), for lin <= 1.8e-16. Without the
// balancing (D^{-1} A_cl D) the tv loop's error was 2e-5 of ||x(tau)|| at tau = 1e-6.
TEST(LinearSegmentPropagator, OneStepMatchesTheEigendecomposition) {
  for (auto kind : {control::ControllerKind::lin, control::ControllerKind::tv}) {
    const LinearLoop loop = loop_in_xi(kind);
    LinearSegmentPropagator p(loop.A_cl);
    const EigenSolution exact(loop.A_cl);
    Vector x0(2), q(2), out(2), again(2);
    x0 << 0.1, -0.05;
    q << 3e-3, -2e-3;
    const Vector b = loop.BK * q;
    for (double tau : {1e-8, 1e-7, 1e-6, 1e-5, 1e-2, 1.0, 10.0}) {
      SCOPED_TRACE(control::to_string(kind) + " tau " + std::to_string(tau));
      out = expect_step_matches(p, exact, x0, b, b, tau);
      p.advance(tau, x0, b, again);
      EXPECT_EQ(out, again);
    }
    // The rest point is the closed form's limit.
    Vector rest(2);
    ASSERT_TRUE(p.rest_point(b, rest));
    EXPECT_LE((rest - exact.at(x0, b, 1e3)).norm(), 1e-12 * rest.norm());
  }
}

// The sub-steps' cap from the spectrum, on loops with known eigenvalues (block-diagonal
// [[a, w], [-w, a]] has a +- i w): slowest_decay() is min |Re lambda| (0.01 here, where
// min |lambda| = 1 was taken before), the longest sub-step 1/64 turn of the fastest rotation
// (2 pi / 64 for w = 1, below the decay time 100), and a loop without a decaying mode (a pure
// rotation, Re lambda = 0) is capped by its turn, not by 1 / 0. Tolerance 1e-12: the
// eigenvalues of these 2 x 2 blocks in double (rounding ~1e-16 of |lambda|).
TEST(LinearSegmentPropagator, SubstepsFollowTheSlowestDecayAndTheFastestTurn) {
  Matrix lightly_damped = Matrix::Zero(3, 3);
  lightly_damped.topLeftCorner(2, 2) << -0.01, 1.0, -1.0, -0.01;
  lightly_damped(2, 2) = -3.0;
  const LinearSegmentPropagator p(lightly_damped);
  EXPECT_NEAR(p.slowest_decay(), 0.01, 1e-12);
  EXPECT_NEAR(p.fastest_rotation(), 1.0, 1e-12);
  EXPECT_NEAR(p.substep(1e9), 2 * math::kPi / LinearSegmentPropagator::kSubstepsPerTurn, 1e-12);
  Matrix rotation(2, 2);
  rotation << 0.0, 2.0, -2.0, 0.0;
  const LinearSegmentPropagator r(rotation);
  EXPECT_EQ(r.slowest_decay(), 0.0);
  EXPECT_NEAR(r.substep(1e9), math::kPi / LinearSegmentPropagator::kSubstepsPerTurn, 1e-12);
  // A real loop: the decay time 1/2 caps the sub-steps (no rotation).
  Matrix real(2, 2);
  real << -2.0, 1.0, 0.0, -5.0;
  EXPECT_NEAR(LinearSegmentPropagator(real).substep(1e9), 0.5, 1e-12);
}

// Sinusoidal forcing through the oscillators: a sinusoidal noise (b = B K a sin(7 t + 0.3)) and
// the matched disturbance B sin(5 t) on top of a held b, for lin and the frozen tv loop, one step
// from t0 = 0 against the frequency-response reference above, over sub-steps from 1e-8 to 10
// (eight periods of sin 5t). Tolerance 1e-10 of max(||x0||, ||x(tau)||), as for the held input
// alone (the oscillators add two rotations to the same scaling and squaring); measured <= 9e-16
// for lin, for tv 1.9e-16 up to tau = 1e-6, 8.8e-12 up to tau = 1, 5.0e-11 at tau = 10 (as
// without sinusoids). Then the periodic rest point against the reference's x_p(0) (one solve of
// (i omega - A_cl) each in double and long double: 1e-12 relative; measured 0), and the
// solution from it stays on the orbit: x_p(10), to the same absolute 1e-10 ||x0|| (the rounding
// is that of F u, the forcing's, not of the state: 5.6e-12 for tv, as from x0 at tau = 10).
TEST(LinearSegmentPropagator, SinusoidalForcingMatchesTheFrequencyResponse) {
  for (auto kind : {control::ControllerKind::lin, control::ControllerKind::tv}) {
    const LinearLoop loop = loop_in_xi(kind);
    const auto c = HomogeneousCoordinates::from_design(design::paper_oscillator_design(1.0));
    Vector a(2), q(2);
    a << 2e-3, -1e-3;
    q << 3e-3, -2e-3;
    const std::vector<LinearSegmentPropagator::Sinusoid> sinusoids{
        {loop.BK * a, 7.0, 0.3}, {c.B.col(0), 5.0, 0.0}};
    LinearSegmentPropagator p(loop.A_cl, sinusoids);
    ASSERT_EQ(p.forcing_dimension(), 10);
    const EigenSolution exact(loop.A_cl, sinusoids);
    Vector x0(2), u(p.forcing_dimension()), out(2), rest(2);
    x0 << 0.1, -0.05;
    const Vector b = loop.BK * q;
    p.forcing(0.0, b, u);
    for (double tau : {1e-8, 1e-6, 1e-5, 1e-2, 0.3, 1.0, 10.0}) {
      SCOPED_TRACE(control::to_string(kind) + " tau " + std::to_string(tau));
      expect_step_matches(p, exact, x0, b, u, tau);
    }
    ASSERT_TRUE(p.rest_point(u, rest));
    const Vector orbit = exact.particular(b, 0.0);
    EXPECT_LE(distance(rest, orbit), 1e-12 * orbit.norm());
    // From the rest point the solution is the orbit: at t = 10 (reference x_p(10)).
    p.advance(10.0, rest, u, out);
    const Vector later = exact.particular(b, 10.0);
    EXPECT_LE(distance(out, later), 1e-10 * x0.norm());
  }
}

ClosedLoopSpec noisy_oscillator(control::ControllerKind kind, double amplitude, double period,
                                double horizon) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.controller.kind = kind;
  spec.horizon = horizon;
  spec.output.sample_period = period;
  spec.output.final_window = 0.5;
  spec.output.epsilons = {1e-3, 1e-6};
  if (amplitude > 0) {
    spec.noise.signal.kind = plant::SignalKind::random;
    spec.noise.signal.amplitude = Vector::Constant(2, amplitude);
    spec.noise.signal.period = period;
  }
  return spec;
}

// lin under held noise is solved exactly from t = 0 (a law linear from the start, forced): one
// step per hold (samples on the jumps), against the eigendecomposition in the plant's
// coordinates stepped hold by hold with the rebuilt noise sequence (seeds.hpp). Before, the run
// stayed in the polar phase (its state never fell to the hand-over's 10 ||q1||) and went over
// the budget (noise 1e-3 ||x0|| held 1e-2: 6,000 steps by t = 1.91). Tolerance 1e-11 ||x0||:
// each hold adds the rounding of one product (~1e-16 of the state) in both methods, and the
// loop forgets old errors only over its decay time 1/1.5, i.e. ~7,000 holds of 1e-4; measured
// 5.0e-15 ||x0|| (hold 1e-2, 200 steps) and 1.2e-12 ||x0|| (hold 1e-4, 20,000 steps).
// The polynomial forcing (degree p, the tv phase under a sinusoidal q2): on the scalar loop
// x' = a x + e^{mu tau} tau^j / j!, x(0) = x0, the closed form
//     x(h) = e^{a h} x0 + e^{a h} I_j(c, h),  I_j(c, h) = int_0^h e^{c s} s^j / j! ds,  c = mu - a,
// with I_0 = (e^{c h} - 1) / c and I_j = (e^{c h} h^j / j! - I_{j-1}) / c (by parts), in long
// double. Tolerance 1e-13 relative: the Pade exponential of the augmented matrix is accurate to
// a few ulp of its norm (entries up to |a| h = 2 here). And the interpolant: sin over a phase
// range L = 0.5 at the 6 Chebyshev-Lobatto nodes (degree 5), within the interpolation bound
// max |sin^(6)| (L / 2)^6 max |(x^2 - 1) U_4(x)| / (2^4 6!) = 2.12e-8 at 101 points (measured up
// to 1.3e-8), and exact (1e-14) for a polynomial of degree 5.
TEST(LinearSegmentPropagator, PolynomialForcingMatchesTheClosedForm) {
  constexpr int p = 5;
  const double a = -2.0, mu = 0.7, h = 1.0, x0 = 0.3;
  LinearSegmentPropagator prop(Matrix::Constant(1, 1, a), Vector::Constant(1, mu), p);
  ASSERT_EQ(prop.forcing_dimension(), p + 1);
  const long double c = static_cast<long double>(mu) - a, eah = std::exp(static_cast<long double>(a) * h);
  long double I = (std::exp(c * h) - 1) / c, hj = 1;  // I_0, h^0 / 0!
  for (int j = 0; j <= p; ++j) {
    if (j > 0) {
      hj *= static_cast<long double>(h) / j;
      I = (std::exp(c * h) * hj - I) / c;
    }
    Vector u = Vector::Zero(p + 1), x(1), out(1);
    u[j] = 1.0;
    x[0] = x0;
    prop.advance(h, x, u, out);
    const long double expected = eah * x0 + eah * I;
    EXPECT_NEAR(out[0], static_cast<double>(expected), 1e-13 * std::abs(static_cast<double>(expected)))
        << "j = " << j;
  }
  // The interpolant of phi(tau) = sin(1 + 0.5 tau / h) and of a quintic.
  Matrix values(1, p + 1), quintic(1, p + 1);
  auto q = [](double t) { return 1 - 2 * t + 3 * t * t * t - 0.5 * std::pow(t, 5); };
  for (int k = 0; k <= p; ++k) {
    values(0, k) = std::sin(1 + 0.5 * prop.node(k, h) / h);
    quintic(0, k) = q(prop.node(k, h));
  }
  Vector u(p + 1), uq(p + 1), v(1);
  prop.polynomial_forcing(h, values, u);
  prop.polynomial_forcing(h, quintic, uq);
  EXPECT_EQ(prop.node(0, h), 0.0);
  EXPECT_EQ(prop.node(p, h), h);
  for (int i = 0; i <= 100; ++i) {
    const double tau = h * i / 100.0;
    prop.polynomial_value(tau, u, v);
    EXPECT_NEAR(v[0], std::sin(1 + 0.5 * tau / h), 2.2e-8) << "tau = " << tau;
    prop.polynomial_value(tau, uq, v);
    EXPECT_NEAR(v[0], q(tau), 1e-14) << "tau = " << tau;
  }
}

TEST(LinearPhase, NoisyLinearLawIsExactPerHoldWithinItsBudget) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  for (double period : {1e-2, 1e-4}) {
    auto spec = noisy_oscillator(control::ControllerKind::lin, 1e-3 * x0.norm(), period, 2.0);
    const double held_values = spec.horizon / period;
    spec.integrator.max_steps = static_cast<long>(2000 + 20 * held_values);
    Simulator sim(spec);
    const std::uint64_t seed = 3;
    const RunResult res = sim.run(x0, seed);
    ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
    EXPECT_LE(res.steps, 2000 + 20 * held_values);
    plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), 2);
    q1.prepare(spec.horizon);
    const auto& d = spec.design;
    const Matrix BK = d.B * (d.K0 + d.KT);
    const EigenSolution exact(d.A + BK);
    Vector x = x0, q(2);
    double worst = 0.0;
    for (Eigen::Index k = 0; k < res.t.size(); ++k) {
      ASSERT_NEAR(res.t[k], period * static_cast<double>(k), 1e-12);
      worst = std::max(worst, (res.x.col(k) - x).norm());
      q1.value(res.t[k], q);  // the value held on [t_k, t_k + h)
      x = exact.at(x, BK * q, period);
    }
    EXPECT_LT(worst, 1e-11 * x0.norm()) << "hold " << period;
  }
}

// The epsilon-settling times of the noise-free lin decay over the horizon 40 (to ~1e-27 ||x0||):
// r = ||xi/||x0|| ||_d crosses 1e-6 and 1e-9 in the linear phase (after the hand-over at r =
// 1e-3), where the crossings are bisected on the exact solution. Ground truth: the last downward
// crossing of r(t) = ||Phi^{-1} e^{A_cl t} x0 / ||x0|| ||_d (eigendecomposition) located by
// scanning a grid of 1e-3 and bisecting. Tolerance 1e-9: a relative state error ~1e-12 moves a
// crossing by ~1e-12 / |d ln r/dt| (~1); the run's polar phase before the hand-over carries
// CVODE's error (~1e-9 relative at rtol 1e-12, 1e-8 measured over 3,700 steps before), which
// the exact phase then propagates: measured <= 2e-10.
TEST(LinearPhase, EpsilonCrossingsLieOnTheExactSolution) {
  auto spec = noisy_oscillator(control::ControllerKind::lin, 0.0, 0.5, 40.0);
  spec.output.epsilons = {1e-6, 1e-9, 1e-12};
  Simulator sim(spec);
  Vector x0(2);
  x0 << 0.2, 0.0;
  const RunResult res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LE(res.final_residual, 1e-12 * x0.norm());
  const auto& d = spec.design;
  const auto c = HomogeneousCoordinates::from_design(d);
  math::HomogeneousNorm norm(math::Dilation(c.gains.Gd), c.gains.PT);
  const double N0 = std::sqrt((c.Phi_inv * x0).dot(c.gains.PT * (c.Phi_inv * x0)));
  const EigenSolution exact(d.A + d.B * (d.K0 + d.KT));
  const Vector zero = Vector::Zero(2);
  auto log_r = [&](double t) {
    return norm.evaluate(c.Phi_inv * exact.at(x0, zero, t) / N0).log_value;
  };
  ASSERT_EQ(res.epsilon_settling_times.size(), 3u);
  for (std::size_t j = 0; j < 3; ++j) {
    const double level = std::log(spec.output.epsilons[j]);
    double last = std::nan("");
    for (double t = 0; t < spec.horizon; t += 1e-3) {
      if (log_r(t) > level && log_r(t + 1e-3) <= level) {
        double lo = t, hi = t + 1e-3;
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          (log_r(mid) > level ? lo : hi) = mid;
        }
        last = hi;
      }
    }
    ASSERT_TRUE(std::isfinite(last));
    EXPECT_NEAR(res.epsilon_settling_times[j], last, 1e-9) << "eps " << spec.output.epsilons[j];
  }
}

// The cost of noisy lin and tv runs (tv at its default freeze) against the budget 2,000 + 20 per
// held value, on the paper's oscillator from x0 = (0.2, 0) over the horizon 2 T (the rows of
// bench/bench_noise.cpp with samples off): every run reaches the horizon within its budget.
// Measured: lin 200 / 20 steps (hold 1e-2 / 1e-1, every amplitude), tv 2,621..3,974 of 6,000
// and 944..1,350 of 2,400 (nearly all before the freeze). Before, tv failed shortly after T in
// every such run and lin with noise 1e-3 went over.
TEST(LinearPhase, NoisyLinearAndTimeVaryingRunsStayWithinTheStepBudget) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  for (auto kind : {control::ControllerKind::lin, control::ControllerKind::tv}) {
    for (double amplitude : {1e-6, 1e-3, 1e-1}) {
      for (double period : {1e-2, 1e-1}) {
        auto spec = noisy_oscillator(kind, amplitude * x0.norm(), period, 2.0);
        spec.output.keep_samples = false;
        const double held_values = spec.horizon / period;
        spec.integrator.max_steps = static_cast<long>(2000 + 20 * held_values);
        Simulator sim(spec);
        const RunResult res = sim.run(x0, 1);
        EXPECT_EQ(res.status, RunStatus::not_settled)
            << control::to_string(kind) << " noise " << amplitude << " held " << period << ": "
            << res.message;
      }
    }
  }
}

// lin under a sinusoidal noise a sin(7 t + 0.3) and the matched disturbance B sin(5 t) is solved
// exactly from t = 0 (one segment: no known time before the horizon), against the frequency-
// response reference in the plant's coordinates, x' = (A + B K) x + B K a sin(7t + 0.3) +
// B sin(5t), K = K0 + K_T, at every output sample. Before, the run stayed on CVODE (the linear
// phase excluded sinusoids). Tolerance 1e-12 ||x0||: each of the ~150 sub-steps (1/64 of the
// period of sin 7t) adds the rounding of one product E x + F u (~1e-16 of the state), which the
// loop forgets over its decay time 1/1.5; measured 1.4e-14 ||x0||.
TEST(LinearPhase, SinusoidalForcingIsExactForTheLinearLaw) {
  Vector x0(2), a(2);
  x0 << 0.2, 0.0;
  a << 2e-3, -1e-3;
  auto spec = noisy_oscillator(control::ControllerKind::lin, 0.0, 1e-2, 2.0);
  spec.noise.signal.kind = plant::SignalKind::sinusoid;
  spec.noise.signal.amplitude = a;
  spec.noise.signal.frequency = 7.0;
  spec.noise.signal.phase = 0.3;
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Ones(1);
  spec.disturbance.signal.frequency = 5.0;
  Simulator sim(spec);
  const RunResult res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_EQ(res.steps, 1);
  const auto& d = spec.design;
  const Matrix BK = d.B * (d.K0 + d.KT);
  const EigenSolution exact(d.A + BK, {{BK * a, 7.0, 0.3}, {d.B.col(0), 5.0, 0.0}});
  const Vector zero = Vector::Zero(2);
  double worst = 0.0;
  for (Eigen::Index k = 0; k < res.t.size(); ++k)
    worst = std::max(worst, (res.x.col(k) - exact.at(x0, zero, res.t[k])).norm());
  ASSERT_EQ(res.t.size(), 201);
  EXPECT_LT(worst, 1e-12 * x0.norm());
}

// tv at its default freeze under a held noise with the matched disturbance B sin(5 t): a run of
// the robustness study's cell (tv, noise 1e-4 held 0.01, disturbance 1; its x0 and seed) that
// failed on CVODE after the freeze (CV_CONV_FAILURE at t = 1.13, h = 1.7e-8) now reaches the
// horizon within the budget 2,000 + 20 per held value (measured 660 steps).
TEST(LinearPhase, TimeVaryingUnderNoiseAndSinusoidReachesTheHorizon) {
  Vector x0(2);
  x0 << 1.1954417638507773, -2.241285245876189;
  auto spec = noisy_oscillator(control::ControllerKind::tv, 1e-4, 1e-2, 1.5);
  spec.integrator.rtol = 1e-9;
  spec.output.keep_samples = false;
  spec.output.final_window = 0.25;
  spec.output.epsilons = {1e-2, 1e-4, 1e-6};
  spec.disturbance.signal.kind = plant::SignalKind::sinusoid;
  spec.disturbance.signal.amplitude = Vector::Ones(1);
  spec.disturbance.signal.frequency = 5.0;
  const double held_values = spec.horizon / spec.noise.signal.period;
  spec.integrator.max_steps = static_cast<long>(2000 + 20 * held_values);
  Simulator sim(spec);
  const RunResult res = sim.run(x0, 11487996472437173461ull);
  EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LE(res.steps, 2000 + 20 * held_values);
}

}  // namespace
}  // namespace ptsim::simulation
