// The independent reference of noisy runs (noise_reference.hpp).
#include "noise_reference.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <memory>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "simulation/cvode_integrator.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::simulation::testing {
namespace {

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
// coordinates), so this is a second method. A_f's entries range over many decades (the frozen
// gain grows like (T - t_f)^-n: 1e12 on the oscillator, 1e18-1e20 on three states), and its
// eigenvectors in x are as ill-conditioned (cond V ~ 1e6 for n = 2, ~1e13 for n = 3, where the
// rounding of long double, ~1e-19 cond V, reached 1e-6 of sup ||x||). Hence the decomposition
// of the balanced D^-1 A_f D (D diagonal, powers of 2: exact; Parlett & Reinsch's iteration),
// whose eigenvectors are well conditioned, in long double (64-bit mantissa).
class FrozenLoopSolution {
 public:
  using LMatrix = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  using LVector = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
  using CMatrix = Eigen::Matrix<std::complex<long double>, Eigen::Dynamic, Eigen::Dynamic>;
  using CVector = Eigen::Matrix<std::complex<long double>, Eigen::Dynamic, 1>;
  FrozenLoopSolution(const Matrix& A_f, const Matrix& BK_f)
      : A_(A_f.cast<long double>()), BK_(BK_f.cast<long double>()), d_(LVector::Ones(A_f.rows())) {
    balance();
    Eigen::EigenSolver<LMatrix> es(A_);
    V_ = es.eigenvectors();
    lambda_ = es.eigenvalues();
    V_lu_ = V_.partialPivLu();
    A_lu_ = A_.partialPivLu();
  }
  // x(t0 + tau) from x(t0) under the held q, in z = D^-1 x.
  Vector at(const Vector& x, const Vector& q, double tau) const {
    const LVector rest = -A_lu_.solve(d_.cwiseInverse().cwiseProduct(BK_ * q.cast<long double>()));
    const LVector z = d_.cwiseInverse().cwiseProduct(x.cast<long double>());
    CVector c = V_lu_.solve((z - rest).cast<std::complex<long double>>());
    for (Eigen::Index i = 0; i < c.size(); ++i) c[i] *= std::exp(lambda_[i] * static_cast<long double>(tau));
    return d_.cwiseProduct(rest + (V_ * c).real()).cast<double>();
  }

 private:
  // A_ := D^-1 A_ D with d_ = diag D, until no row/column pair gains 5% by a factor of 2.
  void balance() {
    const Eigen::Index n = A_.rows();
    for (bool changed = true; changed;) {
      changed = false;
      for (Eigen::Index i = 0; i < n; ++i) {
        long double c = A_.col(i).cwiseAbs().sum() - std::abs(A_(i, i));
        long double r = A_.row(i).cwiseAbs().sum() - std::abs(A_(i, i));
        if (c == 0 || r == 0) continue;
        const long double before = c + r;
        long double f = 1;
        for (; c < r / 2; f *= 2) c *= 2, r /= 2;
        for (; c >= 2 * r; f /= 2) c /= 2, r *= 2;
        if (c + r < 0.95L * before) {
          changed = true;
          d_[i] *= f;
          A_.col(i) *= f;
          A_.row(i) /= f;
        }
      }
    }
  }

  LMatrix A_, BK_;
  LVector d_;
  CMatrix V_;
  CVector lambda_;
  Eigen::PartialPivLU<CMatrix> V_lu_;
  Eigen::PartialPivLU<LMatrix> A_lu_;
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

}  // namespace

Reference reference_run(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                        const Eigen::VectorXd& times, double rtol, double atol, double extra_stop,
                        long max_steps, bool in_s) {
  plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), x0.size());
  q1.prepare(spec.horizon);
  // in_s: in the coordinates xi where G_d is diagonal, before the freeze the exact solution per
  // hold in s (TimeVaryingHoldSolution), after it the frozen loop's closed form in xi; the states
  // taken back to x = Phi xi.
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
  // in_s: the exact solution per hold in long double where rtol < 1e-13 (the reference), else in
  // double (its rounding spread).
  const bool extended = rtol < 1e-13;
  std::unique_ptr<TimeVaryingHoldSolution<long double>> tv_l;
  std::unique_ptr<TimeVaryingHoldSolution<double>> tv_d;
  if (in_s && extended)
    tv_l = std::make_unique<TimeVaryingHoldSolution<long double>>(coordinates, spec.design.T);
  if (in_s && !extended)
    tv_d = std::make_unique<TimeVaryingHoldSolution<double>>(coordinates, spec.design.T);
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
        ref.failure = cvode.failure_message();
        return ref;
      }
      if (cvode.steps() > max_steps) {
        ref.ok = false;
        ref.failure = "reference step cap " + std::to_string(max_steps) + " reached at t = " +
                      std::to_string(cvode.s());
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

Agreement compare_with_reference(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                                 const ReferenceSettings& reference) {
  Agreement a;
  Simulator sim(spec);
  const RunResult res = sim.run(x0, seed);
  a.status = res.status;
  a.message = res.message;
  a.run_steps = res.steps;
  a.run_rhs = res.rhs_evaluations;
  const double freeze = spec.controller.kind == control::ControllerKind::tv
                            ? spec.design.T * (1.0 - spec.controller.tv_freeze_fraction)
                            : std::numeric_limits<double>::quiet_NaN();
  // Two reference tolerances (noise_reference.hpp).
  const double rtol = reference.rtol > 0 ? reference.rtol : 1e-2 * spec.integrator.rtol;
  const double atol = reference.atol > 0 ? reference.atol : 1e-4 * spec.integrator.atol;
  const long reference_max_steps = reference.max_steps;
  const Reference fine = reference_run(spec, x0, seed, res.t, rtol, atol, freeze, reference_max_steps,
                                       reference.in_s);
  if (!fine.ok) {
    a.reference_ok = false;
    a.reference_failure = fine.failure;
    return a;
  }
  const Reference coarse =
      reference_run(spec, x0, seed, res.t, 10 * rtol, 10 * atol, freeze, reference_max_steps,
                                       reference.in_s);
  a.reference_ok = coarse.ok;
  a.reference_failure = coarse.failure;
  if (!a.reference_ok) return a;
  a.reference_steps = fine.steps;
  a.t = res.t;
  a.difference.resize(res.t.size());
  for (Eigen::Index k = 0; k < res.t.size(); ++k) {
    const double d = (res.x.col(k) - fine.x.col(k)).norm();
    a.difference[k] = d;
    if (d > a.worst) {
      a.worst = d;
      a.worst_time = res.t[k];
    }
    a.reference_spread = std::max(a.reference_spread, (fine.x.col(k) - coarse.x.col(k)).norm());
    a.sup_x = std::max(a.sup_x, fine.x.col(k).norm());
  }
  return a;
}

std::string describe(const Agreement& a) {
  std::ostringstream out;
  out << "worst |x - x_ref| = " << a.worst << " (t = " << a.worst_time << "), reference spread " << a.reference_spread
      << ", sup |x| " << a.sup_x << ", steps " << a.run_steps << " (reference " << a.reference_steps
      << "), " << a.message;
  return out.str();
}

}  // namespace ptsim::simulation::testing
