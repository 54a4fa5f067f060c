#include "simulation/simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "simulation/cvode_integrator.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/polar_closed_loop.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::simulation {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

void require_positive(double v, const std::string& field) {
  if (!(std::isfinite(v) && v > 0)) {
    std::ostringstream msg;
    msg << field << ": expected a finite number > 0, got " << v;
    throw math::InputError(msg.str());
  }
}

// A ControlSource that calls f(t, u) (a lambda of Simulator::run; no allocation).
template <class F>
class FunctionSource final : public ControlSource {
 public:
  explicit FunctionSource(const F& f) : f_(f) {}
  void value(double t, Eigen::Ref<Vector> u) const override { f_(t, u); }

 private:
  const F& f_;
};

std::string number_text(double v) {
  std::ostringstream out;
  out.precision(12);
  out << v;
  return out.str();
}

void validate_delay_and_sampling(const ClosedLoopSpec& spec) {
  const DelaySettings& d = spec.delay;
  const SamplingSettings& h = spec.sampling;
  const Eigen::Index m = spec.design.B.cols();
  if (!(std::isfinite(d.tau) && d.tau >= 0))
    throw math::InputError("delay.tau: expected a finite number >= 0, got " + number_text(d.tau));
  if (d.tau == 0 && d.initial_control != InitialControlKind::zero)
    throw math::InputError("delay.initial_control: an initial control needs delay.tau > 0");
  if (d.initial_control == InitialControlKind::constant) {
    math::require_shape(d.phi_value, m, 1, "delay.initial_control.value");
    math::require_finite(d.phi_value, "delay.initial_control.value");
  }
  if (d.initial_control == InitialControlKind::samples) {
    const auto k = static_cast<Eigen::Index>(d.phi_times.size());
    if (k == 0) throw math::InputError("delay.initial_control.times: expected a non-empty list");
    math::require_shape(d.phi_values, m, k, "delay.initial_control.values");
    math::require_finite(d.phi_values, "delay.initial_control.values");
    if (d.phi_times.front() != -d.tau)
      throw math::InputError("delay.initial_control.times: expected the first time to be -tau = " +
                             number_text(-d.tau) + ", got " + number_text(d.phi_times.front()));
    for (std::size_t j = 0; j < d.phi_times.size(); ++j) {
      if (!(d.phi_times[j] < 0))
        throw math::InputError("delay.initial_control.times[" + std::to_string(j) +
                               "]: expected a time in [-tau, 0), got " + number_text(d.phi_times[j]));
      if (j > 0 && !(d.phi_times[j] > d.phi_times[j - 1]))
        throw math::InputError("delay.initial_control.times[" + std::to_string(j) +
                               "]: expected strictly increasing times");
    }
  }
  if (h.scheme == SamplingScheme::continuous) return;
  if (!(std::isfinite(h.period) && h.period > 0 && h.period <= spec.design.T))
    throw math::InputError("sampling.period: expected h in (0, T] = (0, " +
                           number_text(spec.design.T) + "] for scheme " + to_string(h.scheme) +
                           ", got " + number_text(h.period));
  if (spec.horizon / h.period > 1e7)
    throw math::InputError("sampling.period: horizon / period exceeds 1e7 samples");
  // The sampled predictor sums whole held samples (sampled_simulator.hpp): tau = N h.
  const double N = d.tau / h.period;
  if (std::abs(N - std::round(N)) > 1e-9 * std::max(1.0, N))
    throw math::InputError("delay.tau: expected an integer multiple of sampling.period h = " +
                           number_text(h.period) + " for scheme " + to_string(h.scheme) +
                           ", got tau = " + number_text(d.tau) + " = " + number_text(N) + " h");
}

// Saves the controller's warm start and restores it on scope exit (controller.hpp).
class WarmStartGuard {
 public:
  explicit WarmStartGuard(control::Controller& c) : c_(c), saved_(c.warm_start()) {}
  ~WarmStartGuard() { c_.set_warm_start(saved_); }
  WarmStartGuard(const WarmStartGuard&) = delete;
  WarmStartGuard& operator=(const WarmStartGuard&) = delete;

 private:
  control::Controller& c_;
  double saved_;
};

}  // namespace

void validate(const ClosedLoopSpec& spec) {
  require_positive(spec.horizon, "horizon");
  require_positive(spec.integrator.rtol, "integrator.rtol");
  require_positive(spec.integrator.atol, "integrator.atol");
  if (spec.integrator.max_steps <= 0) throw math::InputError("integrator.max_steps: expected > 0");
  if (!(spec.integrator.arrival_threshold > 0 && spec.integrator.arrival_threshold < 1e-3))
    throw math::InputError("integrator.arrival_threshold: expected a number in (0, 1e-3)");
  if (spec.integrator.max_origin_events <= 0)
    throw math::InputError("integrator.max_origin_events: expected > 0");
  require_positive(spec.output.sample_period, "output.sample_period");
  if (spec.horizon / spec.output.sample_period > 1e7)
    throw math::InputError("output.sample_period: horizon / sample_period exceeds 1e7 samples");
  if (!(spec.output.final_window > 0 && spec.output.final_window <= spec.horizon))
    throw math::InputError("output.final_window: expected a number in (0, horizon]");
  for (double e : spec.output.epsilons)
    if (!(e > 0 && e <= 1)) throw math::InputError("output.epsilons: expected numbers in (0, 1]");
  require_positive(spec.design.T, "T");
  if (spec.disturbance.map.size() != 0) {
    math::require_shape(spec.disturbance.map, spec.design.A.rows(), -1, "disturbance.map");
    math::require_finite(spec.disturbance.map, "disturbance.map");
  }
  validate_delay_and_sampling(spec);
}

// The state of one run: what has been computed so far.
struct Simulator::Run {
  RunResult result;
  std::size_t next_sample = 0, sample_count = 0;
  double sample_period = 0, horizon = 0, window_start = 0;
  std::vector<double> epsilon_candidate;  // last downward epsilon-crossing (NaN after an upward)
  int origin_events = 0;

  void record_x(double t, const Vector& x) {
    if (t >= window_start) result.final_residual = std::max(result.final_residual, x.norm());
  }
  void record_u(const Vector& u) {
    result.max_abs_u = std::max(result.max_abs_u, u.cwiseAbs().maxCoeff());
  }
  // Sample k is at k * period (an integer multiple, never an accumulated sum), and the last one
  // at most at the horizon.
  double sample_time(std::size_t k) const {
    return std::min(static_cast<double>(k) * sample_period, horizon);
  }
};

Simulator::Simulator(const ClosedLoopSpec& spec) : spec_(spec) {
  validate(spec_);
  if (spec_.delay.tau != 0 || spec_.sampling.scheme != SamplingScheme::continuous)
    throw math::InputError(
        "Simulator: the continuous delay-free simulator got a delayed or sampled spec (use "
        "make_simulator)");
  coordinates_ = std::make_unique<HomogeneousCoordinates>(
      HomogeneousCoordinates::from_design(spec_.design));
  const auto& c = *coordinates_;
  control::ControllerOptions options = spec_.controller;
  if (options.kind == control::ControllerKind::linear)
    options.linear_gain = spec_.controller.linear_gain * c.Phi;  // u = K_lin x = (K_lin Phi) xi
  controller_ = control::make_controller(options, c.gains);
  const Eigen::Index n = c.lambda.size(), m = c.B.cols();
  // q2 in xi: matched disturbances use the exactly structured B_xi, so they stay matched; an
  // explicit map (the delayed simulator's e^{A tau} B) is taken to xi like any plant vector.
  const Matrix q2_map = spec_.disturbance.map.size() != 0 ? Matrix(c.Phi_inv * spec_.disturbance.map)
                        : spec_.disturbance.matched      ? c.B
                                                         : c.Phi_inv;
  q2_ = plant::MappedSignal(q2_map, plant::Signal(spec_.disturbance.signal, q2_map.cols()));
  q1_ = plant::MappedSignal(c.Phi_inv, plant::Signal(spec_.noise.signal, n));
  if (spec_.noise.initial_offset.size() != 0)
    math::require_shape(spec_.noise.initial_offset, n, 1, "noise.initial_offset");
  loop_ = std::make_unique<PolarClosedLoop>(c, *controller_, q2_, q1_, spec_.output.epsilons,
                                            spec_.integrator.arrival_threshold);
  CvodeSettings settings;
  settings.bdf = spec_.integrator.method == IntegrationMethod::bdf;
  settings.rtol = spec_.integrator.rtol;
  // Every component of (tau = t/T, rho, theta) is O(1): one absolute tolerance for all.
  settings.atol.assign(n + 2, spec_.integrator.atol);
  integrator_ = std::make_unique<CvodeIntegrator>(*loop_, settings);
  norm_ = std::make_unique<math::HomogeneousNorm>(math::Dilation(c.gains.Gd), c.gains.PT);
  B_pinv_ = c.B.completeOrthogonalDecomposition().pseudoInverse();
  (void)m;
}

Simulator::~Simulator() = default;

RunResult Simulator::run(const Vector& x0, std::uint64_t seed, ControlObserver* observer) {
  const auto& c = *coordinates_;
  const Eigen::Index n = c.lambda.size(), m = c.B.cols();
  math::require_shape(x0, n, 1, "x0");
  math::require_finite(x0, "x0");

  Run run;
  RunResult& res = run.result;
  res.epsilons = spec_.output.epsilons;
  res.epsilon_settling_times.assign(res.epsilons.size(), kNaN);
  run.epsilon_candidate.assign(res.epsilons.size(), kNaN);
  run.horizon = spec_.horizon;
  run.window_start = spec_.horizon - spec_.output.final_window;
  run.sample_period = spec_.output.sample_period;
  run.sample_count =
      spec_.output.keep_samples
          ? static_cast<std::size_t>(std::floor(spec_.horizon / run.sample_period + 1e-6)) + 1
          : 0;
  res.t.resize(run.sample_count);
  res.x.resize(n, run.sample_count);
  res.x_measured.resize(n, run.sample_count);
  res.u.resize(m, run.sample_count);
  res.r.resize(run.sample_count);

  // The run's signals, seeded from the run seed (seeds.hpp).
  q1_ = plant::MappedSignal(q1_.map(), plant::Signal(seeded(spec_.noise.signal, seed, SeedStream::noise), n));
  q2_ = plant::MappedSignal(
      q2_.map(), plant::Signal(seeded(spec_.disturbance.signal, seed, SeedStream::disturbance),
                               q2_.map().cols()));
  q1_.prepare(spec_.horizon);
  q2_.prepare(spec_.horizon);

  const Vector xi0 = c.Phi_inv * x0;
  const double N0 = std::sqrt(xi0.dot(c.gains.PT * xi0));
  Vector x0_measured = x0;
  if (spec_.noise.initial_offset.size() == n) x0_measured += spec_.noise.initial_offset;
  controller_->reset(c.Phi_inv * x0_measured);
  const control::FilippovSet U0 = controller_->filippov_set();

  Vector xi(n), xi_m(n), u(m), q(n), x(n);
  auto emit = [&](std::size_t k, const Vector& xi_v, const Vector& xi_meas, const Vector& u_v,
                  double r) {
    res.t[k] = run.sample_time(k);
    res.x.col(k) = c.Phi * xi_v;
    res.x_measured.col(k) = c.Phi * xi_meas;
    res.u.col(k) = u_v;
    res.r[k] = r;
    run.record_x(res.t[k], res.x.col(k));
    run.record_u(u_v);
  };
  // The equivalent control at the origin: B u_eq = -q2(t) (least squares if q2 is not matched),
  // and whether it lies in U0 (margin >= 0; q2 outside range(B) is never feasible).
  auto equivalent_control = [&](double t, Vector& u_eq) {
    q2_.value(t, q);
    u_eq = -(B_pinv_ * q);
    const double unmatched = (c.B * u_eq + q).norm();
    if (unmatched > 1e-12 * std::max(1.0, q.norm())) return -kInf;
    return U0.margin(u_eq);
  };
  Vector u_eq(m);
  const Vector zero_n = Vector::Zero(n);
  auto emit_origin_until = [&](double t_end) {  // samples with t_k <= t_end at the origin
    while (run.next_sample < run.sample_count && run.sample_time(run.next_sample) <= t_end) {
      equivalent_control(run.sample_time(run.next_sample), u_eq);
      emit(run.next_sample, zero_n, zero_n, u_eq, 0.0);
      ++run.next_sample;
    }
    if (t_end >= run.window_start) run.record_x(t_end, zero_n);
  };

  // The observer's view of u (ControlObserver): pieces from observed_t on; observed_break marks a
  // restart of the integration since the last piece.
  double observed_t = 0.0;
  bool observed_break = true;
  auto observe_constant = [&](double t1, const Vector& value, bool breakpoint) {
    if (!observer || !(t1 > observed_t)) return;
    observer->constant(observed_t, t1, breakpoint || observed_break, value);
    observed_t = t1;
    observed_break = false;
  };
  // The equivalent control at the origin up to t1: constant between the jumps of q2, smooth
  // stretches of the grid step of exit_time_from_origin for a sinusoid.
  auto observe_origin = [&](double t1) {
    if (!observer) return;
    observed_break = true;  // u jumps from the limit of u_ct to u_eq
    const auto& src = q2_.source().spec();
    const bool constant_q2 = q2_.is_zero() || src.kind == plant::SignalKind::constant ||
                             (src.kind == plant::SignalKind::sinusoid && src.frequency == 0.0);
    while (observed_t < t1) {
      if (constant_q2 || src.kind == plant::SignalKind::random) {
        const double b = constant_q2 ? t1 : std::min(t1, q2_.next_breakpoint(observed_t));
        equivalent_control(0.5 * (observed_t + b), u_eq);  // inside the piece: the right value
        observe_constant(b, u_eq, true);
      } else {
        const double h = std::min(2.0 * kPi / std::abs(src.frequency) / 64.0, spec_.horizon / 1000.0);
        const double b = std::min(t1, observed_t + h);
        auto u_at = [&](double t, Eigen::Ref<Vector> out) {
          equivalent_control(t, u_eq);
          out = u_eq;
        };
        observer->smooth(observed_t, b, observed_break, FunctionSource<decltype(u_at)>(u_at));
        observed_t = b;
        observed_break = false;
      }
    }
  };

  if (N0 == 0.0) {
    // x0 = 0: the zero solution, provided nothing pushes the state away.
    if (!q2_.is_zero() || !q1_.is_zero())
      throw math::InputError(
          "x0: the zero initial state with a disturbance or noise is not supported (the "
          "homogeneous coordinates are scaled by ||x0||)");
    res.status = RunStatus::settled;
    res.settling_time = 0.0;
    res.settling_time_error_bound = 0.0;
    emit_origin_until(spec_.horizon);
    if (observer) observer->arrived(0.0);
    observe_origin(spec_.horizon);
    std::fill(res.epsilon_settling_times.begin(), res.epsilon_settling_times.end(), 0.0);
    return res;
  }

  // Arrival is an exact event only where a Filippov sliding mode can exist: a discontinuous law
  // (U0 != {0}) and an exact measurement.
  const bool arrival_active = U0.radius > 0 && q1_.is_zero();
  auto next_known_time = [&](double t) {
    return std::min({q1_.next_breakpoint(t), q2_.next_breakpoint(t), spec_.horizon});
  };

  // Polar initial state: rho = 0 (||x0/||x0|| ||_d = 1 since ||x0/||x0|| || = 1), theta = xi0/N0.
  Vector y(n + 2), y_dense(n + 2), dy(n + 2);
  loop_->set_time(y.data(), 0.0);
  y[PolarClosedLoop::kRho] = 0.0;
  y.tail(n) = xi0 / N0;
  loop_->start_run(N0, arrival_active, next_known_time(0.0));

  // Re-project theta onto the unit sphere without moving x: theta = d(s) theta', rho' = rho + s.
  auto normalise = [&](Vector& state) {
    const Vector theta = state.tail(n);
    const auto nr = norm_->evaluate(theta, 0.0);
    if (!nr.converged || !(nr.value > 0)) return;
    Vector theta_unit(n);
    norm_->projection(theta, theta_unit, nr.log_value);
    state[PolarClosedLoop::kRho] += nr.log_value;
    state.tail(n) = theta_unit;
  };

  const long steps0 = integrator_->steps(), rhs0 = integrator_->rhs_evaluations();
  double sigma = 0.0;
  integrator_->reset(sigma, y);
  ++res.reinitializations;
  bool at_origin = false, finished = false;
  double t_prev = 0.0, sigma_prev = 0.0;

  // sigma_k with t(sigma_k) = t_k inside the last step (t_prev, t_now]: Newton's method on the
  // dense output (t is monotone in sigma). Leaves y(sigma_k) in y_dense. The samples take
  // dt/dsigma from the interpolant's derivative; the observer's nodes (`rate_from_state`, 9 per
  // step) from the state, dt/dsigma = T e^rho, which saves one CVodeGetDky per iteration.
  auto sigma_at = [&](double tk, double t_now, double sigma_now, bool rate_from_state) {
    double sk = (t_now > t_prev) ? sigma_prev + (sigma_now - sigma_prev) * (tk - t_prev) / (t_now - t_prev)
                                 : sigma_now;
    bool at_sk = false;
    for (int it = 0; it < 30; ++it) {
      integrator_->dense(sk, y_dense, 0);
      at_sk = true;
      const double err = loop_->time(y_dense.data()) - tk;
      if (std::abs(err) <= 4e-16 * std::max(1.0, std::abs(tk))) break;
      double rate;
      if (rate_from_state) {
        rate = spec_.design.T * std::exp(y_dense[PolarClosedLoop::kRho]);
      } else {
        integrator_->dense(sk, dy, 1);
        rate = loop_->time_rate(dy.data());
      }
      double next = sk - err / rate;
      sk = std::clamp(next, std::min(sigma_prev, sigma_now), std::max(sigma_prev, sigma_now));
      at_sk = false;
    }
    if (!at_sk || !rate_from_state) integrator_->dense(sk, y_dense, 0);
    return sk;
  };
  // Samples in (t_prev, t_now] from the dense output of the last step.
  // The controller's warm start is restored afterwards: samples must not perturb the run (a run
  // with samples is bitwise the run without; ptsim replay relies on it).
  auto emit_polar_samples = [&](double t_now, double sigma_now) {
    const WarmStartGuard guard(*controller_);
    while (run.next_sample < run.sample_count && run.sample_time(run.next_sample) <= t_now) {
      sigma_at(run.sample_time(run.next_sample), t_now, sigma_now, false);
      loop_->evaluate(y_dense.data(), xi, xi_m, u);
      emit(run.next_sample, xi, xi_m, u, std::exp(y_dense[PolarClosedLoop::kRho]));
      ++run.next_sample;
    }
  };

  // The last step as a smooth piece of u for the observer: u(t) = u_ct(x(sigma(t))) on the dense
  // output (ControlHistory interpolates it at Chebyshev nodes in t).
  Vector xi_o(n), xi_mo(n);
  auto observe_step = [&](double t_now, double sigma_now) {
    if (!observer || !(t_now > observed_t)) return;
    const WarmStartGuard guard(*controller_);
    auto u_at = [&](double t, Eigen::Ref<Vector> out) {
      sigma_at(t, t_now, sigma_now, true);
      loop_->evaluate(y_dense.data(), xi_o, xi_mo, out);
    };
    observer->smooth(observed_t, t_now, observed_break, FunctionSource<decltype(u_at)>(u_at));
    observed_t = t_now;
    observed_break = false;
  };

  auto fail = [&](RunStatus status, const std::string& message) {
    res.status = status;
    res.message = message;
    finished = true;
  };

  // At the origin from t_s: hold x = 0 while the equivalent control lies in U0; returns the exit
  // time (>= horizon: stays until the horizon).
  auto exit_time_from_origin = [&](double t_s) {
    if (equivalent_control(t_s, u_eq) < 0) return t_s;
    const auto& src = q2_.source().spec();
    if (q2_.is_zero() || src.kind == plant::SignalKind::constant ||
        (src.kind == plant::SignalKind::sinusoid && src.frequency == 0.0))
      return kInf;
    if (src.kind == plant::SignalKind::random) {  // constant between jumps: check each jump
      for (double b = q2_.next_breakpoint(t_s); b < spec_.horizon; b = q2_.next_breakpoint(b))
        if (equivalent_control(b, u_eq) < 0) return b;
      return kInf;
    }
    // Sinusoid: a grid of h <= period/64, then bisection of the first sign change.
    const double h = std::min(2.0 * kPi / std::abs(src.frequency) / 64.0, spec_.horizon / 1000.0);
    double a = t_s;
    for (long k = 1;; ++k) {
      double b = t_s + static_cast<double>(k) * h;
      if (a >= spec_.horizon) return kInf;
      if (equivalent_control(b, u_eq) < 0) {
        for (int it = 0; it < 200 && b - a > 1e-15 * std::max(1.0, b); ++it) {
          const double mid = 0.5 * (a + b);
          (equivalent_control(mid, u_eq) < 0 ? b : a) = mid;
        }
        return b;
      }
      a = b;
    }
  };

  // Leaves the origin at t_e with x' = B u* + q2(t_e), u* the point of U0 closest to u_eq: the
  // polar state after the explicit step delta that brings r to 4 eps_a.
  auto leave_origin = [&](double t_e) {
    equivalent_control(t_e, u_eq);
    q2_.value(t_e, q);
    Vector v = c.B * U0.closest_point(u_eq) + q;
    if (v.norm() == 0.0) v = c.B.col(0);
    const double target = std::log(4.0 * spec_.integrator.arrival_threshold);
    double lo = -700.0, hi = 50.0;  // bracket of ln delta: ||delta v / N0||_d is increasing
    for (int it = 0; it < 200 && hi - lo > 1e-13; ++it) {
      const double mid = 0.5 * (lo + hi);
      const Vector z = std::exp(mid) * v / N0;
      (norm_->evaluate(z).log_value < target ? lo : hi) = mid;
    }
    const double delta = std::exp(hi);
    const Vector z = delta * v / N0;
    Vector theta(n);
    const auto nr = norm_->projection(z, theta);
    loop_->set_time(y.data(), t_e + delta);
    y[PolarClosedLoop::kRho] = nr.log_value;
    y.tail(n) = theta;
  };

  while (!finished) {
    if (at_origin) break;
    const auto outcome = integrator_->step(sigma + 1e6);
    if (outcome == CvodeIntegrator::Outcome::failure) {
      std::ostringstream msg;
      msg << "CVODE failed at t = " << loop_->time(integrator_->y().data()) << ": "
          << integrator_->failure_message();
      fail(RunStatus::solver_failure, msg.str());
      break;
    }
    sigma = integrator_->s();
    y = integrator_->y();
    const double t_now = loop_->time(y.data());
    emit_polar_samples(t_now, sigma);
    observe_step(t_now, sigma);
    loop_->evaluate(y.data(), xi, xi_m, u);
    x.noalias() = c.Phi * xi;
    run.record_x(t_now, x);
    run.record_u(u);
    t_prev = t_now;
    sigma_prev = sigma;
    if (integrator_->steps() - steps0 > spec_.integrator.max_steps) {
      std::ostringstream msg;
      msg << "max_steps (" << spec_.integrator.max_steps << ") reached at t = " << t_now;
      fail(RunStatus::solver_failure, msg.str());
      break;
    }
    if (outcome != CvodeIntegrator::Outcome::root) continue;

    ++res.events;
    const auto& found = integrator_->roots_found();
    for (std::size_t j = 0; j < res.epsilons.size(); ++j) {
      const int f = found[PolarClosedLoop::kRootEpsilon + j];
      if (f < 0) run.epsilon_candidate[j] = t_now;
      if (f > 0) run.epsilon_candidate[j] = kNaN;
    }
    // An epsilon-crossing is an observation, not a discontinuity: no restart is needed.
    bool restart = false;
    for (int i = 0; i < static_cast<int>(found.size()); ++i)
      if (found[i] != 0 && (i < PolarClosedLoop::kRootEpsilon || i >= loop_->numerical_zero_root()))
        restart = true;
    if (!restart) continue;
    if (found[loop_->numerical_zero_root()] < 0) {
      // r < 1e-150: below this xi underflows; the state is zero to every printed digit.
      std::ostringstream msg;
      msg << "numerical zero (r < " << PolarClosedLoop::kNumericalZero << ") reached at t = "
          << t_now << " by a law that is continuous at x = 0; x = 0 from then on";
      res.message = msg.str();
      emit_origin_until(spec_.horizon);
      observe_origin(spec_.horizon);
      for (std::size_t j = 0; j < res.epsilons.size(); ++j)
        if (std::isnan(run.epsilon_candidate[j])) run.epsilon_candidate[j] = t_now;
      res.status = RunStatus::not_settled;
      at_origin = true;  // held, but not a finite-time arrival
      finished = true;
      break;
    }
    // The known time first: handling an arrival may move t past it (leaving the origin), and t must
    // never be snapped back afterwards.
    if (found[PolarClosedLoop::kRootStop] > 0) {
      loop_->set_time(y.data(), loop_->stop_time());  // a known time: snap t onto it
      if (loop_->stop_time() >= spec_.horizon) {
        emit_polar_samples(spec_.horizon, sigma);
        res.status = RunStatus::not_settled;
        finished = true;
        break;
      }
    }
    if (found[PolarClosedLoop::kRootArrival] < 0) {
      // Arrival: extrapolate the remaining time with the rate at the event (simulator.hpp).
      const double rate = loop_->rho_rate(y.data());  // d rho/dt = (dr/dt)/r
      const double remaining = rate < 0 ? 1.0 / -rate : 0.0;
      const double t_s = t_now + remaining;
      res.arrival_times.push_back(t_s);
      res.settling_time_error_bound = remaining;
      if (observer) {
        observe_constant(t_s, u, false);  // u(t_a) over the extrapolated remaining time
        observer->arrived(t_s);
      }
      if (++run.origin_events > spec_.integrator.max_origin_events) {
        fail(RunStatus::event_limit, "more than integrator.max_origin_events arrivals and exits");
        break;
      }
      const double t_e = exit_time_from_origin(t_s);
      emit_origin_until(std::min(t_e, spec_.horizon));
      observe_origin(std::min(t_e, spec_.horizon));
      if (t_e >= spec_.horizon) {
        res.status = RunStatus::settled;
        res.settling_time = t_s;
        at_origin = true;
        finished = true;
        break;
      }
      res.exit_times.push_back(t_e);
      ++run.origin_events;
      leave_origin(t_e);
      emit_origin_until(loop_->time(y.data()));
      if (observer) {  // the explicit exit step, x' = B u* + q2(t_e)
        equivalent_control(t_e, u_eq);
        observe_constant(loop_->time(y.data()), U0.closest_point(u_eq), true);
      }
      t_prev = loop_->time(y.data());
    }
    loop_->set_stop_time(next_known_time(loop_->time(y.data())));
    normalise(y);
    integrator_->reset(sigma, y);
    ++res.reinitializations;
    observed_break = true;
    t_prev = loop_->time(y.data());
    sigma_prev = sigma;
  }

  // Samples never reached (a solver failure) are dropped: the arrays hold what was computed.
  if (run.next_sample < run.sample_count) {
    const auto k = static_cast<Eigen::Index>(run.next_sample);
    res.t.conservativeResize(k);
    res.x.conservativeResize(n, k);
    res.x_measured.conservativeResize(n, k);
    res.u.conservativeResize(m, k);
    res.r.conservativeResize(k);
  }
  const double r_end = at_origin ? 0.0 : std::exp(y[PolarClosedLoop::kRho]);
  for (std::size_t j = 0; j < res.epsilons.size(); ++j) {
    if (res.status != RunStatus::solver_failure && res.status != RunStatus::event_limit &&
        r_end <= res.epsilons[j])
      res.epsilon_settling_times[j] = std::isnan(run.epsilon_candidate[j]) ? 0.0 : run.epsilon_candidate[j];
  }
  res.steps = integrator_->steps() - steps0;
  res.rhs_evaluations = integrator_->rhs_evaluations() - rhs0;
  return res;
}

RunResult simulate_run(const ClosedLoopSpec& spec, const Vector& x0, std::uint64_t seed) {
  return make_simulator(spec)->run(x0, seed);
}

}  // namespace ptsim::simulation
