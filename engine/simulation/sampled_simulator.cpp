#include "simulation/sampled_simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "simulation/cvode_integrator.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::simulation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The initial control phi at t in [-tau, 0) (eq. initial_condition; samples are held).
void initial_control(const DelaySettings& d, double t, double h, Eigen::Ref<Vector> out) {
  switch (d.initial_control) {
    case InitialControlKind::zero: out.setZero(); return;
    case InitialControlKind::constant: out = d.phi_value; return;
    case InitialControlKind::samples: {
      // The last sample time <= t; t = -j h is compared with a tolerance of 1e-9 h because
      // -tau and -N h may differ in the last bits.
      std::size_t i = 0;
      while (i + 1 < d.phi_times.size() && d.phi_times[i + 1] <= t + 1e-9 * h) ++i;
      out = d.phi_values.col(static_cast<Eigen::Index>(i));
      return;
    }
  }
}

// Running outcome of the instants: the last time from which r stayed below a level.
struct BelowSince {
  double level = 0, since = kNaN;
  void observe(double t, double r) {
    if (r <= level) {
      if (std::isnan(since)) since = t;
    } else {
      since = kNaN;
    }
  }
};

}  // namespace

// x' = A x + B v + q2(t) in the scaled state z = x / s (s = ||x0||): z' = A z + (B v + q2)/s.
class SampledSimulator::HeldInputPlant final : public OdeSystem {
 public:
  HeldInputPlant(const Matrix& A, const Matrix& B, const plant::MappedSignal& q2)
      : A_(A), B_(B), q2_(q2), q_(A.rows()), Bv_(A.rows()) {}
  void set_input(const Vector& v, double scale) {
    Bv_.noalias() = B_ * v;
    scale_ = scale;
  }
  int dimension() const override { return static_cast<int>(A_.rows()); }
  int root_count() const override { return 0; }
  int rhs(double t, const double* y, double* dy) override {
    const Eigen::Index n = A_.rows();
    Eigen::Map<const Vector> z(y, n);
    Eigen::Map<Vector> dz(dy, n);
    q2_.value(t, q_);
    dz.noalias() = A_ * z;
    dz += (Bv_ + q_) / scale_;
    return 0;
  }
  int roots(double, const double*, double*) override { return 0; }

 private:
  const Matrix& A_;
  const Matrix& B_;
  const plant::MappedSignal& q2_;
  Vector q_, Bv_;
  double scale_ = 1;
};

SampledSimulator::SampledSimulator(const ClosedLoopSpec& spec) : spec_(spec) {
  validate(spec_);
  if (spec_.sampling.scheme == SamplingScheme::continuous)
    throw math::InputError("sampling.scheme: the sampled simulator needs scheme explicit or consistent");
  const auto& d = spec_.design;
  const Eigen::Index n = d.A.rows();
  h_ = spec_.sampling.period;
  N_ = std::lround(spec_.delay.tau / h_);
  zoh_ = math::zero_order_hold(d.A, d.B, h_);
  Ad_N_ = Matrix::Identity(n, n);
  for (long j = 1; j <= N_; ++j) {
    delay_terms_.push_back(Ad_N_ * zoh_.Bd);  // Ad^{j-1} Bd
    Ad_N_ = zoh_.Ad * Ad_N_;
  }
  const control::FeedbackGains gains{d.K0, d.KT, d.PT, d.Gd, d.T};
  feedback_ = control::make_sampled_feedback(spec_.sampling.scheme, h_, spec_.controller, gains,
                                             d.A, d.B, spec_.sampling.landing_samples);
  norm_ = std::make_unique<math::HomogeneousNorm>(math::Dilation(d.Gd), d.PT);
  const Matrix q2_map = spec_.disturbance.matched ? d.B : Matrix::Identity(n, n);
  q2_ = plant::MappedSignal(q2_map, plant::Signal(spec_.disturbance.signal, q2_map.cols()));
  q1_ = plant::MappedSignal(Matrix::Identity(n, n), plant::Signal(spec_.noise.signal, n));
  if (spec_.noise.initial_offset.size() != 0)
    math::require_shape(spec_.noise.initial_offset, n, 1, "noise.initial_offset");
  plant_ = std::make_unique<HeldInputPlant>(d.A, d.B, q2_);
  CvodeSettings settings;
  settings.bdf = spec_.integrator.method == IntegrationMethod::bdf;
  settings.rtol = spec_.integrator.rtol;
  settings.atol.assign(n, spec_.integrator.atol);
  cvode_ = std::make_unique<CvodeIntegrator>(*plant_, settings);
}

SampledSimulator::~SampledSimulator() = default;

RunResult SampledSimulator::run(const Vector& x0, std::uint64_t seed) {
  const auto& d = spec_.design;
  const Eigen::Index n = d.A.rows(), m = d.B.cols();
  math::require_shape(x0, n, 1, "x0");
  math::require_finite(x0, "x0");
  const double horizon = spec_.horizon;

  RunResult res;
  res.epsilons = spec_.output.epsilons;
  res.epsilon_settling_times.assign(res.epsilons.size(), kNaN);
  const double period = spec_.output.sample_period;
  const std::size_t sample_count =
      spec_.output.keep_samples ? static_cast<std::size_t>(std::floor(horizon / period + 1e-6)) + 1 : 0;
  auto sample_time = [&](std::size_t s) { return std::min(static_cast<double>(s) * period, horizon); };
  res.t.resize(sample_count);
  res.x.resize(n, sample_count);
  res.x_measured.resize(n, sample_count);
  res.u.resize(m, sample_count);
  res.r.resize(sample_count);
  if (N_ > 0) res.y.resize(n, sample_count);
  std::size_t next_sample = 0;

  q1_ = plant::MappedSignal(q1_.map(), plant::Signal(seeded(spec_.noise.signal, seed, SeedStream::noise), n));
  q2_ = plant::MappedSignal(
      q2_.map(), plant::Signal(seeded(spec_.disturbance.signal, seed, SeedStream::disturbance),
                               q2_.map().cols()));
  q1_.prepare(horizon);
  q2_.prepare(horizon);

  const double N0 = math::quadratic_norm(d.PT, x0);
  if (N0 == 0.0)
    throw math::InputError("x0: the sampled loop needs x0 != 0 (r = ||x/||x0|| ||_d is undefined)");
  // The feedback's workspace of this run (control/sampled_feedback.hpp).
  control::SampledFeedbackWorkspace feedback_ws = feedback_->make_workspace();
  // Separate warm starts for the instants and the dense samples, so that kept samples do not
  // change the outcomes in the last bits.
  double warm_instants = kNaN, warm_samples = kNaN;
  Vector x_unit(n);
  auto r_of_unit = [&](double& log_warm) {  // r of x_unit
    const auto nr = norm_->evaluate(x_unit, log_warm);
    if (std::isfinite(nr.log_value)) log_warm = nr.log_value;
    return nr.value;
  };
  auto r_of = [&](const Vector& x, double& log_warm) {
    x_unit.noalias() = x / N0;
    return r_of_unit(log_warm);
  };

  // Ring buffer of the last N inputs: column (i mod N) holds u_i for i in [k - N, k - 1].
  Matrix ring(m, std::max<long>(N_, 1));
  auto slot = [&](long i) { return static_cast<Eigen::Index>(((i % N_) + N_) % N_); };
  for (long j = 1; j <= N_; ++j)
    initial_control(spec_.delay, -static_cast<double>(j) * h_, h_, ring.col(slot(-j)));

  Vector x = x0, y(n), y_meas(n), q(n), u(m), v(m), x_s(n);
  auto predictor = [&](long k) {  // y_k from x_k and u_{k-1}, ..., u_{k-N}
    if (N_ == 0) {
      y = x;
      return;
    }
    y.noalias() = Ad_N_ * x;
    for (long j = 1; j <= N_; ++j) y.noalias() += delay_terms_[j - 1] * ring.col(slot(k - j));
  };

  // Arrival on ||x_k|| (not on r, whose components scale as ||x||^{1/lambda_i}: a state at the
  // rounding floor 1e-17 ||x0|| has r ~ 1e-9 for lambda = (2, 1)).
  BelowSince arrival{kArrivalRelativeNorm * x0.norm()};
  std::vector<BelowSince> eps;
  for (double e : res.epsilons) eps.push_back({e});
  const double window_start = horizon - spec_.output.final_window;
  // r of the state at an instant where the feedback has just evaluated ||y_hat_k/c||_d: the same
  // number when y_hat_k is x_k (no delay, no noise) and c = ||x0|| (pt, ct; fxt with ||x0|| >= 1),
  // so it is taken from the feedback (same norm, same x/c) instead of a second Newton solve.
  // NaN when it cannot be taken.
  auto r_at_instant = [&](const Vector& xt) {
    const double rho = feedback_ws.normalized_norm;
    return N_ == 0 && feedback_ws.law.normalization == N0 && y_meas == xt ? rho : kNaN;
  };
  // r only decides the epsilon-settling times, by comparisons with each level: once the norm's
  // bracket puts r below the lowest level (after the landing x_k is at the rounding floor), the
  // bound decides every comparison as the exact r would, without a Newton solve.
  const double lowest_level =
      res.epsilons.empty() ? kNaN : *std::min_element(res.epsilons.begin(), res.epsilons.end());
  auto observe_instant = [&](double t, const Vector& xt, bool after_control) {
    arrival.observe(t, xt.norm());
    if (!eps.empty()) {
      double r = after_control ? r_at_instant(xt) : kNaN;
      if (std::isnan(r)) {
        x_unit.noalias() = xt / N0;
        const double bound = std::exp(norm_->log_upper_bound(x_unit));
        r = bound <= lowest_level ? bound : r_of_unit(warm_instants);
      }
      for (auto& e : eps) e.observe(t, r);
    }
    if (t >= window_start) res.final_residual = std::max(res.final_residual, xt.norm());
  };
  auto emit = [&](std::size_t s, const Vector& xs) {
    res.t[s] = sample_time(s);
    res.x.col(s) = xs;
    res.x_measured.col(s) = y_meas;
    res.u.col(s) = u;
    res.r[s] = r_of(xs, warm_samples);
    if (N_ > 0) res.y.col(s) = y;
  };

  const long rhs0 = cvode_->rhs_evaluations(), steps0 = cvode_->steps();
  const bool exact = q2_.is_zero();
  bool failed = false;
  for (long k = 0;; ++k) {
    const double t_k = static_cast<double>(k) * h_;
    if (t_k > horizon) break;
    predictor(k);
    q1_.value(t_k, q);
    y_meas = y + q;
    if (k == 0) {
      Vector y0_meas = y_meas;
      if (spec_.noise.initial_offset.size() == n) y0_meas = y + spec_.noise.initial_offset;
      feedback_->reset(y0_meas, feedback_ws);
    }
    feedback_->control(k, t_k, y_meas, u, feedback_ws);
    res.max_abs_u = std::max(res.max_abs_u, u.cwiseAbs().maxCoeff());
    if (N_ > 0) {
      v = ring.col(slot(k));  // u_{k-N}, read before u_k overwrites its slot
      ring.col(slot(k)) = u;
    } else {
      v = u;
    }
    observe_instant(t_k, x, true);
    ++res.steps;
    const double t_next = std::min(static_cast<double>(k + 1) * h_, horizon);
    const bool last = t_next >= horizon;
    if (t_next <= t_k) {  // t_k is the horizon
      while (next_sample < sample_count) emit(next_sample++, x);
      break;
    }
    auto due = [&](double ts) { return last ? ts <= t_next : ts < t_next; };
    if (exact) {
      while (next_sample < sample_count && due(sample_time(next_sample))) {
        const double delta = sample_time(next_sample) - t_k;
        const auto part = math::zero_order_hold(d.A, d.B, delta);
        x_s.noalias() = part.Ad * x;
        x_s.noalias() += part.Bd * v;
        emit(next_sample++, x_s);
      }
      if (t_next == static_cast<double>(k + 1) * h_) {
        x_s.noalias() = zoh_.Ad.lazyProduct(x);  // n small: coefficient-wise, no GEMV kernel
        x_s.noalias() += zoh_.Bd.lazyProduct(v);
      } else {  // the partial last hold up to the horizon
        const auto part = math::zero_order_hold(d.A, d.B, t_next - t_k);
        x_s.noalias() = part.Ad * x;
        x_s.noalias() += part.Bd * v;
      }
      x = x_s;
    } else {
      // CVODE from t_k to t_next, restarted at every jump of q2.
      plant_->set_input(v, N0);
      double t = t_k;
      Vector z = x / N0, zd(n);
      cvode_->reset(t, z);
      ++res.reinitializations;
      while (t < t_next) {
        const double stop = std::min(t_next, q2_.next_breakpoint(t));
        const auto outcome = cvode_->step(stop);
        if (outcome == CvodeIntegrator::Outcome::failure) {
          std::ostringstream msg;
          msg << "CVODE failed at t = " << cvode_->s() << ": " << cvode_->failure_message();
          res.status = RunStatus::solver_failure;
          res.message = msg.str();
          failed = true;
          break;
        }
        const double s_now = cvode_->s();
        while (next_sample < sample_count && sample_time(next_sample) <= s_now &&
               due(sample_time(next_sample))) {
          cvode_->dense(sample_time(next_sample), zd, 0);
          emit(next_sample++, N0 * zd);
        }
        t = s_now;
        if (cvode_->steps() - steps0 > spec_.integrator.max_steps) {
          std::ostringstream msg;
          msg << "max_steps (" << spec_.integrator.max_steps << ") reached at t = " << t;
          res.status = RunStatus::solver_failure;
          res.message = msg.str();
          failed = true;
          break;
        }
        if (t >= stop && t < t_next) {  // a jump of q2: restart the multistep history
          cvode_->reset(t, cvode_->y());
          ++res.reinitializations;
        }
      }
      if (failed) break;
      x = N0 * cvode_->y();
    }
    if (last) {
      if (t_next > t_k) observe_instant(t_next, x, false);
      while (next_sample < sample_count) emit(next_sample++, x);
      break;
    }
  }

  if (next_sample < sample_count) {  // a failure: keep what was computed
    const auto kk = static_cast<Eigen::Index>(next_sample);
    res.t.conservativeResize(kk);
    res.x.conservativeResize(n, kk);
    res.x_measured.conservativeResize(n, kk);
    res.u.conservativeResize(m, kk);
    res.r.conservativeResize(kk);
    if (N_ > 0) res.y.conservativeResize(n, kk);
  }
  res.rhs_evaluations = cvode_->rhs_evaluations() - rhs0;
  if (failed) return res;
  for (std::size_t j = 0; j < eps.size(); ++j)
    if (!std::isnan(eps[j].since)) res.epsilon_settling_times[j] = eps[j].since;
  if (!std::isnan(arrival.since)) {
    res.status = RunStatus::settled;
    res.settling_time = arrival.since;
    res.settling_time_error_bound = h_;
    res.arrival_times.push_back(arrival.since);
  } else {
    res.status = RunStatus::not_settled;
  }
  return res;
}

}  // namespace ptsim::simulation
