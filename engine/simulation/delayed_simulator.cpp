#include "simulation/delayed_simulator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include "math/constants.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/output_grid.hpp"
#include "simulation/run_recorder.hpp"
#include "simulation/seeds.hpp"

namespace ptsim::simulation {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();
// Relative distance below which two times are one for CVODE (its CV_TOO_CLOSE test is ~2 ulps).
constexpr double kTooClose = 64 * kEps;
// The plant is advanced once the feedback loop is this fraction of tau ahead of it: a few long
// plant integrations per tau instead of one per feedback step, while the history the plant still
// needs stays within (1 + kPlantLagFraction) tau.
constexpr double kPlantLagFraction = 1.0 / 8.0;
// The plant's tolerances are absolute in z = x / scale. Its right-hand side cancels terms of the
// trajectory's size (A x against B u(t - tau)), whose rounding, ~1e-16 max ||x||, no step can
// resolve below; with scale = ||x0|| and atol 1e-13 that needs max ||x|| <~ 1e3 ||x0||. The ten-
// integrator chain's trajectory reaches 6e10 ||x0|| (max|u| 3.3e12), and its plant stopped at
// the step limit at T + tau (2,000,000 steps at t = 1.25, against the feedback loop's 50,380).
// So the scale follows the trajectory: once ||x||_inf exceeds this factor times it, the scale
// becomes ||x||_inf and the plant restarts there (a restart per factor 64 of growth: the plant's
// accuracy stays rtol relative to its largest state, as the feedback loop's in polar coordinates).
constexpr double kPlantScaleGrowth = 64.0;

// ||x||_{P_T} = sqrt(xi^T P_T xi) with P_T and xi = Phi^{-1} x in the design's coordinates.
double pt_norm(const HomogeneousCoordinates& c, const Vector& x) {
  return math::quadratic_norm(c.gains.PT, c.Phi_inv * x);
}

// The spec of the predictor's delay-free loop (eq. system_y_pert): no delay; its disturbance is
// mapped by e^{A tau} (the Simulator's disturbance_map).
ClosedLoopSpec feedback_spec(const ClosedLoopSpec& spec) {
  ClosedLoopSpec s = spec;
  s.delay = DelaySettings{};
  return s;
}

Matrix disturbance_map(const ClosedLoopSpec& spec) {
  const Eigen::Index n = spec.design.A.rows();
  return spec.disturbance.matched ? spec.design.B : Matrix(Matrix::Identity(n, n));
}

const ClosedLoopSpec& checked(const ClosedLoopSpec& spec) {
  validate(spec);
  if (!(spec.delay.tau > 0) || spec.sampling.scheme != SamplingScheme::continuous)
    throw math::InputError(
        "DelayedSimulator: expected delay.tau > 0 and sampling.scheme continuous (use "
        "make_simulator)");
  return spec;
}

// The identity x(t) = y(t - tau) for t >= tau (q2 = 0, proof of Theorem thm:PT_predictor) on the
// recorded x. The plant is propagated open-loop from the history of u: nothing feeds its error
// back, so with alpha = max Re eig(A) > 0 its rounding (and, under CVODE, integration) error grows
// as e^{alpha t} and x leaves the identity once that factor beats ~1/eps (the cart-pole, alpha =
// 4.65, T = 100, tau = 25: exact to 5e-14 of max ||y|| at t = 25.1, 7 % at t = 32, 1e186 times
// max ||y|| before the snap at 125, where x = 0 is set by the identity). Checked: the jump of the
// snap, ||x(t_s + tau-)|| <= kIdentityTolerance max ||y|| (max over y0, the feedback loop's
// samples, x0 and x's samples before tau), and ||x(t_k)|| <= 2 max ||y|| at the samples t_k >= tau (sup ||x|| on [tau, horizon]
// is sup ||y|| on [0, horizon - tau]; the factor 2 covers the two sample grids' phases). Returns
// what failed ("" if nothing). kIdentityTolerance is a test for a departure, which grows by
// orders of magnitude per 1/alpha, not for the accuracy of x. Legitimate mismatches: the plant is
// the open-loop response to the history of u, so it carries the feedback loop's local errors
// propagated by e^{A (t - s)} instead of the closed loop's contraction (x(t + tau) - y(t) =
// -int_0^t e^{A (t - s)} delta(s) ds, delta the feedback loop's defect); for the ten-integrator
// chain ||e^{A s}|| grows as s^9 / 9!. Measured over the delay audit (pt, ct, fxt, lin, tv on the
// plant library, T = 1 and 100, max over the samples of ||x(t + tau) - y(t)|| / max ||y||): at
// most 4.1e-5 for the runs that snap (the chain's pt / ct at T = 100, 1.5e-6 at rtol 1e-13: the
// feedback loop's integration error), all other settling runs <= 1.2e-9; the chain's lin / tv at
// T = 100, which never snap, 5.6e-5 / 1.9e-4 (7.6e-3 / 3.6e-2 before the merged steps were held
// per component). Before the observer's u was timed right in the law's
// scale (sigma_at in simulator.cpp) fxt runs from ||y0||_{P_T} < 1 had up to 3.0e-3 here (the
// chain at T = 100; now 3.9e-9).
// The chain's lin / tv mismatch at T = 100 was once taken for the conditioning of the open-loop
// propagation (eps ||e^{A t}||_2 = 0.9 at t = 225); it was the plant's merged steps, held to
// rtol ||x||_inf only (advance_exact's comment): now 5.6e-5 / 1.9e-4 max ||y||, what the feedback
// loop's own u error explains (lin against its closed form, 50 digits). The identity is also
// checked sample by sample against max(kIdentityTolerance, kIdentityRounding unit kappa(t))
// max ||y|| (identity_departure, below): kappa(t) is a normwise bound, loose where the state's
// components differ in size (on the chain it passed the old 7.6e-3 at t = 225; the 1e-3 floor
// alone would have caught it), and a larger departure is reported (before, a mismatch below
// 2 max ||y|| without a snap went unseen).
constexpr double kIdentityTolerance = 1e-3;

}  // namespace

// The condition of the plant's open-loop propagation (the comment of kIdentityTolerance):
// kappa(t) = max_{r <= t} ||e^{A r}||_F, a bound on the amplification of an error made at any
// s <= t into x(t). The relative errors the plant makes per step, `unit` (eps for the closed form,
// rtol for CVODE), allow ||x(t) - y(t - tau)|| up to ~unit kappa(t) max ||y|| without any defect
// (an upper bound: rounding is relative per component, and where the components differ in size,
// as on the ten-integrator chain at T = 100, kappa(225) = 4.1e15 in the 2-norm, eps kappa = 0.9,
// the plant is far more accurate: 5.6e-5 / 1.9e-4 max ||y|| for lin / tv, advance_exact).
constexpr double kIdentityRounding = 1.0;

std::string identity_departure(const Matrix& A, double tau, const RunResult& res, const Matrix& y,
                               const Vector& x0, const Vector& y0, double snap_jump, double unit) {
  // The trajectory's scale: y, and x before tau (its free response and phi's, which y does not
  // hold: y = 0 for the paper's x0* with y0 = 0).
  double y_sup = std::max(y0.stableNorm(), x0.stableNorm());
  for (Eigen::Index k = 0; k < y.cols(); ++k) y_sup = std::max(y_sup, y.col(k).stableNorm());
  for (Eigen::Index k = 0; k < res.t.size() && res.t[k] < tau; ++k)
    y_sup = std::max(y_sup, res.x.col(k).stableNorm());
  double t_departed = kNaN;
  for (Eigen::Index k = 0; k < res.t.size(); ++k)
    if (res.t[k] >= tau && !(res.x.col(k).stableNorm() <= 2 * y_sup)) {
      t_departed = res.t[k];
      break;
    }
  // The identity itself at the samples t_k whose t_k - tau is a sample t_j (the audit's grid:
  // tau = 250 sample periods), against the condition kappa(t_k) (kIdentityRounding).
  double t_mismatch = kNaN, mismatch = 0, mismatch_tol = 0;
  {
    const Eigen::Index n = A.rows();
    Matrix Phi = Matrix::Identity(n, n), step(n, n);
    double kappa = std::sqrt(static_cast<double>(n)), t_prev = 0, dt_prev = kNaN;
    Eigen::Index j = 0;
    for (Eigen::Index k = 0; k < res.t.size(); ++k) {
      const double t = res.t[k];
      if (t > t_prev && std::isfinite(kappa)) {
        const double dt = t - t_prev;
        if (!(std::abs(dt - dt_prev) <= 8 * kEps * dt)) {
          step = (A * dt).exp();
          dt_prev = dt;
        }
        Phi = step * Phi;
        kappa = std::max(kappa, Phi.norm());
        t_prev = t;
      }
      if (t < tau) continue;
      const double s = t - tau, close = 1e-9 * std::max(1.0, std::abs(t));
      while (j + 1 < res.t.size() && res.t[j] < s - close) ++j;
      if (!(std::abs(res.t[j] - s) <= close) || j >= y.cols()) continue;
      const double d = (res.x.col(k) - y.col(j)).stableNorm();
      const double tol = std::max(kIdentityTolerance, kIdentityRounding * unit * kappa) * y_sup;
      if (!(d <= tol)) {
        t_mismatch = t;
        mismatch = d;
        mismatch_tol = tol;
        break;
      }
    }
  }
  const bool jump = std::isfinite(snap_jump) && !(snap_jump <= kIdentityTolerance * y_sup);
  if (!jump && std::isnan(t_departed) && std::isnan(t_mismatch)) return "";
  const double alpha = Eigen::EigenSolver<Matrix>(A, false).eigenvalues().real().maxCoeff();
  std::ostringstream msg;
  msg.precision(4);
  msg << "plant: the integrated x left the identity x(t) = y(t - tau) of the predictor (q2 = 0): ";
  const char* sep = "";
  if (jump) {
    msg << "||x(t_s + tau-)|| = " << snap_jump << " against max ||y|| = " << y_sup
        << " (tolerance " << kIdentityTolerance << " max ||y||)";
    sep = "; ";
  }
  if (!std::isnan(t_departed)) {
    msg << sep << "||x|| exceeded 2 max ||y|| = " << 2 * y_sup << " first at t = " << t_departed;
    sep = "; ";
  }
  if (!std::isnan(t_mismatch))
    msg << sep << "||x(t) - y(t - tau)|| = " << mismatch << " at t = " << t_mismatch
        << ", above max(" << kIdentityTolerance << ", " << unit
        << " max_{r <= t} ||e^{A r}||_F) max ||y|| = " << mismatch_tol
        << " (what the plant's errors of " << unit << " per step amplified by e^{A r} explain)";
  msg << ". The plant is simulated open-loop from the history of u, with max Re eig(A) = " << alpha;
  if (alpha > 0)
    msg << ": its error grows as e^{" << alpha << " t} (from rounding, 1e-16, the departure takes "
        << "about ln(1e16) / " << alpha << " = " << std::log(1e16) / alpha << " after tau)";
  msg << ": the predictor loop's y and settling time are not affected, the recorded x is not the "
         "plant's state";
  return msg.str();
}


// The identity x(t) = y(t - tau) at the run's last sample whose t - tau is a sample: passed by
// identity_departure's tolerance (max(1e-3, unit kappa) max ||y||), it may still leave the final
// x unresolved where the trajectory has fallen far below max ||y|| (lin and tv, which do not snap
// to x = 0, on open-loop unstable or long-chain plants under long delays): the ten-integrator
// chain's tv at T = 1, tau = T, x(3) = 4.67 ||x0|| against y(2) = 0 (max ||y|| = 4.7e10 ||x0||,
// u ~ 3e12 cancelled by the plant's open-loop propagation). In the audit's cell (tau = T / 4)
// ||x(2.25) - y(2)|| = 4.58 ||x0|| is the feedback loop's integration error carried open-loop, not
// the plant's: 266 / 17 / 4.6 / 0.055 at rtol 1e-10 / 1e-11 / 1e-12 / 1e-13, unchanged with one
// history piece per plant step; x_10(t) = int u, with int |u| = 1.6e12 ||x0||, so u's relative
// error ~rtol is ~1 in x_10 (and eps would be 3.5e-4). Said in the run's message (the status
// and the samples are unchanged) where ||x - y(t - tau)|| > kFinalIdentityRelative ||y(t - tau)||
// + kFinalIdentityAbsolute ||x0||.
constexpr double kFinalIdentityRelative = 1e-6;
constexpr double kFinalIdentityAbsolute = 1e-9;

std::string final_identity_note(double tau, const RunResult& res, const Matrix& y, const Vector& x0) {
  for (Eigen::Index k = res.t.size() - 1; k >= 0 && res.t[k] >= tau; --k) {
    const double s = res.t[k] - tau, close = 1e-9 * std::max(1.0, std::abs(res.t[k]));
    Eigen::Index j = k;
    while (j > 0 && res.t[j] > s + close) --j;
    if (!(std::abs(res.t[j] - s) <= close) || j >= y.cols()) continue;
    const double d = (res.x.col(k) - y.col(j)).stableNorm(), yn = y.col(j).stableNorm();
    if (d <= kFinalIdentityRelative * yn + kFinalIdentityAbsolute * x0.stableNorm()) return "";
    std::ostringstream msg;
    msg.precision(4);
    msg << "x is not resolved at the end: ||x(t) - y(t - tau)|| = " << d << " at t = " << res.t[k]
        << " against ||y(t - tau)|| = " << yn << " (||x0|| = " << x0.stableNorm()
        << "): the plant is simulated open-loop from the history of u and keeps the rounding of "
           "its cancellation; y(t - tau) is the plant's state there (q2 = 0)";
    return msg.str();
  }
  return "";
}

// z' = A z + (B u(t - tau) + q2(t)) / scale with x = scale z: the plant, scaled so that one
// absolute tolerance fits every x0. u(t - tau) comes from the history. The integration runs on
// intervals [t0, t1] between restarts, which correspond to [s0, s1] in the history's time
// (s1 = the breakpoint b when t1 = b + tau): at t >= t1 the left limit u(s1-) is read, at t <= t0
// the right limit u(s0+), and s = t - tau is clamped to [s0, s1], so that the rounding of
// (b + tau) - tau never reads the other side of a jump.
class DelayedSimulator::Plant final : public OdeSystem {
 public:
  Plant(const Matrix& A, const Matrix& B, double tau, const ControlHistory& history,
        const plant::MappedSignal& q2)
      : A_(A), B_(B), tau_(tau), history_(history), q2_(q2), u_(B.cols()), q_(A.rows()) {}
  void start_run(double scale) { scale_ = scale; }
  void set_interval(double t0, double s0, double t1, double s1) {
    t0_ = t0;
    s0_ = s0;
    t1_ = t1;
    s1_ = s1;
  }
  int dimension() const override { return static_cast<int>(A_.rows()); }
  int root_count() const override { return 0; }
  int roots(double, const double*, double*) override { return 0; }
  int rhs(double t, const double* z, double* dz) override {
    const Eigen::Index n = A_.rows();
    try {
      if (t >= t1_) {
        history_.value(s1_, ControlHistory::Side::left, u_);
      } else {
        const double s = t <= t0_ ? s0_ : std::clamp(t - tau_, s0_, s1_);
        history_.value(s, ControlHistory::Side::right, u_);
      }
    } catch (const std::out_of_range&) {
      return -1;  // a bug of the interleaving (the plant outran the history): unrecoverable
    }
    Eigen::Map<const Vector> zv(z, n);
    Eigen::Map<Vector> dv(dz, n);
    dv.noalias() = A_ * zv;
    dv.noalias() += (1.0 / scale_) * (B_ * u_);
    if (!q2_.is_zero()) {
      q2_.value(t, q_);
      dv += (1.0 / scale_) * q_;
    }
    return 0;
  }

 private:
  Matrix A_, B_;
  double tau_, scale_ = 1.0, t0_ = 0, s0_ = 0, t1_ = kInf, s1_ = kInf;
  const ControlHistory& history_;
  const plant::MappedSignal& q2_;
  mutable Vector u_, q_;
};

DelayedSimulator::DelayedSimulator(const ClosedLoopSpec& spec)
    : spec_(with_step_limit(checked(spec))),
      q2_map_(disturbance_map(spec_)),
      history_(spec_.design.B.cols()),
      predictor_(spec_.design.A, spec_.design.B, spec_.delay.tau),
      coordinates_(HomogeneousCoordinates::from_design(spec_.design)),
      norm_(math::Dilation(coordinates_.gains.Gd), coordinates_.gains.PT) {
  feedback_ = std::make_unique<Simulator>(feedback_spec(spec_),
                                          Matrix(predictor_.exp_A_tau() * q2_map_));
  q2_ = plant::MappedSignal(q2_map_, plant::Signal(spec_.disturbance.signal, q2_map_.cols()));
  plant_ = std::make_unique<Plant>(spec_.design.A, spec_.design.B, spec_.delay.tau, history_, q2_);
  integrator_ = std::make_unique<CvodeIntegrator>(
      *plant_, cvode_settings(spec_.integrator, static_cast<int>(spec_.design.A.rows())));
  // x reaches the origin at T + tau (Theorem thm:PT_predictor).
  if (spec_.output.keep_samples)
    sample_times_ = output_sample_times(spec_.output, spec_.design.T + spec_.delay.tau, spec_.horizon);
}

DelayedSimulator::~DelayedSimulator() = default;

void DelayedSimulator::set_stop(StopRequest stop) {
  feedback_->set_stop(stop);
  RunSimulator::set_stop(std::move(stop));
}

// One run's state: the observer of the feedback loop's control, and the plant's integration,
// advanced behind it.
class DelayedSimulator::Run final : public ControlObserver {
 public:
  // The plant's samples are x (x_measured = x: in eq. closedloop_delay_q the noise acts on the
  // predictor) and r; u and y are the feedback loop's (DelayedSimulator::run).
  Run(DelayedSimulator& s, RunResult& res, double scale, double c_norm)
      : s_(s), res_(res), scale_(scale), c_norm_(c_norm), tau_(s.spec_.delay.tau),
        horizon_(s.spec_.horizon), chunk_(s.spec_.delay.tau * kPlantLagFraction),
        n_(s.spec_.design.A.rows()), exact_(s.q2_.is_zero() && s.closed_form_plant_), x_(n_),
        z_(n_), xi_unit_(n_),
        seg_x_(n_), f_(n_), f_dense_(n_), z_dense_(n_), E_(n_, n_),
        recorder_(res, s.sample_times_, SampleRows{n_, 0, false}, SampleStatistics::state,
                  s.spec_.output, s.spec_.horizon) {
    if (s.check_predictor_)
      s.diagnostics_.predicted.resize(n_, static_cast<Eigen::Index>(s.sample_times_.size()));
  }

  // Plant at t = 0.
  void start(const Vector& x0) {
    x_ = x0;
    largest_ = x0.cwiseAbs().maxCoeff();
    largest_each_ = x0.cwiseAbs();
    const Matrix& A = s_.spec_.design.A;
    log_norm_ = -kInf;
    for (Eigen::Index i = 0; i < A.rows(); ++i)
      log_norm_ = std::max(log_norm_, A(i, i) + A.row(i).cwiseAbs().sum() - std::abs(A(i, i)));
    z_ = x0 / scale_;
    s_x_ = -tau_;
    s_.plant_->start_run(scale_);
    if (!exact_) {
      s_.integrator_->reset(0.0, z_);
      ++reinitializations_;
    }
    steps0_ = s_.integrator_->steps();
    rhs0_ = s_.integrator_->rhs_evaluations();
    recorder_.observe_levels(r_of(x0), [](std::size_t) { return 0.0; });
    recorder_.record_state(0.0, x0);
    emit_samples_until(0.0, /*dense=*/false);
  }

  // ControlObserver: append, then let the plant catch up.
  void smooth(double t0, double t1, bool breakpoint, const ControlSource& source) override {
    s_.history_.append_smooth(t0, t1, breakpoint, source);
    after_append();
  }
  void constant(double t0, double t1, bool breakpoint, const Eigen::Ref<const Vector>& u) override {
    s_.history_.append_constant(t0, t1, breakpoint, u);
    after_append();
  }
  void arrived(double t_s) override {
    // With q2 = 0, x(t) = y(t - tau) (proof of Theorem thm:PT_predictor): x = 0 from t_s + tau.
    if (s_.q2_.is_zero() && snap_time_ == kInf) {
      snap_s_ = t_s;
      snap_time_ = t_s + tau_;
    }
  }

  // Advances the plant as far as the history allows (at most to `until`).
  void advance(double until) {
    if (exact_) {
      advance_exact(until);
      return;
    }
    ControlHistory& h = s_.history_;
    CvodeIntegrator& integ = *s_.integrator_;
    until = std::min({until, h.end(), horizon_});
    while (!failed_ && t_x_ < until) {
      double bp_s = kNaN;
      const double bp = next_breakpoint(t_x_, bp_s);
      const bool at_break = bp <= until;
      const double stop = at_break ? bp : until;
      const double stop_s = at_break && std::isfinite(bp_s) ? bp_s : stop - tau_;
      if (stop - t_x_ <= kTooClose * std::max(1.0, std::abs(t_x_))) {
        // Closer than CVODE can step (e.g. tau + a switch found at t ~ 1e-17): the state is
        // taken as it is at t_x (a shift of a few ulps in t), only the restart remains.
        if (!at_break) break;  // wait for more history
        t_prev_ = t_x_ = stop;
      }
      s_.plant_->set_interval(t_x_, s_x_, stop, stop_s);
      while (t_x_ < stop) {
        if (integ.step(stop) == CvodeIntegrator::Outcome::failure) {
          failed_ = true;
          message_ = "plant: " + failure_text(integ, integ.s());
          return;
        }
        const double t_now = integ.s();
        x_ = scale_ * integ.y();
        if (!x_.allFinite()) {
          // Beyond double precision: an open-loop unstable plant (alpha = max Re eig(A) > 0) is
          // integrated here from the history of u alone; nothing feeds its own error back (the
          // predictor loop integrates y by eq. system_y, not from this x), so the error in the
          // unstable mode grows as e^{alpha t} and x leaves x(t) = y(t - tau) once that factor
          // exceeds ~1 / rtol. The cart-pole at T = 100, tau = 25 (alpha = 4.65): x(t) = y(t - tau)
          // to 1e-9 at t = 25.1, departed by t ~ 30 (ln(1e12) / 4.65 = 5.9), overflowed at t = 157
          // (lin and tv, which never snap to x = 0). A limit of this open-loop integration of the
          // plant, not of the closed loop (y stays finite): solver_failure, with that said.
          fail_beyond_double(t_now, scale_);
          return;
        }
        emit_samples_until(t_now, true);
        recorder_.record_state(t_now, x_);
        track_epsilons(t_prev_, t_now);
        t_prev_ = t_x_ = t_now;
        if (integ.steps() - steps0_ > s_.spec_.integrator.max_steps) {
          failed_ = true;
          message_ = "plant: " + step_limit_text(s_.spec_.integrator.max_steps, t_now);
          return;
        }
        if (stopped()) return;
        // The scale follows the trajectory at every step, not only at the ends of intervals: after
        // the feedback loop's arrival the history is one constant piece to the horizon, and the
        // plant's last interval runs from there to the snap at t_s + tau in one go (the chain at
        // T = 100, tau = 25: [9.5, 34.5] at scale 1 while ||x||_inf reached 166).
        if (x_.cwiseAbs().maxCoeff() > kPlantScaleGrowth * scale_) break;
      }
      const bool reached = t_x_ >= stop;
      const double size = x_.cwiseAbs().maxCoeff();
      const bool rescale = size > kPlantScaleGrowth * scale_ && t_x_ < horizon_;
      if (rescale) {  // kPlantScaleGrowth
        scale_ = size;
        s_.plant_->start_run(scale_);
      }
      if (at_break && reached && stop < horizon_) {
        // A known discontinuity of u(t - tau) or q2: restart the multistep method there.
        if (stop == snap_time_) {
          s_.diagnostics_.snap_jump = x_.stableNorm();
          x_.setZero();
          recorder_.record_state(stop, x_);
          track_epsilons(stop, stop);
        }
        z_ = x_ / scale_;
        integ.reset(stop, z_);
        ++reinitializations_;
        s_x_ = stop_s;
      } else {
        if (rescale) {
          z_ = x_ / scale_;
          integ.reset(t_x_, z_);
          ++reinitializations_;
        }
        s_x_ = t_x_ - tau_;
      }
      // Pieces before t - tau are no longer needed (s_x: the restart's side of a breakpoint that
      // t - tau may have passed by rounding).
      h.drop_before(std::min(t_x_ - tau_, s_x_));
    }
  }

  // q2 = 0: the plant propagated by the closed form of its solution (Predictor::fit and
  // response, predictor.hpp): over a step [s0, s1] of the history's time (t = s + tau),
  //     x(s1 + tau) = e^{A (s1 - s0)} x(s0 + tau) + int_{s0}^{s1} e^{A (s1 - s)} B u(s) ds,
  // exact (to rounding) for the polynomial or constant u of one piece, so no step size follows
  // A's spectrum (the stiff plant, eigenvalue -1000, fxt at T = 100: CVODE's BDF stopped at the
  // step limit, ~323,000 steps needed). A step may span several smooth pieces between two
  // breakpoints of u when one interpolant of the history's degree reproduces u on them to rtol
  // (fit()'s check at the midpoints between its nodes and at both ends): the pieces are
  // consecutive steps of the feedback loop, far shorter than the plant's own time scales. The
  // number of pieces tried doubles after an accepted step and halves after a rejected one.
  // The merge's deviation is held both in the norm of x and per component of B u against
  // rtol max_t |x_i|: the norm alone let the small components take errors
  // far above their own size. The ten-integrator chain at T = 100 (tau = 25, x0 = e_1): |x_1| ~ 1
  // while |x_10| <~ 1e-6, so rtol ||x||_inf allowed B u a deviation ~1e-5 of |u| per merged step,
  // which e^{A r} (r^9 / 9!, 1.4e15 at r = 200) carries into x_1: ||x(225) - y(200)|| was
  // 7.6e-3 (lin) / 3.6e-2 (tv) max ||y||. Against lin's closed form y(t) = e^{(A + B K) t} y0
  // (50 digits) the feedback loop's y was right to 1.9e-12 max ||y|| and the whole error was the
  // plant's; with one piece per step it fell to 5.6e-5, what the feedback loop's own u error
  // (u - K y_exact at the samples, propagated open-loop: 5.3e-5) explains, and so it does with the
  // componentwise test (lin 5.6e-5, tv 1.9e-4; 6,899 / 45,475 steps against 6,690 / 44,631).
  // The alternative of holding the deviation to rtol |u| cost 1.6x to 5x the steps over the
  // library's delay audit for no change elsewhere; the componentwise test costs at most 4 % more
  // steps in any other cell of that audit but the stiff plant's lin at T = 100 (11,782 -> 12,875,
  // x unchanged to 1e-13), no settling time changed, and on the random plants (--random-plants 20
  // --seed 2) the lin cells' final x now matches what the feedback loop's u error predicts
  // (rand10_chain 4.74 against 4.77; before 0.78, the merge's error cancelling part of it).
  // Samples and epsilon-crossings inside a step come from the same formula over [s0, t - tau].
  void advance_exact(double until) {
    ControlHistory& h = s_.history_;
    until = std::min({until, h.end(), horizon_});
    const double s_until = until - tau_;
    const double rtol = s_.spec_.integrator.rtol;
    while (!failed_ && s_x_ < s_until) {
      const std::size_t k = h.piece_at(s_x_, ControlHistory::Side::right);
      const bool constant = h.piece_constant(k);
      // The last piece a step from s_x may reach: up to the next breakpoint, or s_until, and at
      // most span_ pieces on (the step tries no more: scanning on to the breakpoint cost a pass
      // over the history per step, 24 % of the chain's tv run at T = 100 once steps were short).
      std::size_t last = k;
      if (!constant)
        while (last + 1 < h.size() && last + 1 < k + span_ && h.piece_begin(last + 1) < s_until &&
               !h.piece_breakpoint(last + 1) && !h.piece_constant(last + 1))
          ++last;
      std::size_t span = std::min<std::size_t>(span_, last - k + 1);
      const int degree = constant ? 0 : h.degree();
      seg_s0_ = s_x_;
      for (;;) {
        seg_s1_ = std::min(h.piece_end(k + span - 1), s_until);
        const double deviation =
            s_.predictor_.fit(h, seg_s0_, seg_s1_, degree, seg_g_, &deviations_);
        // The state's error from the interpolant's: <= len deviation sup ||e^{A r}||_inf, with
        // ||e^{A r}||_inf <= e^{mu r} (mu the logarithmic norm), against the CVODE plant's local
        // tolerance rtol ||x|| + atol (its largest state), and per component of B u against
        // rtol max_t |x_i| (advance_exact's comment).
        const double len = seg_s1_ - seg_s0_;
        const double tol = rtol * x_.cwiseAbs().maxCoeff() + s_.spec_.integrator.atol * largest_;
        const double growth = len * std::exp(std::max(log_norm_, 0.0) * len);
        if (span == 1 ||
            (growth * deviation <= tol &&
             (growth * deviations_.array() <= rtol * largest_each_.array()).all()))
          break;
        span = (span + 1) / 2;
      }
      const bool whole = span == std::min<std::size_t>(span_, last - k + 1);  // none rejected
      span_ = whole ? std::min<std::size_t>(2 * span_, std::size_t{1} << 20) : span;
      seg_x_ = x_;
      const double t1 = seg_s1_ == s_until ? until : seg_s1_ + tau_;
      s_.predictor_.response(seg_s1_ - seg_s0_, seg_g_, E_, f_);
      x_.noalias() = E_ * seg_x_;
      x_ += f_;
      ++exact_steps_;
      if (!x_.allFinite()) {
        // The finite samples inside the step are kept; x left double precision by the first
        // sample that is not (or by the step's end).
        const double t_bad = emit_samples_until(t1, true);
        fail_beyond_double(std::isnan(t_bad) ? t1 : t_bad, largest_);
        return;
      }
      largest_ = std::max(largest_, x_.cwiseAbs().maxCoeff());
      largest_each_ = largest_each_.cwiseMax(x_.cwiseAbs());
      emit_samples_until(t1, true);
      recorder_.record_state(t1, x_);
      track_epsilons(t_prev_, t1);
      t_prev_ = t_x_ = t1;
      s_x_ = seg_s1_;
      if (seg_s1_ == snap_s_) {  // x(t_s + tau) = y(t_s) = 0: the identity takes over
        s_.diagnostics_.snap_jump = x_.stableNorm();
        x_.setZero();
        t_prev_ = t_x_ = snap_time_;
        recorder_.record_state(t_x_, x_);
        track_epsilons(t_x_, t_x_);
      }
      if (exact_steps_ > s_.spec_.integrator.max_steps) {
        failed_ = true;
        message_ = "plant: " + step_limit_text(s_.spec_.integrator.max_steps, t_x_);
        return;
      }
      if (stopped()) return;
      h.drop_before(s_x_);
    }
  }

  // x(t) within the plant's last step: CVODE's dense output, or (exact) the closed form over
  // [s0, t - tau] with the step's interpolant restricted there (re-fitted at its own nodes).
  void state_at(double t, Vector& out) {
    if (exact_) {
      const double s = std::clamp(t - tau_, seg_s0_, seg_s1_);
      const Eigen::Index d = seg_g_.cols() - 1;
      // sigma' in [-1, 1] on [s0, s] is sigma = -1 + theta (sigma' + 1) on [s0, s1].
      const double theta = (s - seg_s0_) / (seg_s1_ - seg_s0_);
      dense_g_.resize(seg_g_.rows(), d + 1);
      // Composition with the affine map, by Horner on the coefficient columns: the polynomial
      // in sigma' is sum_j g_j (theta sigma' + theta - 1)^j.
      Matrix acc = Matrix::Zero(seg_g_.rows(), d + 1);
      for (Eigen::Index j = d; j >= 0; --j) {
        // acc <- acc * (theta sigma' + (theta - 1)) + g_j
        Matrix next = Matrix::Zero(seg_g_.rows(), d + 1);
        for (Eigen::Index i = 0; i <= d; ++i) {
          next.col(i) += (theta - 1.0) * acc.col(i);
          if (i + 1 <= d) next.col(i + 1) += theta * acc.col(i);
        }
        next.col(0) += seg_g_.col(j);
        acc = next;
      }
      dense_g_ = acc;
      s_.predictor_.response(s - seg_s0_, dense_g_, E_dense_, f_dense_);
      out.noalias() = E_dense_ * seg_x_;
      out += f_dense_;
      return;
    }
    s_.integrator_->dense(t, z_dense_);
    out = scale_ * z_dense_;
  }

  // A stop requested (RunSimulator::set_stop), polled after every plant step: the run ends at t_x.
  bool stopped() {
    if (!s_.stop_requested()) return false;
    failed_ = interrupted_ = true;
    message_ = interrupted_text(t_x_);
    return true;
  }

  // x left double precision at t_now (largest finite ||x||_inf before: `largest`).
  void fail_beyond_double(double t_now, double largest) {
    failed_ = true;
    const double alpha =
        Eigen::EigenSolver<Matrix>(s_.spec_.design.A, false).eigenvalues().real().maxCoeff();
    std::ostringstream msg;
    msg.precision(4);
    msg << "plant: the state x left double precision at t = " << t_now
        << " (largest finite ||x||_inf before: " << largest << "): the plant is integrated "
           "open-loop from the history of u, and with max Re eig(A) = " << alpha
        << " its " << (exact_ ? "rounding" : "integration") << " error grows as e^{" << alpha
        << " t}, so x departs from x(t) = y(t - tau) (the predictor loop's state) about ln(1/"
        << (exact_ ? "eps" : "rtol") << ") / " << alpha << " = "
        << std::log(1.0 / (exact_ ? kEps : s_.spec_.integrator.rtol)) / alpha
        << " after tau: a limit of the plant's open-loop simulation, not of the closed loop";
    message_ = msg.str();
  }

  // The plant up to the horizon (or the end of the history), then the recorder's end of the run;
  // at most `feedback_samples` samples are kept (those of the feedback loop's u and y). After a
  // stop request (the predictor loop `interrupted`) the plant stays where it is: a last step to
  // the history's end would not be the uninterrupted run's step (the interpolant of u over a
  // longer stretch), so its samples would not be that run's.
  void finish(Eigen::Index feedback_samples, bool interrupted) {
    if (interrupted && !failed_) {
      failed_ = interrupted_ = true;
      message_ = interrupted_text(t_x_);
    }
    advance(horizon_);
    if (!failed_ && t_x_ < horizon_) {
      // The history ended before the horizon (the feedback loop failed): what was computed stays.
      failed_ = true;
      if (message_.empty()) message_ = "plant: stopped at t = " + std::to_string(t_x_);
    }
    if (failed_)  // DelayedSimulator::run says which
      res_.status = interrupted_ ? RunStatus::interrupted : RunStatus::solver_failure;
    recorder_.finish(r_of(x_), feedback_samples);
    if (s_.check_predictor_) s_.diagnostics_.predicted.conservativeResize(n_, recorder_.samples());
  }

  bool failed() const { return failed_; }
  bool interrupted() const { return interrupted_; }
  double time() const { return t_x_; }  // the plant's time reached
  const std::string& message() const { return message_; }
  long steps() const { return exact_ ? exact_steps_ : s_.integrator_->steps() - steps0_; }
  long rhs_evaluations() const {
    return exact_ ? 0 : s_.integrator_->rhs_evaluations() - rhs0_;
  }
  long reinitializations() const { return reinitializations_; }

 private:
  void after_append() {
    ControlHistory& h = s_.history_;
    auto& d = s_.diagnostics_;
    d.max_history_pieces = std::max(d.max_history_pieces, h.size());
    d.max_history_capacity = std::max(d.max_history_capacity, h.capacity());
    if (h.end() >= t_x_ + chunk_) advance(h.end());
  }

  // The next time after t where the plant's input or disturbance may jump: a breakpoint b of the
  // history plus tau (b in `b_s`, NaN otherwise), a jump of q2, or the horizon.
  double next_breakpoint(double t, double& b_s) const {
    double s = t - tau_, hb = kInf;
    for (;;) {
      hb = s_.history_.next_breakpoint(s);
      if (!std::isfinite(hb) || hb + tau_ > t) break;
      s = hb;  // hb + tau rounds to t or below: already passed
    }
    const double other = std::min(s_.q2_.next_breakpoint(t), horizon_);
    if (hb + tau_ <= other) {
      b_s = hb;
      return hb + tau_;
    }
    b_s = kNaN;
    return other;
  }

  // r = ||x/c||_d (in xi), warm-started at the previous value (consecutive calls are nearby
  // points).
  double r_of(const Vector& x) {
    if (x.isZero(0.0)) return 0.0;
    xi_unit_.noalias() = s_.coordinates_.Phi_inv * x;
    xi_unit_ /= c_norm_;
    const auto nr = s_.norm_.evaluate(xi_unit_, last_log_r_);
    if (std::isfinite(nr.log_value)) last_log_r_ = nr.log_value;
    return nr.value;
  }

  // Epsilon-crossings of r between the step ends t0 and t1 (bisection on the dense output).
  void track_epsilons(double t0, double t1) {
    recorder_.observe_levels(r_of(x_), [&](std::size_t j) {
      const double eps = res_.epsilons[j];
      double lo = t0, hi = t1;
      if (t1 > t0) {
        Vector xm(n_);
        for (int it = 0; it < 60 && hi - lo > 4 * kEps * std::max(1.0, hi); ++it) {
          const double mid = 0.5 * (lo + hi);
          state_at(mid, xm);
          (r_of(xm) > eps ? lo : hi) = mid;
        }
      }
      return hi;
    });
  }

  // Samples with t_k <= t_now: from the dense output of the plant's last step (dense), or the
  // current state (t_now = 0).
  // Returns the first t_k at which x is not finite (not emitted; NaN if none).
  double emit_samples_until(double t_now, bool dense) {
    while (recorder_.sample_due(t_now)) {
      const double tk = recorder_.next_sample_time();
      Vector xk = x_;
      if (dense && tk < t_now) state_at(tk, xk);
      if (!xk.allFinite()) return tk;
      if (s_.check_predictor_) {
        // The history covers [t_k - tau, t_k] (the plant never passes its end).
        const ControlHistory& h = s_.history_;
        s_.diagnostics_.predicted.col(recorder_.samples()) =
            tk <= h.end() ? s_.predictor_.apply(xk, h, tk) : Vector::Constant(n_, kNaN);
      }
      recorder_.emit(xk, xk, no_control_, r_of(xk));
    }
    return kNaN;
  }

  DelayedSimulator& s_;
  RunResult& res_;
  double scale_, c_norm_, tau_, horizon_, chunk_;
  Eigen::Index n_;
  bool exact_;  // q2 = 0: exact propagation per piece (advance_exact), else CVODE
  Vector x_, z_, xi_unit_;
  // The exact propagation's last step: over [seg_s0_, seg_s1_] from seg_x_.
  std::size_t span_ = 1;  // pieces the next exact step tries
  double seg_s0_ = 0, seg_s1_ = 0, snap_s_ = kNaN;
  Matrix seg_g_, dense_g_;  // the step's interpolant of B u (Predictor::fit), its restriction
  Vector seg_x_, f_, f_dense_, z_dense_;
  Matrix E_, E_dense_;
  long exact_steps_ = 0;
  double largest_ = 0, log_norm_ = 0;  // max ||x||_inf so far; mu_inf(A) = max_i a_ii + sum_j!=i |a_ij|
  // max_t |x_i(t)| so far per component; the last fit's deviation per component of B u.
  Vector largest_each_, deviations_;
  const Vector no_control_;  // the plant's samples hold no u (SampleRows::m = 0)
  RunRecorder recorder_;
  double t_x_ = 0, s_x_ = 0, t_prev_ = 0, snap_time_ = kInf, last_log_r_ = kNaN;
  bool failed_ = false, interrupted_ = false;  // interrupted_: failed_ by a stop request
  std::string message_;
  long steps0_ = 0, rhs0_ = 0, reinitializations_ = 0;
};

RunResult DelayedSimulator::run(const Vector& x0, std::uint64_t seed) {
  const Eigen::Index n = spec_.design.A.rows(), m = spec_.design.B.cols();
  math::require_shape(x0, n, 1, "x0");
  math::require_finite(x0, "x0");
  const DelaySettings& d = spec_.delay;
  diagnostics_ = Diagnostics{};

  // phi on [-tau, 0) (eq. initial_condition), then the feedback's u from 0 (a breakpoint).
  history_.clear();
  double max_phi = 0;
  switch (d.initial_control) {
    case InitialControlKind::zero:
      history_.append_constant(-d.tau, 0.0, false, Vector::Zero(m));
      break;
    case InitialControlKind::constant:
      history_.append_constant(-d.tau, 0.0, false, d.phi_value);
      max_phi = d.phi_value.cwiseAbs().maxCoeff();
      break;
    case InitialControlKind::samples:
      for (std::size_t j = 0; j < d.phi_times.size(); ++j) {
        const double b = j + 1 < d.phi_times.size() ? d.phi_times[j + 1] : 0.0;
        const auto col = d.phi_values.col(static_cast<Eigen::Index>(j));
        history_.append_constant(d.phi_times[j], b, j > 0, col);
        max_phi = std::max(max_phi, col.cwiseAbs().maxCoeff());
      }
      break;
  }
  const bool phi_zero = max_phi == 0.0;

  // y0 = e^{A tau} x0 + int_{-tau}^0 e^{-A theta} B phi(theta) dtheta (exact for held phi).
  const Vector free_part = predictor_.exp_A_tau() * x0;
  const Vector phi_part = predictor_.integral(history_, -d.tau, 0.0);
  Vector y0 = free_part + phi_part;
  if (y0.norm() <= 16 * kEps * (free_part.norm() + phi_part.norm())) y0.setZero();
  diagnostics_.y0 = y0;

  // The run's disturbance, seeded as the feedback loop seeds its own (the same gamma(t)).
  q2_ = run_signal(q2_map_, spec_.disturbance.signal, seed, SeedStream::disturbance, spec_.horizon);

  const double nx0 = pt_norm(coordinates_, x0), ny0 = pt_norm(coordinates_, y0);
  const double c_norm = nx0 > 0 ? nx0 : (ny0 > 0 ? ny0 : 1.0);
  // The plant's scale starts at ||x0||_inf and follows the trajectory (kPlantScaleGrowth); y0 only
  // for x0 = 0 (phi != 0). Not max(||x0||, ||y0||): y0 = e^{A tau} x0 + ... is the state at tau,
  // and for an unstable plant it is far above x0 (the cart-pole, tau = 25: ||y0|| = 1.3e50 against
  // ||x0|| = 0.2), so that z = x / scale ~ 1e-51 met the absolute tolerance with any step: the
  // plant took h = 1.13 at order 1 and x(tau) came out 4.8e12 instead of e^{A tau} x0 = 1.3e50.
  const double nx0_inf = x0.cwiseAbs().maxCoeff(), ny0_inf = y0.cwiseAbs().maxCoeff();
  const double scale = nx0_inf > 0 ? nx0_inf : (ny0_inf > 0 ? ny0_inf : 1.0);

  RunResult res;
  Run run(*this, res, scale, c_norm);
  run.start(x0);
  RunResult fb;
  try {
    fb = feedback_->run(y0, seed, &run);
  } catch (const math::InputError& e) {
    if (y0.isZero(0.0))
      throw math::InputError(
          "x0: the initial predictor y0 = e^{A tau} x0 + int e^{-A theta} B phi is zero; with a "
          "disturbance or noise this is not supported (the feedback loop is scaled by ||y0||)");
    throw;
  }
  run.finish(fb.t.size(), fb.status == RunStatus::interrupted);

  // Samples: x and r from the plant, y and u from the feedback loop (same grid).
  const Eigen::Index K = res.t.size();
  res.y = fb.x.leftCols(K);
  res.u = fb.u.leftCols(K);
  if (check_predictor_ && K > 0)
    diagnostics_.max_predictor_mismatch = (diagnostics_.predicted - res.y).colwise().norm().maxCoeff();

  res.max_abs_u = std::max(fb.max_abs_u, max_phi);
  res.steps = fb.steps + run.steps();
  res.rhs_evaluations = fb.rhs_evaluations + run.rhs_evaluations();
  res.events = fb.events;
  res.reinitializations = fb.reinitializations + run.reinitializations();

  // Stopped on request (the plant or the predictor loop, which share the StopRequest): the
  // plant's samples up to its time (it lags the loop by up to kPlantLagFraction tau).
  if (fb.status == RunStatus::interrupted || run.interrupted()) {
    res.status = RunStatus::interrupted;
    res.message = interrupted_text(run.time());
    return res;
  }
  if (fb.status == RunStatus::solver_failure || fb.status == RunStatus::event_limit) {
    res.status = fb.status;
    res.message = "predictor loop: " + fb.message;
    return res;
  }
  if (run.failed()) {
    res.status = RunStatus::solver_failure;
    res.message = run.message();
    return res;
  }
  if (!q2_.is_zero()) {
    res.status = RunStatus::not_settled;
    res.message = "q2 != 0: x(t) = y(t - tau) + int_{t-tau}^t e^{A(t-s)} q2(s) ds is not held at 0";
    if (!fb.message.empty()) res.message += "; predictor loop: " + fb.message;
    return res;
  }
  // q2 = 0: x(t) = y(t - tau) for t >= tau.
  const std::string departure =
      identity_departure(spec_.design.A, d.tau, res, res.y, x0, y0, diagnostics_.snap_jump,
                         closed_form_plant_ ? kEps : spec_.integrator.rtol);
  if (!departure.empty()) {
    res.status = RunStatus::solver_failure;
    res.message = departure;
    if (fb.status == RunStatus::settled) {
      std::ostringstream ts;
      ts.precision(15);
      ts << " (the predictor loop settled at t_s = " << fb.settling_time << ", t_s + tau = "
         << fb.settling_time + d.tau << ")";
      res.message += ts.str();
    }
    return res;
  }
  const std::string unresolved = final_identity_note(d.tau, res, res.y, x0);
  for (double t : fb.arrival_times)
    if (t + d.tau <= spec_.horizon) res.arrival_times.push_back(t + d.tau);
  for (double t : fb.exit_times)
    if (t + d.tau <= spec_.horizon) res.exit_times.push_back(t + d.tau);
  res.message = fb.message;
  if (!unresolved.empty()) res.message += (res.message.empty() ? "" : "; ") + unresolved;
  if (fb.status == RunStatus::settled) {
    const double ts = (fb.settling_time == 0.0 && x0.isZero(0.0) && phi_zero) ? 0.0
                                                                            : fb.settling_time + d.tau;
    if (ts <= spec_.horizon) {
      res.status = RunStatus::settled;
      res.settling_time = ts;
      res.settling_time_error_bound = fb.settling_time_error_bound;
      return res;
    }
  }
  res.status = RunStatus::not_settled;
  return res;
}

}  // namespace ptsim::simulation
