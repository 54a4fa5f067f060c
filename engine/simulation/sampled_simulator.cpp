#include "simulation/sampled_simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "math/constants.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/output_grid.hpp"
#include "simulation/run_recorder.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::simulation {
namespace {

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

// xi' = A xi + B v + q2(t) (all in xi) in the scaled state z = xi / s (s = ||xi0||_{P_T}):
// z' = A z + (B v + q2)/s.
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

SampledSimulator::SampledSimulator(const ClosedLoopSpec& spec) : spec_(with_step_limit(spec)) {
  validate(spec_);
  if (spec_.sampling.scheme == SamplingScheme::continuous)
    throw math::InputError("sampling.scheme: the sampled simulator needs scheme explicit or consistent");
  const auto& d = spec_.design;
  const Eigen::Index n = d.A.rows();
  h_ = spec_.sampling.period;
  N_ = std::lround(spec_.delay.tau / h_);
  // The design's coordinates xi (as the continuous simulator's): what it certifies.
  coordinates_ = std::make_unique<HomogeneousCoordinates>(HomogeneousCoordinates::from_design(d));
  const HomogeneousCoordinates& c = *coordinates_;
  zoh_ = math::zero_order_hold(c.A, c.B, h_);
  Ad_N_ = Matrix::Identity(n, n);
  for (long j = 1; j <= N_; ++j) {
    delay_terms_.push_back(Ad_N_ * zoh_.Bd);  // Ad^{j-1} Bd
    Ad_N_ = zoh_.Ad * Ad_N_;
  }
  feedback_ = control::make_sampled_feedback(spec_.sampling.scheme, h_,
                                             c.law_options(spec_.controller), c.gains, c.A, c.B,
                                             spec_.sampling.landing_samples);
  norm_ = std::make_unique<math::HomogeneousNorm>(math::Dilation(c.gains.Gd), c.gains.PT);
  // q2 and q1 in xi: a matched disturbance through the exactly structured B_xi (it stays
  // matched), any other plant vector through Phi^{-1}.
  const Matrix q2_map = spec_.disturbance.matched ? c.B : c.Phi_inv;
  q2_ = plant::MappedSignal(q2_map, plant::Signal(spec_.disturbance.signal, q2_map.cols()));
  q1_ = plant::MappedSignal(c.Phi_inv, plant::Signal(spec_.noise.signal, n));
  if (spec_.noise.initial_offset.size() != 0)
    math::require_shape(spec_.noise.initial_offset, n, 1, "noise.initial_offset");
  plant_ = std::make_unique<HeldInputPlant>(c.A, c.B, q2_);
  cvode_ = std::make_unique<CvodeIntegrator>(*plant_,
                                             cvode_settings(spec_.integrator, static_cast<int>(n)));
  // The loop is designed to reach the origin at T + tau (the consistent scheme at k_land h + tau).
  if (spec_.output.keep_samples)
    sample_times_ = output_sample_times(spec_.output, d.T + spec_.delay.tau, spec_.horizon);
}

SampledSimulator::~SampledSimulator() = default;

// One run of the sampled loop: the instants t_k = k h as a loop over hold intervals, the state
// of the run as members (in xi; x = Phi xi where it is recorded or judged). Each hold interval: the predictor and the feedback at t_k (control), the
// outcomes at t_k (observe_instant), then the plant over [t_k, t_{k+1}] (hold_exact or
// hold_integrated) with the dense samples inside it.
class SampledSimulator::Run {
 public:
  Run(SampledSimulator& sim, const Vector& x0, std::uint64_t seed);
  RunResult execute();

 private:
  void predictor(long k);
  void control(long k, double t_k);
  double r_of_unit(double& log_warm);
  double r_at_instant(const Vector& xt) const;
  void observe_instant(double t, const Vector& xt, bool after_control);
  void emit(const Eigen::Ref<const Vector>& xs);
  void hold_exact(long k, double t_k, double t_next, bool last);
  bool hold_integrated(double t_k, double t_next, bool last);
  // The next sample lies in the hold interval that ends at t_next (the last one includes it).
  bool sample_in_hold(double t_next, bool last) const {
    return last ? recorder_.sample_due(t_next) : recorder_.sample_due_before(t_next);
  }
  Eigen::Index slot(long i) const { return static_cast<Eigen::Index>(((i % N_) + N_) % N_); }

  SampledSimulator& sim_;
  const ClosedLoopSpec& spec_;
  const HomogeneousCoordinates& c_;
  const Eigen::Index n_, m_;
  const long N_;
  const double h_, horizon_;
  RunResult res_;
  RunRecorder recorder_;
  double N0_ = 0;
  // The feedback's workspace of this run (control/sampled_feedback.hpp).
  control::SampledFeedbackWorkspace feedback_ws_;
  // Separate warm starts for the instants and the dense samples, so that kept samples do not
  // change the outcomes in the last bits.
  double warm_instants_ = std::numeric_limits<double>::quiet_NaN(),
         warm_samples_ = std::numeric_limits<double>::quiet_NaN();
  // r at the last instant it was computed (the epsilon-settling times at the end).
  double r_last_ = std::numeric_limits<double>::quiet_NaN();
  // r only decides the epsilon-settling times, by comparisons with each level: once the norm's
  // bracket puts r below the lowest level (after the landing x_k is at the rounding floor), the
  // bound decides every comparison as the exact r would, without a Newton solve.
  double lowest_level_ = std::numeric_limits<double>::quiet_NaN();
  // Arrival on ||x_k|| (not on r, whose components scale as ||x||^{1/lambda_i}: a state at the
  // rounding floor 1e-17 ||x0|| has r ~ 1e-9 for lambda = (2, 1)).
  BelowSince arrival_;
  // Ring buffer of the last N inputs: column (i mod N) holds u_i for i in [k - N, k - 1].
  Matrix ring_;
  // x_, y_, y_meas_, x_s_: the state, the predictor, the measurement and a dense sample in xi;
  // x_out_, y_out_, y_meas_out_: their images in x (recorded).
  Vector x_, x_unit_, y_, y_meas_, q_, u_, v_, x_s_, x_out_, y_out_, y_meas_out_;
  long rhs0_ = 0, steps0_ = 0;
};

SampledSimulator::Run::Run(SampledSimulator& sim, const Vector& x0, std::uint64_t seed)
    : sim_(sim),
      spec_(sim.spec_),
      c_(*sim.coordinates_),
      n_(c_.A.rows()),
      m_(c_.B.cols()),
      N_(sim.N_),
      h_(sim.h_),
      horizon_(sim.spec_.horizon),
      recorder_(res_, sim.sample_times_, SampleRows{n_, m_, sim.N_ > 0}, SampleStatistics::none,
                spec_.output, spec_.horizon) {
  math::require_shape(x0, n_, 1, "x0");
  math::require_finite(x0, "x0");
  sim_.q1_ = run_signal(sim_.q1_.map(), spec_.noise.signal, seed, SeedStream::noise, horizon_);
  sim_.q2_ = run_signal(sim_.q2_.map(), spec_.disturbance.signal, seed, SeedStream::disturbance,
                        horizon_);
  x_ = c_.Phi_inv * x0;
  N0_ = math::quadratic_norm(c_.gains.PT, x_);
  if (N0_ == 0.0)
    throw math::InputError("x0: the sampled loop needs x0 != 0 (r = ||x/||x0|| ||_d is undefined)");
  feedback_ws_ = sim_.feedback_->make_workspace();
  const auto& eps = res_.epsilons;
  if (!eps.empty()) lowest_level_ = *std::min_element(eps.begin(), eps.end());
  arrival_.level = kArrivalRelativeNorm * x0.norm();
  ring_.resize(m_, std::max<long>(N_, 1));
  for (long j = 1; j <= N_; ++j)
    initial_control(spec_.delay, -static_cast<double>(j) * h_, h_, ring_.col(slot(-j)));
  for (Vector* w : {&x_unit_, &y_, &y_meas_, &q_, &x_s_, &x_out_, &y_out_, &y_meas_out_})
    w->resize(n_);
  u_.resize(m_);
  v_.resize(m_);
}

// y_k from x_k and u_{k-1}, ..., u_{k-N} (sampled_simulator.hpp).
void SampledSimulator::Run::predictor(long k) {
  if (N_ == 0) {
    y_ = x_;
    return;
  }
  y_.noalias() = sim_.Ad_N_ * x_;
  for (long j = 1; j <= N_; ++j) y_.noalias() += sim_.delay_terms_[j - 1] * ring_.col(slot(k - j));
}

// The measurement and the feedback at t_k: u_k, and the input v_k = u_{k-N} the plant receives.
void SampledSimulator::Run::control(long k, double t_k) {
  predictor(k);
  sim_.q1_.value(t_k, q_);
  y_meas_ = y_ + q_;
  if (k == 0) {
    Vector y0_meas = y_meas_;
    if (spec_.noise.initial_offset.size() == n_)
      y0_meas = y_ + c_.Phi_inv * spec_.noise.initial_offset;
    sim_.feedback_->reset(y0_meas, feedback_ws_);
  }
  sim_.feedback_->control(k, t_k, y_meas_, u_, feedback_ws_);
  recorder_.record_control(u_);
  if (N_ > 0) {
    v_ = ring_.col(slot(k));  // u_{k-N}, read before u_k overwrites its slot
    ring_.col(slot(k)) = u_;
  } else {
    v_ = u_;
  }
}

// r of x_unit_.
double SampledSimulator::Run::r_of_unit(double& log_warm) {
  const auto nr = sim_.norm_->evaluate(x_unit_, log_warm);
  if (std::isfinite(nr.log_value)) log_warm = nr.log_value;
  return nr.value;
}

// r of the state at an instant where the feedback has just evaluated ||y_hat_k/c||_d: the same
// number when y_hat_k is x_k (no delay, no noise) and c = ||x0|| (pt, ct; fxt with ||x0|| >= 1),
// so it is taken from the feedback (same norm, same x/c) instead of a second Newton solve.
// NaN when it cannot be taken.
double SampledSimulator::Run::r_at_instant(const Vector& xt) const {
  const double rho = feedback_ws_.normalized_norm;
  return N_ == 0 && feedback_ws_.law.normalization == N0_ && y_meas_ == xt ? rho : kNaN;
}

// The outcomes at an instant t (or at the horizon) of the state xt (in xi): arrival, epsilon
// levels, final residual.
void SampledSimulator::Run::observe_instant(double t, const Vector& xt, bool after_control) {
  x_out_.noalias() = c_.Phi.lazyProduct(xt);  // n small: no GEMV kernel
  arrival_.observe(t, x_out_.norm());
  if (!res_.epsilons.empty()) {
    double r = after_control ? r_at_instant(xt) : kNaN;
    if (std::isnan(r)) {
      x_unit_.noalias() = xt / N0_;
      const double bound = std::exp(sim_.norm_->log_upper_bound(x_unit_));
      r = bound <= lowest_level_ ? bound : r_of_unit(warm_instants_);
    }
    recorder_.observe_levels(r, [t](std::size_t) { return t; });
    r_last_ = r;
  }
  recorder_.record_state(t, x_out_);
}

// The next sample with the plant state xs (in xi) and the held values of the last instant.
void SampledSimulator::Run::emit(const Eigen::Ref<const Vector>& xs) {
  x_unit_.noalias() = xs / N0_;
  const double r = r_of_unit(warm_samples_);
  x_out_.noalias() = c_.Phi.lazyProduct(xs);
  y_meas_out_.noalias() = c_.Phi.lazyProduct(y_meas_);
  if (N_ > 0) {
    y_out_.noalias() = c_.Phi.lazyProduct(y_);
    recorder_.emit(x_out_, y_meas_out_, u_, r, y_out_);
  } else {
    recorder_.emit(x_out_, y_meas_out_, u_, r);
  }
}

// No disturbance: the plant is advanced exactly over [t_k, t_next] (math::zero_order_hold).
void SampledSimulator::Run::hold_exact(long k, double t_k, double t_next, bool last) {
  while (sample_in_hold(t_next, last)) {
    const double delta = recorder_.next_sample_time() - t_k;
    const auto part = math::zero_order_hold(c_.A, c_.B, delta);
    x_s_.noalias() = part.Ad * x_;
    x_s_.noalias() += part.Bd * v_;
    emit(x_s_);
  }
  if (t_next == static_cast<double>(k + 1) * h_) {
    x_s_.noalias() = sim_.zoh_.Ad.lazyProduct(x_);  // n small: coefficient-wise, no GEMV kernel
    x_s_.noalias() += sim_.zoh_.Bd.lazyProduct(v_);
  } else {  // the partial last hold up to the horizon
    const auto part = math::zero_order_hold(c_.A, c_.B, t_next - t_k);
    x_s_.noalias() = part.Ad * x_;
    x_s_.noalias() += part.Bd * v_;
  }
  x_ = x_s_;
}

// With a disturbance: CVODE from t_k to t_next, restarted at every jump of q2. False after a
// failure or a stop request (status and message set).
bool SampledSimulator::Run::hold_integrated(double t_k, double t_next, bool last) {
  CvodeIntegrator& cvode = *sim_.cvode_;
  sim_.plant_->set_input(v_, N0_);
  double t = t_k;
  Vector z = x_ / N0_, zd(n_);
  cvode.reset(t, z);
  ++res_.reinitializations;
  while (t < t_next) {
    const double stop = std::min(t_next, sim_.q2_.next_breakpoint(t));
    if (cvode.step(stop) == CvodeIntegrator::Outcome::failure) {
      res_.status = RunStatus::solver_failure;
      res_.message = failure_text(cvode, cvode.s());
      return false;
    }
    const double s_now = cvode.s();
    while (recorder_.sample_due(s_now) && sample_in_hold(t_next, last)) {
      cvode.dense(recorder_.next_sample_time(), zd, 0);
      emit(N0_ * zd);
    }
    t = s_now;
    if (cvode.steps() - steps0_ > spec_.integrator.max_steps) {
      res_.status = RunStatus::solver_failure;
      res_.message = step_limit_text(spec_.integrator.max_steps, t);
      return false;
    }
    if (sim_.stop_requested()) {
      res_.status = RunStatus::interrupted;
      res_.message = interrupted_text(t);
      return false;
    }
    if (t >= stop && t < t_next) {  // a jump of q2: restart the multistep history
      cvode.reset(t, cvode.y());
      ++res_.reinitializations;
    }
  }
  x_ = N0_ * cvode.y();
  return true;
}

RunResult SampledSimulator::Run::execute() {
  rhs0_ = sim_.cvode_->rhs_evaluations();
  steps0_ = sim_.cvode_->steps();
  const bool exact = sim_.q2_.is_zero();
  bool failed = false;
  for (long k = 0;; ++k) {
    const double t_k = static_cast<double>(k) * h_;
    if (t_k > horizon_) break;
    if (k % kStopPollInstants == 0 && sim_.stop_requested()) {
      res_.status = RunStatus::interrupted;
      res_.message = interrupted_text(t_k);
      failed = true;
      break;
    }
    control(k, t_k);
    observe_instant(t_k, x_, true);
    ++res_.steps;
    const double t_next = std::min(static_cast<double>(k + 1) * h_, horizon_);
    const bool last = t_next >= horizon_;
    if (t_next <= t_k) {  // t_k is the horizon
      while (recorder_.sample_due(horizon_)) emit(x_);
      break;
    }
    if (exact) {
      hold_exact(k, t_k, t_next, last);
    } else if (!hold_integrated(t_k, t_next, last)) {
      failed = true;
      break;
    }
    if (last) {
      observe_instant(t_next, x_, false);
      while (recorder_.sample_due(horizon_)) emit(x_);
      break;
    }
  }
  res_.rhs_evaluations = sim_.cvode_->rhs_evaluations() - rhs0_;
  recorder_.finish(r_last_);  // cuts the samples back after a failure
  if (failed) return res_;
  if (!std::isnan(arrival_.since)) {
    res_.status = RunStatus::settled;
    res_.settling_time = arrival_.since;
    res_.settling_time_error_bound = h_;
    res_.arrival_times.push_back(arrival_.since);
  } else {
    res_.status = RunStatus::not_settled;
  }
  return res_;
}

RunResult SampledSimulator::run(const Vector& x0, std::uint64_t seed) {
  return Run(*this, x0, seed).execute();
}

}  // namespace ptsim::simulation
