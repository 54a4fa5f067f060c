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

}  // namespace

Reference reference_run(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed,
                        const Eigen::VectorXd& times, double rtol, double atol, double extra_stop,
                        long max_steps) {
  plant::Signal q1(seeded(spec.noise.signal, seed, SeedStream::noise), x0.size());
  q1.prepare(spec.horizon);
  ReferenceLoop loop(spec.design, spec.controller, x0);
  CvodeSettings settings;
  settings.bdf = true;
  settings.rtol = rtol;
  settings.atol.assign(x0.size(), atol);
  CvodeIntegrator cvode(loop, settings);
  Reference ref;
  ref.x.resize(x0.size(), times.size());
  Vector x = x0, q(x0.size());
  double t = 0.0;
  Eigen::Index k = 0;
  while (k < times.size() && times[k] <= 0.0) ref.x.col(k++) = x;
  // After the tv law's freeze the loop is linear with constant coefficients on each hold,
  // x' = A_f x + B K_f q_k, A_f = A + B K_f, solved in closed form (FrozenLoopSolution). Its rate
  // ~1e6/T (1e12 on the lambda = 2 component) makes any integrator resolve a fresh transient at
  // every jump; the closed form needs none.
  std::unique_ptr<FrozenLoopSolution> frozen;
  if (std::isfinite(extra_stop)) {
    const Matrix BK_f = spec.design.B * loop.linear_gain(extra_stop);
    frozen = std::make_unique<FrozenLoopSolution>(spec.design.A + BK_f, BK_f);
  }
  while (t < spec.horizon && k < times.size()) {
    q1.value(t, q);  // the value held on [t, next jump)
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
  const Reference fine = reference_run(spec, x0, seed, res.t, rtol, atol, freeze, reference_max_steps);
  if (!fine.ok) {
    a.reference_ok = false;
    a.reference_failure = fine.failure;
    return a;
  }
  const Reference coarse =
      reference_run(spec, x0, seed, res.t, 10 * rtol, 10 * atol, freeze, reference_max_steps);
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
