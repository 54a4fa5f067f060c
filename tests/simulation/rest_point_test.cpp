// Tests of the rest points of held values (rest_point.hpp) and of the fast regime after T that
// they shorten (simulator.hpp, "Phases"; README, "Known limits").
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "design/paper_example.hpp"
#include "design/prescribed_time_design.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/rest_point.hpp"
#include "simulation/seeds.hpp"
#include "simulation/simulator.hpp"
#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_loader.hpp"

namespace ptsim::simulation {
namespace {

// w' = J (w - w*) + c ((w - w*)_0)^2 e_1: a rest point w* known exactly, stable or not with J.
class QuadraticLoop final : public OdeSystem {
 public:
  QuadraticLoop(Matrix J, Vector w_star) : J_(std::move(J)), w_star_(std::move(w_star)) {}
  int dimension() const override { return static_cast<int>(w_star_.size()); }
  int root_count() const override { return 0; }
  int rhs(double, const double* w, double* dw) override {
    const Vector d = Eigen::Map<const Vector>(w, dimension()) - w_star_;
    Vector f = J_ * d;
    f[1] += 3.0 * d[0] * d[0];
    Eigen::Map<Vector>(dw, dimension()) = f;
    return 0;
  }
  int roots(double, const double*, double*) override { return 0; }

 private:
  Matrix J_;
  Vector w_star_;
};

// The stable focus of the tests below: J with eigenvalues -2 +- 5i, w* = (0.7, -0.4).
Vector focus_rest_point() {
  Vector w_star(2);
  w_star << 0.7, -0.4;
  return w_star;
}
QuadraticLoop stable_focus_loop() {
  Matrix J(2, 2);
  J << -2.0, 5.0, -5.0, -2.0;
  return QuadraticLoop(J, focus_rest_point());
}

// Ground truth: the rest point is w* by construction. From a state 1e-3 away Newton finds it to
// rounding (its correction test is 1e3 eps relative); the eigenvalues are J's (-2 +- 5i: alpha
// = 2); the state is accepted only once it is within rtol / kappa of w*.
TEST(RestPoint, NewtonFindsAStableRestPointAndAcceptsOnlyAnArrivedState) {
  const Vector w_star = focus_rest_point();
  QuadraticLoop loop = stable_focus_loop();
  const Vector scale = Vector::Ones(2);
  Vector w = w_star + Vector::Constant(2, 1e-3);
  RestPoint far = find_rest_point(loop, 0.0, w, scale, 1e-12);
  ASSERT_EQ(far.w.size(), 2);
  EXPECT_LT((far.w - w_star).norm(), 1e-14);
  EXPECT_NEAR(far.decay_rate, 2.0, 1e-6);  // difference Jacobian: ~1e-10 relative
  EXPECT_FALSE(far.found);  // 1e-3 away: not arrived
  w = w_star + Vector::Constant(2, 1e-14);
  const RestPoint near = find_rest_point(loop, 0.0, w, scale, 1e-12);
  EXPECT_TRUE(near.found);
  EXPECT_LE(near.condition * near.distance, 1e-12);
}

// Newton's work is part of a run's rhs_evaluations (bench_noise.cpp reports it per held value):
// find_rest_point's count against the calls a wrapper of the loop counted itself (ground truth),
// and 2n + 1 = 5 per iteration plus the final Jacobian's 2n = 4 (rest_point.hpp).
TEST(RestPoint, NewtonCountsItsEvaluationsOfTheLoop) {
  class Counting final : public OdeSystem {
   public:
    explicit Counting(OdeSystem& inner) : inner_(inner) {}
    int dimension() const override { return inner_.dimension(); }
    int root_count() const override { return 0; }
    int rhs(double s, const double* w, double* dw) override {
      ++calls;
      return inner_.rhs(s, w, dw);
    }
    int roots(double, const double*, double*) override { return 0; }
    int calls = 0;

   private:
    OdeSystem& inner_;
  };
  QuadraticLoop loop = stable_focus_loop();
  Counting counting(loop);
  const Vector w = focus_rest_point() + Vector::Constant(2, 1e-3);
  const RestPoint rest = find_rest_point(counting, 0.0, w, Vector::Ones(2), 1e-12);
  ASSERT_EQ(rest.w.size(), 2);
  EXPECT_EQ(rest.evaluations, counting.calls);
  EXPECT_EQ(rest.evaluations, 5 * rest.newton_iterations + 4);
}

// Newton gives up where it does not contract (rest_point.cpp, kNewtonContraction). Ground truth:
// on w' = -sign(d) sqrt|d| (componentwise, d = w - w*) Newton's step maps d to -d exactly, so it
// cycles about w* and never converges; from d = (1, 1) about w* = (1e-3, 1e-3) every correction is
// 2 |d| ~ 2 ||w||, and the second one ends the attempt: 2 iterations, 10 evaluations (not 8 and
// 40). The rest point is not returned.
TEST(RestPoint, NewtonGivesUpWhereItDoesNotContract) {
  class CyclingLoop final : public OdeSystem {
   public:
    int dimension() const override { return 2; }
    int root_count() const override { return 0; }
    int rhs(double, const double* w, double* dw) override {
      for (int i = 0; i < 2; ++i) {
        const double d = w[i] - 1e-3;
        dw[i] = -std::copysign(std::sqrt(std::abs(d)), d);
      }
      return 0;
    }
    int roots(double, const double*, double*) override { return 0; }
  } loop;
  Vector w(2);
  w << 1.001, 1.001;
  const RestPoint rest = find_rest_point(loop, 0.0, w, Vector::Ones(2), 1e-12);
  EXPECT_EQ(rest.w.size(), 0);
  EXPECT_EQ(rest.newton_iterations, 2);
  EXPECT_EQ(rest.evaluations, 10);
}

TEST(RestPoint, AnUnstableRestPointIsNotAccepted) {
  Matrix J(2, 2);
  J << 0.5, 5.0, -5.0, 0.5;  // eigenvalues 0.5 +- 5i
  Vector w_star(2);
  w_star << 0.7, -0.4;
  QuadraticLoop loop(J, w_star);
  const RestPoint rest = find_rest_point(loop, 0.0, w_star, Vector::Ones(2), 1e-12);
  EXPECT_FALSE(rest.found);
  EXPECT_LT(rest.decay_rate, 0.0);
}

// The linearised solution about w* against the full nonlinear solution (CVODE, BDF at rtol
// 1e-13, a second method): from a state at distance d the difference is bounded by
// RestPoint::linearisation_error(d) relative to ||w*|| (variation of constants, rest_point.hpp),
// and it shrinks like d^2 (the remainder is quadratic). Measured: 1.9e-7 (d = 1e-3) and 4.9e-8
// (d = 5e-4) against the bounds 1.9e-6 and 4.8e-7, ratio 4.0 per halving of d.
TEST(RestPoint, LinearisedSolutionAgreesWithTheNonlinearOneToItsBound) {
  const Vector w_star = focus_rest_point();
  QuadraticLoop loop = stable_focus_loop();
  const Vector scale = Vector::Ones(2);
  const RestPoint rest = find_rest_point(loop, 0.0, w_star + Vector::Constant(2, 1e-9), scale, 1e-12);
  ASSERT_EQ(rest.w.size(), 2);
  CvodeSettings settings;
  settings.bdf = true;
  settings.rtol = 1e-13;
  settings.atol.assign(2, 1e-16);
  CvodeIntegrator cvode(loop, settings);
  double previous = 0;
  for (double d : {1e-3, 5e-4}) {
    Vector w_c = w_star;
    w_c[0] += d * w_star.norm();
    cvode.reset(0.0, w_c);
    double worst = 0;
    for (double tau : {0.05, 0.2, 0.5, 1.0, 3.0}) {
      while (cvode.s() < tau) ASSERT_NE(cvode.step(tau), CvodeIntegrator::Outcome::failure);
      Vector exact(2);
      cvode.dense(tau, exact, 0);
      worst = std::max(worst, (rest.linearised(w_c, tau) - exact).norm() / w_star.norm());
    }
    SCOPED_TRACE("d = " + std::to_string(d) + ": worst " + std::to_string(worst));
    EXPECT_GT(worst, 0.0);
    EXPECT_LE(worst, rest.linearisation_error(d));
    if (previous > 0) {
      EXPECT_NEAR(previous / worst, 4.0, 0.5);  // quadratic in d
    }
    previous = worst;
  }
}

// y' = M y, a decaying spiral with the closed form y(s) = e^{-s/10} R(2 s) y(0).
class SpiralLoop final : public OdeSystem {
 public:
  int dimension() const override { return 2; }
  int root_count() const override { return 0; }
  int rhs(double, const double* y, double* dy) override {
    dy[0] = -0.1 * y[0] + 2.0 * y[1];
    dy[1] = -2.0 * y[0] - 0.1 * y[1];
    return 0;
  }
  int roots(double, const double*, double*) override { return 0; }
  static Vector exact(double s) {
    Vector y(2);
    y << std::exp(-0.1 * s) * std::cos(2.0 * s), -std::exp(-0.1 * s) * std::sin(2.0 * s);
    return y;
  }
};

struct SpiralRun {
  long steps_to_half = 0, steps = 0;
  Vector y_end;
  std::vector<double> s;  // every step's end
};

// Steps to s = 5 one at a time from y(0) = (1, 0); at s >= 2.5 the tolerances are multiplied by
// `factor_after_half` between two steps, without a reset.
SpiralRun run_spiral(bool between_steps, double factor_after_half) {
  SpiralLoop loop;
  CvodeSettings settings;
  settings.rtol = 1e-10;
  settings.atol.assign(2, 1e-12);
  settings.tolerances_between_steps = between_steps;
  CvodeIntegrator cvode(loop, settings);
  SpiralRun run;
  cvode.reset(0.0, SpiralLoop::exact(0.0));
  bool changed = false;
  while (cvode.s() < 5.0) {
    if (cvode.step(5.0) == Integrator::Outcome::failure) {
      ADD_FAILURE() << cvode.failure_message();
      break;
    }
    run.s.push_back(cvode.s());
    if (!changed && cvode.s() >= 2.5) {
      changed = true;
      run.steps_to_half = cvode.steps();
      if (factor_after_half != 1.0) cvode.set_tolerance_factor(factor_after_half);
    }
  }
  run.steps = cvode.steps();
  run.y_end = cvode.y();
  return run;
}

// The noisy runs' physical phase moves its tolerances between steps without a restart
// (Simulator::Run::tune_physical). Ground truths: CVODE's own error weights (the weight function
// given with tolerances_between_steps must be the same arithmetic: every step bitwise the same),
// and the closed form of the spiral (a tolerance moved between steps takes effect: looser, fewer
// steps and a larger error, within the looser tolerance's reach). Measured: 167 steps (69 after
// s = 2.5) and error 7.5e-10 at rtol 1e-10 throughout; with rtol 1e-7 from s = 2.5 on, 27 steps
// after it and error 3.8e-7 (a global error of ~4 tolerances over ~3 turns); bounds 0.8x the
// steps and 20 tolerances. (Without the given weight function, CVodeSVtolerances between steps
// leaves SUNDIALS 6's weight function without its data: the next step crashed.)
TEST(Integrator, TolerancesMoveBetweenStepsWithoutARestart) {
  const SpiralRun own = run_spiral(false, 1.0), given = run_spiral(true, 1.0);
  ASSERT_EQ(own.s.size(), given.s.size());
  for (std::size_t k = 0; k < own.s.size(); ++k) EXPECT_EQ(own.s[k], given.s[k]) << "step " << k;
  EXPECT_EQ(own.y_end, given.y_end);
  const double tight_error = (own.y_end - SpiralLoop::exact(5.0)).norm();
  EXPECT_LT(tight_error, 1e-8);
  const SpiralRun loose = run_spiral(true, 1e3);
  EXPECT_EQ(loose.steps_to_half, own.steps_to_half);
  EXPECT_LT(loose.steps - loose.steps_to_half, 0.8 * (own.steps - own.steps_to_half));
  const double loose_error = (loose.y_end - SpiralLoop::exact(5.0)).norm();
  EXPECT_GT(loose_error, 10.0 * tight_error);
  EXPECT_LT(loose_error, 2e-6);
}

// An independent reference for the fast regime: per held value q1_k, the measurement itself,
//     x_hat' = A x_hat + B u(x_hat) - A q1_k,     x = x_hat - q1_k,
// in the plant's coordinates (not the simulator's xi), scaled per held value by ||x_hat(t_k)||,
// BDF at 1/100 of the run's rtol from a fresh start at every jump, stepped through every held
// value to its end (no rest point, no polar phase, no hand-over, no rescaling). Centred on x_hat
// like the simulator's physical phase, it differs from it in everything else; centred on x = 0
// (noise_fidelity_test.cpp) the same runs cost the reference ~1e6 steps.
class MeasurementLoop final : public OdeSystem {
 public:
  MeasurementLoop(const design::PrescribedTimeDesign& d, const control::ControllerOptions& options,
                  const Vector& x0)
      : A_(d.A), B_(d.B),
        law_(control::make_controller(options, control::FeedbackGains{d.K0, d.KT, d.PT, d.Gd, d.T})),
        ws_(law_->make_workspace()), p_(d.A.rows()), u_(d.B.cols()) {
    law_->reset(x0, ws_);
  }
  void hold(const Vector& q1, double scale) {
    p_ = -A_ * q1;
    S_ = scale;
  }
  int dimension() const override { return static_cast<int>(A_.rows()); }
  int root_count() const override { return 0; }
  int rhs(double, const double* w, double* dw) override {
    const Vector x_hat = S_ * Eigen::Map<const Vector>(w, dimension());
    law_->control(0.0, x_hat, u_, ws_);
    Eigen::Map<Vector>(dw, dimension()) = (A_ * x_hat + B_ * u_ + p_) / S_;
    return 0;
  }
  int roots(double, const double*, double*) override { return 0; }

 private:
  Matrix A_, B_;
  std::unique_ptr<const control::Controller> law_;
  control::ControllerWorkspace ws_;
  Vector p_, u_;
  double S_ = 1;
};

// x at `times` (the run's samples, on the jumps and in the middle of every held value), from x0
// at t = 0, or (a window, `times` in [t_start, horizon]) from the state x_start at t_start; the law
// is the run's from x0 either way (fxt's normalisation c).
Matrix measurement_reference(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                             const Vector& times, double rtol, long& steps, double t_start = 0.0,
                             const Vector* x_start = nullptr) {
  plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), x0.size());
  q1.prepare(spec.horizon);
  MeasurementLoop loop(spec.design, spec.controller, x0);
  CvodeSettings settings;
  settings.bdf = true;
  settings.rtol = rtol;
  settings.atol.assign(x0.size(), 1e-3 * rtol);  // w = x_hat / S is O(1)
  CvodeIntegrator cvode(loop, settings);
  Matrix out(x0.size(), times.size());
  Vector x = x_start ? *x_start : x0, q(x0.size());
  double t = t_start;
  Eigen::Index k = 0;
  steps = 0;
  while (k < times.size()) {
    q1.value(t, q);
    const double stop = std::min(q1.next_breakpoint(t), spec.horizon);
    const Vector x_hat = x + q;
    const double S = x_hat.norm();
    loop.hold(q, S);
    cvode.reset(t, x_hat / S);
    // x is continuous at a jump: a sample within rounding of it (k h against the jump's own
    // k' h) takes x there.
    const double near = 1e-12 * spec.horizon;
    while (k < times.size() && times[k] <= t + near) out.col(k++) = x;
    while (cvode.s() < stop) {
      const double limit = k < times.size() && times[k] < stop - near ? times[k] : stop;
      if (cvode.step(limit) == CvodeIntegrator::Outcome::failure) {
        ADD_FAILURE() << "reference: " << cvode.failure_message() << " at t = " << cvode.s() << " limit " << limit;
        return Matrix();
      }
      if (k < times.size() && cvode.s() >= times[k] && times[k] < stop - near)
        out.col(k++) = S * cvode.y() - q;
    }
    x = S * cvode.y() - q;
    t = stop;
    steps = cvode.steps();
    if (t >= spec.horizon) break;
  }
  while (k < times.size()) out.col(k++) = x;
  return out;
}

ClosedLoopSpec small_noise_oscillator(control::ControllerKind kind, double amplitude,
                                      double period, double horizon) {
  ClosedLoopSpec spec;
  spec.design = design::paper_oscillator_design(1.0);
  spec.controller.kind = kind;
  spec.horizon = horizon;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(2, amplitude);
  spec.noise.signal.period = period;
  spec.output.final_window = 0.1;
  return spec;
}

struct Agreement {
  double worst = 0, spread = 0, sup_after_T = 0, worst_after_T = 0;
  double worst_time = 0, sup = 0;  // where the worst difference is; sup ||x_ref||
  long run_steps = 0, reference_steps = 0;
  Vector t, difference, size;  // per sample: |x - x_ref|, |x_ref| (for diagnosis)
  Matrix x, x_ref;               // the run's and the reference's samples (for diagnosis)
};

Agreement agree(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed) {
  Agreement a;
  Simulator sim(spec);
  const RunResult res = sim.run(x0, seed);
  EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
  a.run_steps = res.steps;
  long coarse_steps = 0;
  const Matrix fine = measurement_reference(spec, x0, seed, res.t, 1e-2 * spec.integrator.rtol,
                                            a.reference_steps);
  const Matrix coarse = measurement_reference(spec, x0, seed, res.t, 1e-1 * spec.integrator.rtol,
                                              coarse_steps);
  EXPECT_EQ(fine.cols(), res.t.size());
  EXPECT_EQ(coarse.cols(), res.t.size());
  if (fine.cols() != res.t.size() || coarse.cols() != res.t.size()) return a;
  a.t = res.t;
  a.x = res.x;
  a.x_ref = fine;
  a.difference.resize(res.t.size());
  a.size.resize(res.t.size());
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    const double difference = (res.x.col(k) - fine.col(k)).norm();
    a.difference[k] = difference;
    a.size[k] = fine.col(k).norm();
    if (difference > a.worst) a.worst_time = res.t[k];
    a.worst = std::max(a.worst, difference);
    a.sup = std::max(a.sup, fine.col(k).norm());
    a.spread = std::max(a.spread, (fine.col(k) - coarse.col(k)).norm());
    if (res.t[k] > spec.design.T) {
      a.sup_after_T = std::max(a.sup_after_T, fine.col(k).norm());
      a.worst_after_T = std::max(a.worst_after_T, (res.x.col(k) - fine.col(k)).norm());
    }
  }
  return a;
}

// The fast regime after T (noise 1e-6 ||x0|| held 1e-2 on the paper's oscillator from
// x0 = (0.2, 0), horizon 1.2: 20 held values after T, each a transient of x_hat from r ~ 1e-4 to
// its rest point r* ~ 2e-7 and then the rest point for the rest of the held value). Samples on
// every jump and in the middle of every held value, where the run is at a rest point it jumped
// to (the linearised solution about it, or the rest point itself). Tolerance 1e-7 ||x0|| (as
// noise_fidelity_test.cpp). After T each held value after one that ended at its rest point is
// integrated at the fast regime's relative tolerance kNoisyTransientAccuracy / r_hat (simulator.cpp,
// "The fast regime"), for an error ~K 3e-10 ||x0|| (K ~ 20 for ct, ~60 for fxt): measured worst
// after T 5.2e-9 / 5.2e-9 / 1.8e-8 ||x0|| (ct / pt / fxt) against sup ||x|| 4.5e-4 / 4.5e-4 /
// 7.3e-4 there; bound 5e-8 ||x0||. Steps 3,938 / 3,945 / 11,156 (4,221 / 4,219 / 11,976 with the
// linearised solution about the rest point at the transient's relative tolerance, Run::rest_until);
// with Newton's give-up at the rest points (rest_point.cpp) 3,938 / 3,939 / 11,176, errors
// unchanged to 3 digits; with the held values after a rest point in the centred polar
// coordinates (centred_polar_integrator.hpp, the one-step pair at 3x the fast regime's tolerance)
// worst 9.3e-9 / 9.3e-9 / 1.4e-8 ||x0|| (after T 9.3e-9 / 9.3e-9 / 1.3e-8) at 2,350 / 2,348 /
// 6,166 steps; with DOP853's 8th-order method there (kCentredPolarLooseningDop853) worst 6.4e-9 /
// 6.4e-9 / 1.17e-8 ||x0|| (after T 6.4e-9 / 6.4e-9 / 9.9e-9) at 1,517 / 1,511 / 3,560 steps;
// bounds 5 % above: 1,593 / 1,593 / 3,738 (Dormand-Prince 5(4) there fails them)
// (the run's own absolute accuracy throughout, simulator.cpp "The accuracy of noisy runs": 1.47e-8
// / 1.47e-8 / 1.42e-8 ||x0|| at 4,607 ct steps, and with its tolerances moved without restarts
// 4,280 / 15,316 steps for ct / fxt). (With rtol relative to x_hat it was 5.3e-14 / 4.6e-14 /
// 2.8e-13 absolute, and the bound 2e-9 sup ||x||: that accuracy, 1e-18 ||x0|| per step, is what
// the criterion gives up, at 4.4x fewer steps.)
TEST(RestPoint, FastRegimeAgreesWithAMeasurementCentredReference) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  for (auto kind : {control::ControllerKind::ct, control::ControllerKind::pt,
                    control::ControllerKind::fxt}) {
    auto spec = small_noise_oscillator(kind, 1e-6 * x0.norm(), 1e-2, 1.2);
    spec.output.sample_period = 1e-4;
    const Agreement a = agree(spec, x0, 1);
    SCOPED_TRACE(control::to_string(kind) + ": worst " + std::to_string(a.worst) +
                 ", after T " + std::to_string(a.worst_after_T) + " of sup " +
                 std::to_string(a.sup_after_T) + ", steps " + std::to_string(a.run_steps) +
                 " (reference " + std::to_string(a.reference_steps) + ")");
    EXPECT_LT(a.spread, 1e-8 * x0.norm());
    EXPECT_LT(a.worst, 1e-7 * x0.norm());
    EXPECT_GT(a.sup_after_T, 1e-4);  // the transients were sampled
    EXPECT_LT(a.worst_after_T, 5e-8 * x0.norm());
    EXPECT_LE(a.run_steps, kind == control::ControllerKind::fxt ? 3738 : 1593);
  }
}

// The cost of the fast regime (README, "Known limits"): ct under noise 1e-6 ||x0|| held 1e-2,
// horizon 2 (200 held values, 100 after T). Before the rest points it took 208,245 steps (BDF
// after 1,000 Adams steps in a held value, ~2,050 per held value after T); with the rest points
// 95,053 (~915 per held value after T); with the linearised solution about each rest point 86,021
// (~825 per held value after T); with the physical phase at the run's own accuracy (simulator.cpp,
// "The accuracy of noisy runs") 19,542: ~175 Adams steps per held value after T, ~130 of them in
// the transient's swing (x_hat out to ~1e3 times the noise and back, at tolerance rtol ||x0|| /
// ||x_hat|| ~ 3e-9) and the rest into the focus; with the fast regime's tolerance
// (simulator.cpp, "The fast regime": one relative tolerance per held value from its jump's
// homogeneous size, moved with the swing's scale without restarts, and the rest point's linearised
// solution from where its error is below that accuracy in absolute terms) 16,280, ~154 per held
// value after T; with the held values after a rest point in the centred polar coordinates
// (centred_polar_integrator.hpp) 8,289, ~73 per held value after T; with DOP853's 8th-order
// method there 3,907, ~29 per held value after T. Bound: the step budget 2,000 + 20 per held
// value = 6,000 (fails against Dormand-Prince 5(4) there, 8,149 for this seed).
TEST(RestPoint, FastRegimeCostsOneTransientPerHeldValue) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  auto spec = small_noise_oscillator(control::ControllerKind::ct, 1e-6 * x0.norm(), 1e-2, 2.0);
  spec.output.keep_samples = false;
  Simulator sim(spec);
  const RunResult res = sim.run(x0, 1);
  ASSERT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LE(res.steps, 2000 + 20 * 200);
}

// Two cells of the step budget (bench/README.md, "Noisy runs against the step budget") that the run's own
// accuracy (simulator.cpp, "The accuracy of noisy runs") brought within it, each run with
// max_steps = its budget 2,000 + 20 per held value over the horizon 2 T (a run over it fails):
//   * u_ct under noise 1e-3 ||x0|| held 1e-2 (budget 6,000; measured 5,343 steps, 10,619 before;
//     now 755 with its held values in the centred polar coordinates, SlowHeldValues... below),
//     checked against the measurement-centred reference above over the whole horizon, 64 samples
//     per held value; tolerance 1e-7 ||x0|| (noise_fidelity_test.cpp), measured 4.9e-9 ||x0||
//     (reference spread 2.0e-11);
//   * u_fxt under noise 1e-6 ||x0|| held 1e-4 (budget 402,000; measured 161,561, 804,297 before):
//     its transients outlast the hold, so no rest point is reached and every held value is
//     integrated, by the one-step method, to rtol ||x0|| instead of rtol ||x_hat||. Measured once
//     against the same reference: 4.2e-8 ||x0|| (spread 6.7e-10), but the reference needs 6.0 M BDF
//     steps (~15 s), so only the budget is checked here.
TEST(RestPoint, RunsAtTheirOwnAccuracyStayWithinTheStepBudget) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  {
    auto spec = small_noise_oscillator(control::ControllerKind::ct, 1e-3 * x0.norm(), 1e-2, 2.0);
    spec.output.sample_period = 1e-2 / 64;
    spec.integrator.max_steps = 2000 + 20 * 200;
    const Agreement a = agree(spec, x0, 1);
    SCOPED_TRACE("ct: worst " + std::to_string(a.worst / x0.norm()) + " ||x0||, spread " +
                 std::to_string(a.spread / x0.norm()) + ", steps " + std::to_string(a.run_steps));
    EXPECT_LE(a.run_steps, spec.integrator.max_steps);
    EXPECT_LT(a.spread, 1e-8 * x0.norm());
    EXPECT_LT(a.worst, 1e-7 * x0.norm());
  }
  auto spec = small_noise_oscillator(control::ControllerKind::fxt, 1e-6 * x0.norm(), 1e-4, 2.0);
  spec.output.keep_samples = false;
  spec.integrator.max_steps = 2000 + 20 * 20000;
  Simulator sim(spec);
  const RunResult res = sim.run(x0, 1);
  EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LE(res.steps, spec.integrator.max_steps);
}

// The final window's sup ||x|| of a noisy run without samples (a sweep's final_residual) against
// the maximum over samples every 2e-6 T of the same run (ground truth to the samples' spacing: the
// run with samples is the same trajectory, samples do not perturb it). At the noisy runs' own
// accuracy a transient's swing takes few steps, and the maximum over step ends alone was low by
// 2.9e-3 (ct, noise 1e-6 ||x0|| held 1e-2, horizon 2, window 0.1 T, the run of `ptsim run` with
// scenario seed 1); with 3 interior points per step in the window
// (Simulator::Run::record_state_inside_step) measured 4.3e-5 low; with DOP853's longer steps in
// the centred polar coordinates 7.8e-4 low with 3 interior points, 1.8e-4 with 7, and with the
// golden-section search on the accurate dense output where a step may hold the sup (now) 1.1e-6
// high (the search finds the peak between the samples). Bound 5e-4 (fails against the step ends
// alone, and against 3 interior points of DOP853's steps).
TEST(RestPoint, FinalResidualOfANoisyRunReachesThePeakInsideSteps) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  auto spec = small_noise_oscillator(control::ControllerKind::ct, 1e-6 * x0.norm(), 1e-2, 2.0);
  spec.output.final_window = 0.1;
  spec.output.keep_samples = false;
  const std::uint64_t seed = 10451216379200822465ULL;  // `ptsim run`'s run of scenario seed 1
  const RunResult plain = Simulator(spec).run(x0, seed);
  spec.output.keep_samples = true;
  spec.output.sample_period = 2e-6;
  const RunResult sampled = Simulator(spec).run(x0, seed);
  double sup = 0;
  for (Eigen::Index k = 0; k < sampled.t.size(); ++k)
    if (sampled.t[k] >= spec.horizon - spec.output.final_window)
      sup = std::max(sup, sampled.x.col(k).norm());
  EXPECT_EQ(plain.steps, sampled.steps);  // the same run
  EXPECT_LT(std::abs(plain.final_residual / sup - 1.0), 5e-4);
}

// The fast regime's tolerance (simulator.cpp, "The fast regime") over the whole horizon of three
// over-budget cells held 1e-1 (bench/README.md, "Noisy runs against the step budget"; ten held values after
// T, each a transient into its rest point), against the measurement-centred reference above,
// samples every 1e-4 T (5-10 in every transient): tolerance 1e-7 ||x0|| (item 3 of the
// fidelity requirement, noise_fidelity_test.cpp). Measured (worst over the run / steps):
// ct noise 1e-6 ||x0|| 1.01e-8 ||x0|| / 2,531; fxt noise 1e-6 1.16e-8 / 3,868; fxt noise 1e-3
// 2.84e-8 / 4,133 (the same cells by `ptsim run` of the scenario, seed 1: 2,814 / 4,665 / 4,399
// steps before, 2,351 / 3,673 / 3,752 now; with Newton's give-up, rest_point.cpp, 2,531 / 3,840 /
// 4,133 here and 2,373 / 3,673 / 3,737 by `ptsim run`, errors unchanged to 3 digits; with the
// held values after a rest point in the centred polar coordinates, centred_polar_integrator.hpp,
// 8.1e-9 / 1.4e-8 / 7.1e-9 ||x0|| at 1,727 / 2,837 / 2,933 steps here, 1,627 / 2,688 / 2,464 by
// `ptsim run`; with DOP853's 8th-order method there 5.5e-9 / 8.1e-9 / 4.4e-9 at 1,310 / 2,281 /
// 1,982, by `ptsim run` 1,222 / 2,118 / 1,539). Step bounds 5 % above the counts measured.
TEST(RestPoint, FastRegimeHeldLongAgreesWithTheReferenceOverTheWholeHorizon) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  struct Cell {
    control::ControllerKind kind;
    double noise;
    long steps;
  };
  for (const Cell& cell : {Cell{control::ControllerKind::ct, 1e-6, 1310},
                           Cell{control::ControllerKind::fxt, 1e-6, 2281},
                           Cell{control::ControllerKind::fxt, 1e-3, 1982}}) {
    auto spec = small_noise_oscillator(cell.kind, cell.noise * x0.norm(), 1e-1, 2.0);
    spec.output.sample_period = 1e-4;
    const Agreement a = agree(spec, x0, 1);
    SCOPED_TRACE(control::to_string(cell.kind) + " noise " + std::to_string(cell.noise) +
                 ": worst " + std::to_string(a.worst / x0.norm()) + " ||x0||, spread " +
                 std::to_string(a.spread / x0.norm()) + ", steps " + std::to_string(a.run_steps));
    EXPECT_LT(a.spread, 1e-8 * x0.norm());
    EXPECT_LT(a.worst, 1e-7 * x0.norm());
    EXPECT_GT(a.sup_after_T, 1e-4);  // the transients were sampled
    EXPECT_LE(a.run_steps, static_cast<long>(1.05 * cell.steps));
  }
}


// The held values that do not end at their rest point (slow transients outlasting the hold), in
// the centred polar coordinates by DOP853 with its accurate samples (simulator.cpp,
// Run::restart_physical; kCentredSlowLoosening) instead of CVODE's Adams in t: the two cells
// that were over the step budget (bench/README.md, "Noisy runs against the step budget") and the same
// noises for ct, over the whole horizon against the measurement-centred reference above (an
// independent integration, CVODE at 1e-2 rtol with a stop at every jump), samples every 1e-4 T:
// tolerance 1e-7 ||x0|| (item 3 of the fidelity requirement, noise_fidelity_test.cpp). Measured
// (worst over the run ||x0|| / steps; Adams in t before): fxt noise 1e-3 held 1e-2 1.01e-8 /
// 3,129 (1.01e-8 / 13,485, budget 6,000); fxt noise 1e-1 held 1e-1 5.1e-9 / 853 (5.1e-9 / 2,710,
// budget 2,400); ct noise 1e-3 held 1e-2 4.9e-9 / 755 (4.9e-9 / 5,318); ct noise 1e-1 held 1e-1
// 2.3e-9 / 266 (2.3e-9 / 989). Step bounds 5 % above the counts measured, and the budget.
TEST(RestPoint, SlowHeldValuesAgreeWithTheReferenceWithinTheStepBudget) {
  Vector x0(2);
  x0 << 0.2, 0.0;
  struct Cell {
    control::ControllerKind kind;
    double noise, hold;
    long steps;
  };
  for (const Cell& cell : {Cell{control::ControllerKind::fxt, 1e-3, 1e-2, 3129},
                           Cell{control::ControllerKind::fxt, 1e-1, 1e-1, 853},
                           Cell{control::ControllerKind::ct, 1e-3, 1e-2, 755},
                           Cell{control::ControllerKind::ct, 1e-1, 1e-1, 266}}) {
    auto spec = small_noise_oscillator(cell.kind, cell.noise * x0.norm(), cell.hold, 2.0);
    spec.output.sample_period = 1e-4;
    const Agreement a = agree(spec, x0, 1);
    SCOPED_TRACE(control::to_string(cell.kind) + " noise " + std::to_string(cell.noise) +
                 " held " + std::to_string(cell.hold) + ": worst " +
                 std::to_string(a.worst / x0.norm()) + " ||x0||, spread " +
                 std::to_string(a.spread / x0.norm()) + ", steps " + std::to_string(a.run_steps));
    EXPECT_LT(a.spread, 1e-8 * x0.norm());
    EXPECT_LT(a.worst, 1e-7 * x0.norm());
    EXPECT_GT(a.sup_after_T, 1e-2 * cell.noise * x0.norm());  // the transients were sampled
    const long budget = 2000 + static_cast<long>(std::round(20 * 2.0 / cell.hold));
    EXPECT_LE(a.run_steps, budget);
    EXPECT_LE(a.run_steps, static_cast<long>(1.05 * cell.steps));
  }
}

// The fast-mode plant (A = [[7000, 1], [-1, 6]], B = e_2, x0 = (0.001, 1)) under fxt: its rest
// points after each jump have eigenvalues ~(-1e7..-9e7 +- 1.4e8 i) / T, kappa ~1.9e3 and
// ||J|| / alpha ~3e3, so the linearised solution's bound (rest_point.hpp) needs a distance below
// ~1e-9, and DOP853 in the centred coordinates, held at its stability limit (h |mu| ~ 6.5), hovered
// at 1e-9..1e-8: noise 1e-6 ||x0|| held 1e-2 reached the step limit (200,001 steps) at t = 0.248.
// Such a held value now finishes on BDF (simulator.cpp, kRestStiffStability). Noise 1e-3 ||x0||
// held 1e-1 against the measurement-centred reference above (BDF at 1e-2 rtol, fresh at every
// jump, samples every 1e-3 T) over the whole horizon 2: tolerance 1e-7 ||x0|| (item 3 of the
// fidelity requirement), the reference's spread 10x below it; measured 4.3e-8 ||x0||, spread
// 2.3e-9, 2,170 steps (within the budget 2,400; 3,388 before, scenario seed) against the
// reference's 193,153. Noise 1e-6 held 1e-2: the reference did not finish within 300 s, so the run
// only: it reaches the horizon, 14,520 steps (over the budget 6,000 by 2.4x; ~50 of its ~65 steps
// per held value are the transient into the rest point). Step bounds 5 % above the counts.
TEST(RestPoint, FastModePlantRestPointsAtTheStabilityLimitFinishOnBdf) {
  Matrix A(2, 2), B(2, 1);
  A << 7000, 1, -1, 6;
  B << 0, 1;
  Vector x0(2);
  x0 << 0.001, 1.0;
  struct Cell {
    double noise, period;
    long steps;
  };
  for (const Cell& cell : {Cell{1e-3, 1e-1, 2170}}) {
    ClosedLoopSpec spec;
    spec.design = design::design_prescribed_time(A, B, 1.0);
    spec.controller.kind = control::ControllerKind::fxt;
    spec.horizon = 2.0;
    spec.noise.signal.kind = plant::SignalKind::random;
    spec.noise.signal.amplitude = Vector::Constant(2, cell.noise * x0.norm());
    spec.noise.signal.period = cell.period;
    spec.output.sample_period = 1e-3;
    spec.output.final_window = 0.1;
    const Agreement a = agree(spec, x0, 1);
    std::ostringstream trace;
    trace << "noise " << cell.noise << " held " << cell.period << ": worst " << a.worst / x0.norm()
          << " ||x0||, spread " << a.spread / x0.norm() << ", steps " << a.run_steps
          << " (reference " << a.reference_steps << ")";
    SCOPED_TRACE(trace.str());
    EXPECT_LT(a.spread, 1e-8 * x0.norm());
    EXPECT_LT(a.worst, 1e-7 * x0.norm());
    EXPECT_LE(a.run_steps, static_cast<long>(1.05 * cell.steps));
  }
  // The cell that reached the step limit: its reference (BDF centred on x_hat through 200 fast
  // transients) did not finish within 300 s, so only the run: it reaches the horizon.
  ClosedLoopSpec spec;
  spec.design = design::design_prescribed_time(A, B, 1.0);
  spec.controller.kind = control::ControllerKind::fxt;
  spec.horizon = 2.0;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(2, 1e-6 * x0.norm());
  spec.noise.signal.period = 1e-2;
  Simulator sim(spec);
  const RunResult res = sim.run(x0, 1);
  EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
  EXPECT_LE(res.steps, static_cast<long>(1.05 * 14520));
}

// A scenario's spec with uniform samples every `sample_period` (the measurement-centred reference
// is compared at every sample).
ClosedLoopSpec uniformly_sampled(const scenario::Scenario& s, double sample_period) {
  ClosedLoopSpec spec = scenario::closed_loop_spec(s);
  spec.output.sampling = OutputSampling::uniform;
  spec.output.sample_period = sample_period;
  spec.output.final_window = 0.1;
  return spec;
}

// The collapse's tolerance (centred_polar_integrator.hpp, kCollapseTimeScales): the attitude
// plant under u_fxt and noise 1e-6 ||x0|| held T/100 (the audit's cell, tools/plant_audit.py at
// T = 1, run seed of its master seed 1). fxt's arrival before T hands over at t = 0.33, and each
// of the 167 held values after it is a collapse of rho by ~9.3 from its jump to its rest point at
// ~6 DOP853 steps per turn of the nominal flow, ~37 steps each: 6,504 steps over 2 T, over the
// budget 2,000 + 20 x 200 = 6,000. With the tolerance loosened along the collapse 5,564. Checked:
// the budget, and against the measurement-centred reference above with samples every 1e-5 T (~40
// inside each transient; samples every T/800 see only rest points: 6.3e-11 ||x0||) over the
// whole horizon within the 1e-7 ||x0||, its spread 10x below.
// Measured: worst 3.95e-8 ||x0|| before, 1.9e-8 now (spread 2.0e-11).
TEST(RestPoint, FixedTimeLawOnTheAttitudePlantUnderSmallNoiseWithinBudget) {
  const auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) +
                                              "/scenarios/plant_spacecraft_attitude.yaml");
  const Vector x0 = s.initial_states.front();
  ClosedLoopSpec spec = uniformly_sampled(s, 1e-5);
  spec.controller.kind = control::ControllerKind::fxt;
  spec.horizon = 2.0;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(x0.size(), 1e-6 * x0.norm());
  spec.noise.signal.period = 1e-2;
  const Agreement a = agree(spec, x0, run_seed(1, 0));
  std::ostringstream trace;
  trace << "worst " << a.worst / x0.norm() << " ||x0||, spread " << a.spread / x0.norm()
        << ", steps " << a.run_steps << " (reference " << a.reference_steps << ")";
  SCOPED_TRACE(trace.str());
  EXPECT_LT(a.spread, 1e-8 * x0.norm());
  EXPECT_LT(a.worst, 1e-7 * x0.norm());
  EXPECT_LE(a.run_steps, 2000 + 20 * 200);
}

// Dense samples where the transients are (issue 12 item 3: <= 1e-7 ||x0|| over the whole
// horizon). Samples every half hold see most held values after T at their rest points; inside the
// transients (samples every 1e-5 T, ~1,000 per held value; DISABLED_MeasureScenarioFileAgainst...
// below) the audit's worst cells had their errors where a transient ends (simulator.cpp,
// kRestPlainNormSlack, kPtCtSlowToleranceCap). A reference over the whole horizon 2 T costs
// 1.4-6.8 M BDF steps, so these tests compare a window [t_a, t_b] of held values around the worst
// time, the run's horizon t_b (its trajectory up to there is the same; checked on the DC motor:
// the same worst error to 6 digits). The reference starts at the jump t_a
//   * from a state of its own where the held value before t_a ends at its rest point: that rest
//     point x_hat* of the measurement loop under that held value (Newton on the reference's loop,
//     reference_rest_point; it depends on the held value only), and the test checks that the run's
//     state at t_a is within kWindowStartGap ||x0|| of it;
//   * else from the run's state at t_a: then it checks the error made inside the window only (the
//     cart-pole under fxt reaches no rest point after T; on the triple integrator's window the
//     run's state at t = 1.69 was 9.4e-7 ||x0|| from that rest point, its third component 1.1e-6
//     where the rest point's is 0: that held value had not ended there, though the run took its
//     rest point's linearised solution from t = 1.6897; not traced further).
constexpr double kWindowStartGap = 1e-9;

struct WindowAgreement {
  double worst = 0, worst_time = 0, spread = 0, sup = 0, start_gap = -1;
  long run_steps = 0, reference_steps = 0;
};

// The audit's noisy cell of a plant of the library (tools/plant_audit.py's noise condition at
// T = 1: every component's noise uniform of amplitude `noise` ||x0||, held `hold` T, horizon 2 T,
// the error estimate off, the scenario's seed), samples every `sample_period`.
ClosedLoopSpec audit_noise_cell(const scenario::Scenario& s, control::ControllerKind kind,
                                double noise, double hold, double sample_period) {
  ClosedLoopSpec spec = uniformly_sampled(s, sample_period);
  const Vector x0 = s.initial_states.front();
  spec.controller.kind = kind;
  spec.horizon = 2.0 * spec.design.T;
  spec.integrator.error_estimate = false;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(x0.size(), noise * x0.norm());
  spec.noise.signal.period = hold * spec.design.T;
  return spec;
}

// The rest point x_hat* (A x_hat + B u(x_hat) - A q = 0) of the measurement loop under the held
// value q, near `guess`: Newton with a central-difference Jacobian, the test's own (not the
// engine's find_rest_point), in the components of xi = Phi^-1 x_hat (homogeneous_coordinates.hpp)
// each scaled by its size s_i = r^lambda_i at the guess's homogeneous size r = max_i
// |xi_i|^{1/lambda_i} (the components of a rest point differ by the homogeneous weights),
// difference steps 1e-6 s_i. Empty if it does not converge to 1e-14 of the scaled state.
Vector reference_rest_point(const ClosedLoopSpec& spec, const Vector& x0, const Vector& q,
                            const Vector& guess) {
  MeasurementLoop loop(spec.design, spec.controller, x0);
  loop.hold(q, 1.0);
  const auto c = HomogeneousCoordinates::from_design(spec.design);
  const Eigen::Index n = x0.size();
  Vector xi = c.Phi_inv * guess;
  double r = 0;
  for (Eigen::Index i = 0; i < n; ++i) r = std::max(r, std::pow(std::abs(xi[i]), 1.0 / c.lambda[i]));
  Vector scale(n);
  for (Eigen::Index i = 0; i < n; ++i) scale[i] = std::pow(r, c.lambda[i]);
  auto field = [&](const Vector& z) {  // the field in the scaled xi
    const Vector x_hat = c.Phi * z.cwiseProduct(scale);
    Vector f(n);
    loop.rhs(0.0, x_hat.data(), f.data());
    return Vector((c.Phi_inv * f).cwiseQuotient(scale));
  };
  Vector z = xi.cwiseQuotient(scale);
  for (int it = 0; it < 30; ++it) {
    Matrix J(n, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      Vector p = z, m = z;
      p[j] += 1e-6;
      m[j] -= 1e-6;
      J.col(j) = (field(p) - field(m)) / 2e-6;
    }
    const Vector step = J.partialPivLu().solve(field(z));
    z -= step;
    if (step.norm() <= 1e-14 * z.norm()) return c.Phi * z.cwiseProduct(scale);
  }
  return Vector();
}

// The run `res` of `spec` (horizon at least t_b) against the measurement-centred reference over
// its samples in [t_a, t_b] (jumps of the noise; above); `own_start`: from the reference's rest
// point of the held value before t_a, else from the run's state at t_a.
WindowAgreement agree_in_window(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                                const RunResult& res, double t_a, double t_b, bool own_start) {
  WindowAgreement a;
  EXPECT_EQ(res.status, RunStatus::not_settled) << res.message;
  a.run_steps = res.steps;
  const double near = 1e-12 * spec.horizon;
  Eigen::Index k0 = 0, k1 = 0;
  while (k0 < res.t.size() && res.t[k0] < t_a - near) ++k0;
  for (k1 = k0; k1 < res.t.size() && res.t[k1] <= t_b + near;) ++k1;
  EXPECT_LT(k0, k1);
  if (k0 >= k1) return a;
  const Vector times = res.t.segment(k0, k1 - k0);
  Vector x_a = res.x.col(k0);
  if (own_start) {
    plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), x0.size());
    q1.prepare(spec.horizon);
    Vector q(x0.size());
    q1.value(t_a - 0.5 * spec.noise.signal.period, q);  // the held value before t_a
    const Vector x_hat = reference_rest_point(spec, x0, q, x_a + q);
    EXPECT_EQ(x_hat.size(), x0.size()) << "Newton did not converge";
    if (x_hat.size() != x0.size()) return a;
    a.start_gap = (x_hat - q - x_a).norm();
    x_a = x_hat - q;
  }
  long coarse_steps = 0;
  const double rtol = spec.integrator.rtol;
  const Matrix fine = measurement_reference(spec, x0, seed, times, 1e-2 * rtol, a.reference_steps,
                                            times[0], &x_a);
  const Matrix coarse =
      measurement_reference(spec, x0, seed, times, 1e-1 * rtol, coarse_steps, times[0], &x_a);
  if (fine.cols() != times.size() || coarse.cols() != times.size()) {
    ADD_FAILURE() << "reference failed";
    return a;
  }
  for (Eigen::Index k = 0; k < times.size(); ++k) {
    const double d = (res.x.col(k0 + k) - fine.col(k)).norm();
    if (d > a.worst) a.worst = d, a.worst_time = times[k];
    a.spread = std::max(a.spread, (fine.col(k) - coarse.col(k)).norm());
    a.sup = std::max(a.sup, fine.col(k).norm());
  }
  return a;
}

std::string describe(const WindowAgreement& a, const Vector& x0) {
  std::ostringstream out;
  out << "worst " << a.worst / x0.norm() << " ||x0|| (t = " << a.worst_time << "), spread "
      << a.spread / x0.norm() << ", sup ||x_ref|| " << a.sup / x0.norm() << " ||x0||, ";
  if (a.start_gap >= 0)
    out << "start gap " << a.start_gap / x0.norm() << " ||x0||";
  else
    out << "from the run's state";
  out << ", steps " << a.run_steps
      << " (reference " << a.reference_steps << ")";
  return out.str();
}

// Measurement (not in the suite): agree_in_window on a scenario file's first run,
// PTSIM_WINDOW="t_a t_b [own]" (own: 1 from the reference's rest point, the default; 0 from the
// run's state), samples every PTSIM_FIDELITY_SAMPLE (default 2e-5 T).
TEST(RestPoint, DISABLED_MeasureScenarioFileInAWindow) {
  const char* file = std::getenv("PTSIM_FIDELITY_SCENARIO");
  const char* w = std::getenv("PTSIM_WINDOW");
  if (!file || !w) GTEST_SKIP() << "PTSIM_FIDELITY_SCENARIO or PTSIM_WINDOW not set";
  const auto s = scenario::load_scenario_file(file);
  const char* d = std::getenv("PTSIM_FIDELITY_SAMPLE");
  ClosedLoopSpec spec = uniformly_sampled(s, d ? std::atof(d) : 2e-5 * s.T);
  double t_a = 0, t_b = 0;
  int own = 1;
  std::istringstream(w) >> t_a >> t_b >> own;
  const Vector x0 = s.initial_states.front();
  spec.horizon = t_b;
  const RunResult res = Simulator(spec).run(x0, run_seed(s.seed, 0));
  const WindowAgreement a = agree_in_window(spec, x0, run_seed(s.seed, 0), res, t_a, t_b, own != 0);
  std::printf("%s [%g, %g]%s: %s\n", file, t_a, t_b, own ? " own start" : "",
              describe(a, x0).c_str());
}

// One of the audit's cells (audit_noise_cell, noise 1e-6 ||x0|| held 1e-2 T) against the
// measurement-centred reference in windows of held values, samples every 2e-5 T (~500 per held
// value; the transients' turns ~3e-4 T long on the DC motor), the run's horizon the last window's
// end. Each window must agree within `bound` ||x0||, the reference's spread 10x below it, and its
// transients be sampled (sup ||x_ref|| there >= 1e-2 ||x0||, ~1e4 times the noise).
struct DenseWindow {
  double t_a, t_b;
  bool own_start;
};
void expect_dense_windows(const std::string& plant, control::ControllerKind kind,
                          const std::vector<DenseWindow>& windows, double bound) {
  const auto s = scenario::load_scenario_file(std::string(PTSIM_SOURCE_DIR) + "/scenarios/plant_" +
                                              plant + ".yaml");
  const Vector x0 = s.initial_states.front();
  ClosedLoopSpec spec = audit_noise_cell(s, kind, 1e-6, 1e-2, 2e-5);
  spec.horizon = windows.back().t_b;
  const std::uint64_t seed = run_seed(s.seed, 0);
  const RunResult res = Simulator(spec).run(x0, seed);
  for (const DenseWindow& w : windows) {
    const WindowAgreement a = agree_in_window(spec, x0, seed, res, w.t_a, w.t_b, w.own_start);
    SCOPED_TRACE(plant + " " + control::to_string(kind) + " [" + std::to_string(w.t_a) + ", " +
                 std::to_string(w.t_b) + "]: " + describe(a, x0));
    EXPECT_LE(a.worst, bound * x0.norm());
    EXPECT_LE(a.spread, 0.1 * bound * x0.norm());
    EXPECT_GE(a.sup, 1e-2 * x0.norm());
    if (w.own_start) {
      EXPECT_LE(a.start_gap, kWindowStartGap * x0.norm());
    }
  }
}

// The DC motor's worst cells at dense samples (simulator.cpp, kRestPlainNormSlack and
// kPtCtSlowToleranceCap). Measured over the whole horizon 2 T (samples every 1e-5 T, the full
// reference): ct 9.14e-8 ||x0|| at t = 1.5185 before (just after a rest point's hand-over to its
// linearised solution) and 8.70e-8 at t = 1.8045 (slow held values), now 1.61e-8 (t = 1.418),
// 5,597 -> 5,783 steps. Windows: [1.51, 1.52] 9.05e-8 before, 1.96e-9 now; [1.74, 1.81] (the four
// held values without a rest point and the three before them) 8.70e-8 before, 6.9e-9 now; the run's
// state at the windows' starts within 2.7e-11 / 4.3e-14 ||x0|| of the reference's own rest point.
// Bound 5e-8 ||x0||: issue 12's 1e-7 with the margin 2 (fails before in both windows).
TEST(RestPoint, DenseSamplesOfTheDcMotorUnderTheContinuousLawAgreeWhereItsTransientsEnd) {
  expect_dense_windows("dc_motor", control::ControllerKind::ct,
                       {DenseWindow{1.51, 1.52, true}, DenseWindow{1.74, 1.81, true}}, 5e-8);
}

// The same under fxt: over the whole horizon 9.19e-8 ||x0|| at t = 1.5185 before, 1.42e-8 now
// (t = 1.913), 5,752 -> 5,880 steps; the window [1.51, 1.52] 9.19e-8 before, 2.56e-9 now, the
// run's state at 1.51 within 7.0e-10 ||x0|| of the reference's rest point. Bound 5e-8 ||x0||.
TEST(RestPoint, DenseSamplesOfTheDcMotorUnderTheFixedTimeLawAgreeWhereItsTransientsEnd) {
  expect_dense_windows("dc_motor", control::ControllerKind::fxt, {DenseWindow{1.51, 1.52, true}},
                       5e-8);
}

// The triple integrator and the cart-pole under fxt, each in the held value of its worst error
// over the whole horizon at samples every 1e-5 T, the reference from the run's state at the
// window's start (the run's state there within 1.8e-18 / 1.5e-10 ||x0|| of the whole-horizon
// reference's, so the window's error is the one made inside it). Triple integrator: whole
// horizon 1.41e-8 ||x0|| before (t = 1.699), 6.4e-9 now (t = 1.3636, 4,857 -> 5,017 steps);
// bound 2e-8 ||x0||. Cart-pole (no rest point is reached after T, unchanged: 3,991 steps): whole
// horizon 2.81e-8 at t = 1.7095, in the window 2.80e-8 (sup ||x_ref|| there 2.3 ||x0||, so 1.2e-8
// of the state); bound 1e-7 ||x0||.
TEST(RestPoint, DenseSamplesOfTheTripleIntegratorUnderTheFixedTimeLawAgree) {
  expect_dense_windows("triple_integrator", control::ControllerKind::fxt,
                       {DenseWindow{1.36, 1.37, false}}, 2e-8);
}
TEST(RestPoint, DenseSamplesOfTheCartPoleUnderTheFixedTimeLawAgree) {
  expect_dense_windows("cart_pole", control::ControllerKind::fxt,
                       {DenseWindow{1.70, 1.71, false}}, 1e-7);
}

// Measurement (not in the suite): a scenario file's first run against the measurement-centred
// reference, samples every PTSIM_FIDELITY_SAMPLE (default a thousandth of the hold: inside the
// transients), horizon PTSIM_FIDELITY_HORIZON (default the file's).
TEST(RestPoint, DISABLED_MeasureScenarioFileAgainstTheMeasurementCentredReference) {
  const char* file = std::getenv("PTSIM_FIDELITY_SCENARIO");
  if (!file) GTEST_SKIP() << "PTSIM_FIDELITY_SCENARIO not set";
  const auto s = scenario::load_scenario_file(file);
  const char* d = std::getenv("PTSIM_FIDELITY_SAMPLE");
  ClosedLoopSpec spec = uniformly_sampled(s, d ? std::atof(d) : 1e-3 * s.noise.signal.period);
  const Vector x0 = s.initial_states.front();
  if (const char* h = std::getenv("PTSIM_FIDELITY_HORIZON")) spec.horizon = std::atof(h);
  const Agreement a = agree(spec, x0, run_seed(s.seed, 0));
  std::printf("%s: worst %.3e ||x0|| (t = %.6g, sup ||x|| %.3g ||x0||), after T %.3e, spread %.3e, "
              "steps %ld (reference %ld)\n",
              file, a.worst / x0.norm(), a.worst_time, a.sup / x0.norm(), a.worst_after_T / x0.norm(),
              a.spread / x0.norm(), a.run_steps, a.reference_steps);
  // PTSIM_FIDELITY_PROFILE set: per held value after T, its worst difference and largest state,
  // and the difference at its start (||x0||).
  // PTSIM_FIDELITY_DUMP="t0 t1": every sample in [t0, t1], x - x_ref and x_ref.
  if (const char* w = std::getenv("PTSIM_FIDELITY_DUMP")) {
    double t0 = 0, t1 = 0;
    std::istringstream(w) >> t0 >> t1;
    for (Eigen::Index k = 0; k < a.t.size(); ++k) {
      if (a.t[k] < t0 || a.t[k] > t1) continue;
      std::printf("%.7f %.3e", a.t[k], a.difference[k] / x0.norm());
      for (Eigen::Index i = 0; i < x0.size(); ++i) std::printf(" %.3e", (a.x(i, k) - a.x_ref(i, k)) / x0.norm());
      for (Eigen::Index i = 0; i < x0.size(); ++i) std::printf(" %.6e", a.x_ref(i, k) / x0.norm());
      std::printf("\n");
    }
  }
  if (!std::getenv("PTSIM_FIDELITY_PROFILE")) return;
  const double h = s.noise.signal.period;
  for (long j = 0; j * h < spec.horizon; ++j) {
    double worst = 0, size = 0, first = -1, worst_t = 0;
    for (Eigen::Index k = 0; k < a.t.size(); ++k) {
      if (a.t[k] < j * h || a.t[k] >= (j + 1) * h) continue;
      if (first < 0) first = a.difference[k];
      if (a.difference[k] > worst) worst = a.difference[k], worst_t = a.t[k];
      size = std::max(size, a.size[k]);
    }
    std::printf("held %ld [%.4g, %.4g): start %.3e worst %.3e at %.6g, sup ||x_ref|| %.3e\n", j,
                j * h, (j + 1) * h, first / x0.norm(), worst / x0.norm(), worst_t,
                size / x0.norm());
  }
}

}  // namespace
}  // namespace ptsim::simulation
