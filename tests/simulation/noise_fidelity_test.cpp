// Fidelity of noisy runs of the delay-free simulator against an independent reference.
//
// The reference rebuilds the run's held noise sequence from its seed (seeds.hpp: the noise of run
// `seed` is the random signal seeded with stream_seed(seed, SeedStream::noise)) and integrates the
// same closed loop,
//     x' = A x + B u(t, x + q1_k),    t in [k h, (k+1) h),   q1_k the k-th held value,
// in a different formulation: the plant's own coordinates and matrices (not the structured xi of
// HomogeneousCoordinates), physical time from t = 0 (no polar coordinates, no regularised time,
// no hand-over, no centring on x_hat = 0, no rescaling), BDF throughout, a fresh CVODE start at
// every jump of q1 (and at the tv law's freeze time), and a tolerance 100 times tighter than the
// run's. The law itself is the engine's (built from the design's gains in plant coordinates):
// what is checked is the integration of the noisy loop (phases, hand-over, restarts that keep
// their step, the measurement-centred physical phase, the switch to BDF), not the formula of u.
// The reference's own error is bounded by running it at two tolerances (below).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "design/paper_example.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/seeds.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {
namespace {

using math::Matrix;
using math::Vector;

// x' = A x + B u(t, x + q) with q the held value of the current hold (set by the caller).
class ReferenceLoop final : public OdeSystem {
 public:
  ReferenceLoop(const design::PrescribedTimeDesign& d, const control::ControllerOptions& options,
                const Vector& x0_measured)
      : A_(d.A), B_(d.B),
        law_(control::make_controller(options, control::FeedbackGains{d.K0, d.KT, d.PT, d.Gd, d.T})),
        ws_(law_->make_workspace()), q_(Vector::Zero(d.A.rows())), u_(d.B.cols()) {
    law_->reset(x0_measured, ws_);
  }
  void hold(const Vector& q) { q_ = q; }
  // The gain of a law linear in x_hat at t: column j is u(t, e_j).
  Matrix linear_gain(double t) {
    const Eigen::Index n = A_.rows();
    Matrix K(B_.cols(), n);
    for (Eigen::Index j = 0; j < n; ++j) {
      law_->control(t, Vector::Unit(n, j), u_, ws_);
      K.col(j) = u_;
    }
    return K;
  }
  int dimension() const override { return static_cast<int>(A_.rows()); }
  int root_count() const override { return 0; }
  int rhs(double t, const double* x, double* dx) override {
    const Eigen::Map<const Vector> xv(x, dimension());
    law_->control(t, xv + q_, u_, ws_);
    Eigen::Map<Vector>(dx, dimension()) = A_ * xv + B_ * u_;
    return 0;
  }
  int roots(double, const double*, double*) override { return 0; }

 private:
  Matrix A_, B_;
  std::unique_ptr<const control::Controller> law_;
  control::ControllerWorkspace ws_;
  Vector q_, u_;
};

// The frozen loop x' = A_f x + B K_f q on a hold, solved by the eigendecomposition of A_f in long
// double: x(t) = x* + V e^{Lambda (t - t_k)} V^{-1} (x(t_k) - x*), x* = -A_f^{-1} B K_f q. No
// matrix exponential: the engine's linear phase takes one of A_f (balanced, in its own
// coordinates), so this is a second method. Long double (64-bit mantissa) because V is
// ill-conditioned for the frozen gain (A_f's entries range over 12 decades): the ~1e-19 rounding
// times cond V (~1e6) stays far below the 1e-6 sup ||x|| checked.
class FrozenLoopSolution {
 public:
  using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  using CMatrix = Eigen::Matrix<std::complex<long double>, Eigen::Dynamic, Eigen::Dynamic>;
  using CVector = Eigen::Matrix<std::complex<long double>, Eigen::Dynamic, 1>;
  FrozenLoopSolution(const Matrix& A_f, const Matrix& BK_f)
      : A_(A_f.cast<long double>()), BK_(BK_f.cast<long double>()) {
    Eigen::EigenSolver<LMatrix> es(A_);
    V_ = es.eigenvectors();
    lambda_ = es.eigenvalues();
    V_lu_ = V_.partialPivLu();
  }
  // x(t0 + tau) from x(t0) under the held q.
  Vector at(const Vector& x, const Vector& q, double tau) const {
    using LVector = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
    const LVector rest = -A_.partialPivLu().solve(BK_ * q.cast<long double>());
    CVector c = V_lu_.solve((x.cast<long double>() - rest).cast<std::complex<long double>>());
    for (Eigen::Index i = 0; i < c.size(); ++i) c[i] *= std::exp(lambda_[i] * static_cast<long double>(tau));
    return (rest + (V_ * c).real()).cast<double>();
  }

 private:
  LMatrix A_, BK_;
  CMatrix V_;
  CVector lambda_;
  Eigen::PartialPivLU<CMatrix> V_lu_;
};

// The tv loop before its freeze in the time s = -ln(1 - t/T), in the coordinates xi where G_d is
// diagonal (homogeneous_coordinates.hpp), solved per hold by the eigendecomposition of
//     dz/ds = M z + T e^{(lambda - 1) s} .* c,   z = d(s) x_hat,   M = G_d + T (A0 + B K_T),
// c = -A q the held forcing (x_hat = x + q): z(s) = p(s) + V e^{Lambda (s - s0)} V^{-1}
// (z(s0) - p(s0)), p(s) = sum_i T c_i e^{(lambda_i - 1) s} ((lambda_i - 1) I - M)^{-1} e_i, in
// Scalar arithmetic (long double: the reference; double: its rounding spread). No matrix
// exponential and no augmented matrix: the engine's tv phase takes a Pade exponential of
// [[M, I], [0, diag(lambda - 1)]] (linear_segment_propagator.hpp), so this is a second method.
// Why not the physical-time BDF above: near the freeze t carries T - t to ~1e-16 T only, ~1e-10
// relative at T - t = 1e-6 T, so the gain (T - t)^-lambda of t has a relative rounding
// ~lambda 1e-10 far above its rtol: on the triple integrator (noise 1e-3 held 1e-2) it took
// 9,166,247 steps for a spread of 8e-5 sup ||x|| in t, and 1,487,775 for 3e-6 in s and xi.
template <class Scalar>
class TimeVaryingHoldSolution {
 public:
  using SMatrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using SVector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using CMatrix = Eigen::Matrix<std::complex<Scalar>, Eigen::Dynamic, Eigen::Dynamic>;
  using CVector = Eigen::Matrix<std::complex<Scalar>, Eigen::Dynamic, 1>;
  TimeVaryingHoldSolution(const HomogeneousCoordinates& c, double T)
      : A_(c.A.cast<Scalar>()), lambda_(c.lambda.cast<Scalar>()), T_(T) {
    const SMatrix M = SMatrix(lambda_.asDiagonal()) +
                      Scalar(T) * (c.A + c.B * (c.gains.K0 + c.gains.KT)).cast<Scalar>();
    Eigen::EigenSolver<SMatrix> es(M);
    V_ = es.eigenvectors();
    mu_ = es.eigenvalues();
    V_lu_ = V_.partialPivLu();
    const Eigen::Index n = M.rows();
    W_.resize(n, n);
    for (Eigen::Index i = 0; i < n; ++i)
      W_.col(i) = ((lambda_[i] - Scalar(1)) * SMatrix::Identity(n, n) - M)
                      .partialPivLu()
                      .solve(SVector::Unit(n, i));
  }
  // x(t) from x(t0) under the held q (t0 <= t < T).
  Vector at(const Vector& x0, const Vector& q, double t0, double t) const {
    const Scalar s0 = -std::log1p(-Scalar(t0) / Scalar(T_)), s = -std::log1p(-Scalar(t) / Scalar(T_));
    const SVector qs = q.cast<Scalar>(), cf = -(A_ * qs);
    const SVector z0 = (s0 * lambda_.array()).exp() * (x0.cast<Scalar>() + qs).array();
    CVector k = V_lu_.solve((z0 - particular(cf, s0)).template cast<std::complex<Scalar>>());
    for (Eigen::Index i = 0; i < k.size(); ++i) k[i] *= std::exp(mu_[i] * (s - s0));
    const SVector z = particular(cf, s) + (V_ * k).real();
    const SVector x = (-s * lambda_.array()).exp() * z.array();
    return (x - qs).template cast<double>();
  }

 private:
  SVector particular(const SVector& cf, Scalar s) const {
    const SVector a = Scalar(T_) * ((s * (lambda_.array() - Scalar(1))).exp() * cf.array());
    return W_ * a;
  }
  SMatrix A_, W_;
  SVector lambda_;
  double T_;
  CMatrix V_;
  CVector mu_;
  Eigen::PartialPivLU<CMatrix> V_lu_;
};

struct Reference {
  Matrix x;         // n x samples, at `times`
  long steps = 0;
  bool ok = true;
};

// The reference at `times` (sorted, in [0, horizon]), stopping at every jump of the run's noise,
// at every sample time and at `extra_stop` (the tv freeze; NaN: none).
Reference reference_run(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                        const Eigen::VectorXd& times, double rtol, double atol, double extra_stop,
                        bool in_s = false) {
  plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), x0.size());
  q1.prepare(spec.horizon);
  // in_s: before the freeze in s and xi (TimeVaryingLoopInS), the stops mapped to s; after it
  // the frozen loop's closed form in xi, the states taken back to x = Phi xi.
  design::PrescribedTimeDesign d = spec.design;
  Matrix Phi = Matrix::Identity(x0.size(), x0.size()), Phi_inv = Phi;
  const auto coordinates = HomogeneousCoordinates::from_design(spec.design);
  if (in_s) {
    Phi = coordinates.Phi;
    Phi_inv = coordinates.Phi_inv;
    d.A = coordinates.A;
    d.B = coordinates.B;
    d.K0 = coordinates.gains.K0;
    d.KT = coordinates.gains.KT;
    d.PT = coordinates.gains.PT;
    d.Gd = coordinates.gains.Gd;
  }
  ReferenceLoop loop(d, spec.controller, Phi_inv * x0);
  CvodeSettings settings;
  settings.bdf = true;
  settings.rtol = rtol;
  settings.atol.assign(x0.size(), atol);
  CvodeIntegrator cvode(loop, settings);
  // in_s: before the freeze the exact solution per hold (TimeVaryingHoldSolution; rtol < 1e-13:
  // in long double, else in double, the rounding spread).
  const bool extended = rtol < 1e-13;
  std::unique_ptr<TimeVaryingHoldSolution<long double>> tv_l;
  std::unique_ptr<TimeVaryingHoldSolution<double>> tv_d;
  if (in_s && extended) tv_l = std::make_unique<TimeVaryingHoldSolution<long double>>(coordinates, spec.design.T);
  if (in_s && !extended) tv_d = std::make_unique<TimeVaryingHoldSolution<double>>(coordinates, spec.design.T);
  auto tv_at = [&](const Vector& xs, const Vector& qs, double t0, double t1) {
    return extended ? tv_l->at(xs, qs, t0, t1) : tv_d->at(xs, qs, t0, t1);
  };
  Reference ref;
  ref.x.resize(x0.size(), times.size());
  Vector x = Phi_inv * x0, q(x0.size());
  double t = 0.0;
  Eigen::Index k = 0;
  while (k < times.size() && times[k] <= 0.0) ref.x.col(k++) = x;
  // After the tv law's freeze the loop is linear with constant coefficients on each hold,
  // x' = A_f x + B K_f q_k, A_f = A + B K_f, solved in closed form (FrozenLoopSolution). Its rate
  // ~1e6/T (1e12 on the lambda = 2 component) makes any integrator resolve a fresh transient at
  // every jump; the closed form needs none.
  std::unique_ptr<FrozenLoopSolution> frozen;
  if (std::isfinite(extra_stop)) {
    const Matrix BK_f = d.B * loop.linear_gain(extra_stop);
    frozen = std::make_unique<FrozenLoopSolution>(d.A + BK_f, BK_f);
  }
  while (t < spec.horizon && k < times.size()) {
    q1.value(t, q);  // the value held on [t, next jump)
    q = Phi_inv * q;
    loop.hold(q);
    if (std::isfinite(extra_stop) && t >= extra_stop) {
      const double stop = std::min(q1.next_breakpoint(t), spec.horizon);
      while (k < times.size() && times[k] <= stop) {
        ref.x.col(k) = frozen->at(x, q, times[k] - t);
        ++k;
      }
      x = frozen->at(x, q, stop - t);
      t = stop;
      continue;
    }
    double stop = std::min(q1.next_breakpoint(t), spec.horizon);
    if (extra_stop > t && extra_stop < stop) stop = extra_stop;
    if (in_s) {
      while (k < times.size() && times[k] <= stop) {
        ref.x.col(k) = tv_at(x, q, t, times[k]);
        ++k;
      }
      x = tv_at(x, q, t, stop);
      t = stop;
      continue;
    }
    cvode.reset(t, x);
    while (true) {
      const double limit = std::min(stop, times[k]);
      if (cvode.step(limit) == CvodeIntegrator::Outcome::failure) {
        ref.ok = false;
        return ref;
      }
      if (cvode.s() >= times[k]) {
        ref.x.col(k++) = cvode.y();
        if (k == times.size()) break;
      }
      if (cvode.s() >= stop) break;
    }
    x = cvode.y();
    t = stop;
  }
  ref.steps = cvode.steps();
  ref.x = Phi * ref.x;
  return ref;
}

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

struct Agreement {
  double worst = 0, sup_x = 0, reference_spread = 0, worst_time = 0;
  long run_steps = 0, reference_steps = 0;
  RunStatus status = RunStatus::solver_failure;
  std::string message;
  bool reference_ok = true;
};

Agreement compare_with_reference(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                                 bool in_s = false) {
  Agreement a;
  Simulator sim(spec);
  const RunResult res = sim.run(x0, seed);
  a.status = res.status;
  a.message = res.message;
  a.run_steps = res.steps;
  const double freeze = spec.controller.kind == control::ControllerKind::tv
                            ? spec.design.T * (1.0 - spec.controller.tv_freeze_fraction)
                            : std::numeric_limits<double>::quiet_NaN();
  // Two reference tolerances: the tighter is the reference, their difference bounds its error
  // (BDF's error is roughly proportional to rtol, so the tighter one is ~10x closer to the truth).
  const double rtol = 1e-2 * spec.integrator.rtol, atol = 1e-4 * spec.integrator.atol;
  const Reference fine = reference_run(spec, x0, seed, res.t, rtol, atol, freeze, in_s);
  const Reference coarse =
      reference_run(spec, x0, seed, res.t, 10 * rtol, 10 * atol, freeze, in_s);
  a.reference_ok = fine.ok && coarse.ok;
  if (!a.reference_ok) return a;
  a.reference_steps = fine.steps;
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    if ((res.x.col(k) - fine.x.col(k)).norm() > a.worst) a.worst_time = res.t[k];
    a.worst = std::max(a.worst, (res.x.col(k) - fine.x.col(k)).norm());
    a.reference_spread = std::max(a.reference_spread, (fine.x.col(k) - coarse.x.col(k)).norm());
    a.sup_x = std::max(a.sup_x, fine.x.col(k).norm());
  }
  return a;
}

std::string describe(const Agreement& a) {
  std::ostringstream out;
  out << "worst |x - x_ref| = " << a.worst << " at t = " << a.worst_time << ", reference spread " << a.reference_spread
      << ", sup |x| " << a.sup_x << ", steps " << a.run_steps << " (reference " << a.reference_steps
      << "), " << a.message;
  return out.str();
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
// (README, "Noisy runs against the step budget"), and 2 steps per held value (+ 2,000 for the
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

}  // namespace
}  // namespace ptsim::simulation

namespace ptsim::simulation {
namespace {

// The plants of tools/plant_audit.py where tv under noise stopped at the step limit before its
// freeze (T = 1; x0 as there).
design::PrescribedTimeDesign chain_design(int n) {
  Matrix A = Matrix::Zero(n, n), B = Matrix::Zero(n, 1);
  for (int i = 0; i + 1 < n; ++i) A(i, i + 1) = 1;
  B(n - 1, 0) = 1;
  return design::design_prescribed_time(A, B, 1.0);
}

design::PrescribedTimeDesign cart_pole_design() {
  Matrix A = Matrix::Zero(4, 4), B = Matrix::Zero(4, 1);
  A(0, 1) = 1;
  A(1, 2) = -0.981;
  A(2, 3) = 1;
  A(3, 2) = 21.582;
  B(1, 0) = 1;
  B(3, 0) = -2;
  return design::design_prescribed_time(A, B, 1.0);
}

ClosedLoopSpec noisy_tv(const design::PrescribedTimeDesign& d, double amplitude, double period) {
  ClosedLoopSpec spec;
  spec.design = d;
  spec.controller.kind = control::ControllerKind::tv;
  spec.horizon = 2.0;
  spec.noise.signal.kind = plant::SignalKind::random;
  spec.noise.signal.amplitude = Vector::Constant(d.A.rows(), amplitude);
  spec.noise.signal.period = period;
  spec.output.sample_period = 0.5 * period;
  spec.output.final_window = 0.5;
  return spec;
}

// The time-varying baseline at its default freeze under held noise on the triple integrator, the
// cart-pole and the ten-integrator chain (issue 12 items 2, 3 and 6), against the physical-time
// BDF reference above (plant coordinates, fresh at every jump, the freeze and every sample, 100x
// tighter tolerances) before the freeze and the long-double eigendecomposition after it. The
// engine solves the loop before the freeze exactly per held value in s = -ln(1 - t/T) and
// z = d(s) x_hat (simulator.cpp, "The time-varying baseline before its freeze"): a different
// formulation, coordinates and method. Tolerance 1e-6 sup ||x|| (issue 12 item 3: the gain
// amplifies every difference). Budget 2,000 + 20 per held value. Measured (worst difference /
// sup ||x|| over the samples, steps): triple 1e-3:1e-2 3.0e-8, 201; triple 1e-1:1e-1 2.5e-8, 21;
// cart-pole 1e-3:1e-1 9.4e-8, 21 (stepped in t: the step limit 200,000 at t = 0.999957, audit);
// the reference's spread (double against long double) 0 / 0 / 6e-16 sup ||x||. The reference is
// not independent of the transformation to (s, z) itself, which the oscillator's test above
// checks against the physical-time BDF reference.
TEST(NoiseFidelity, TimeVaryingBaselineOnOtherPlantsStaysWithinTheBudgetAndAgreesWithTheReference) {
  struct Case {
    std::string name;
    design::PrescribedTimeDesign design;
    Vector x0;
    double amplitude, period;  // relative to ||x0|| and T
    bool fidelity = true;  // false: budget and horizon only (below)
  };
  Vector x_triple(3), x_cart(4), x_chain = Vector::Zero(10);
  x_triple << 1.0, -0.5, 0.3;
  x_cart << 0.1, 0.0, 0.2, 0.0;
  x_chain[0] = 1.0;
  const auto triple = chain_design(3);
  // The chain reaches the horizon within budget, but neither the engine nor the reference is
  // accurate there: lambda runs from 1 to 10, so z = d(s) x_hat mixes components ~e^{9 s} (1e54
  // at the freeze) apart and both lose that many digits relative to the small ones (measured: the
  // reference's long-double and double solutions differ by 2.9e35 at the freeze, where sup ||x||
  // over the samples is 6.8e21; the engine by 1.6e37). README, Known limits.
  std::vector<Case> cases = {{"triple 1e-3:1e-2", triple, x_triple, 1e-3, 1e-2},
                             {"triple 1e-1:1e-1", triple, x_triple, 1e-1, 1e-1},
                             {"cart-pole 1e-3:1e-1", cart_pole_design(), x_cart, 1e-3, 1e-1},
                             {"chain 1e-6:1e-2", chain_design(10), x_chain, 1e-6, 1e-2, false}};
  for (const Case& c : cases) {
    auto spec = noisy_tv(c.design, c.amplitude * c.x0.norm(), c.period);
    ASSERT_EQ(spec.controller.tv_freeze_fraction, 1e-6);
    const double held_values = spec.horizon / c.period;
    spec.integrator.max_steps = static_cast<long>(2000 + 20 * held_values);
    const Agreement a = compare_with_reference(spec, c.x0, 7, true);
    SCOPED_TRACE(c.name + ": " + describe(a));
    ASSERT_TRUE(a.reference_ok);
    ASSERT_EQ(a.status, RunStatus::not_settled);  // the horizon reached (item 6)
    EXPECT_LE(a.run_steps, 2000 + 20 * held_values);
    if (!c.fidelity) continue;
    EXPECT_LT(a.reference_spread, 1e-7 * a.sup_x);
    EXPECT_LT(a.worst, 1e-6 * a.sup_x);
  }
}

}  // namespace
}  // namespace ptsim::simulation
