#include "control/sampled_feedback.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "math/constants.hpp"
#include "math/zero_order_hold.hpp"

namespace ptsim::control {
namespace {

class ExplicitHold final : public SampledFeedback {
 public:
  explicit ExplicitHold(std::unique_ptr<Controller> law) : law_(std::move(law)) {}
  SampledFeedbackWorkspace make_workspace() const override {
    SampledFeedbackWorkspace ws;
    ws.law = law_->make_workspace();
    return ws;
  }
  void reset(const Eigen::Ref<const Vector>& x0, SampledFeedbackWorkspace& ws) const override {
    law_->reset(x0, ws.law);
  }
  void control(long /*k*/, double t_k, const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> u,
               SampledFeedbackWorkspace& ws) const override {
    law_->control(t_k, x, u, ws.law);
    ws.normalized_norm = ws.law.normalized_norm;
  }
  int horizon_samples() const override { return 1; }
  int landing_samples() const override { return 0; }

 private:
  std::unique_ptr<Controller> law_;
};

class ConsistentDiscretization final : public SampledFeedback {
 public:
  // A state within this multiple of S = max(||x_hat_0||, max ||x_k|| over the landing samples)
  // of the origin after k_land is the rounding residue of the landing, which cancels states of
  // size S (measured <= 4.6e-16 S on the oscillator, a triple integrator, a cart-pole and a
  // random n = 4 pair), not a deviation caused by noise or a disturbance.
  static constexpr double kRoundingLevel = 1e-13;
  // The Riccati recursion of the residue correction (residue_gain): stop at this relative change
  // of P (it converges geometrically, at the closed loop's slowest rate per iteration), at most
  // this many iterations (a bound; measured 420 to 2500 iterations at h = 0.01 on the tested plants).
  static constexpr double kRiccatiTolerance = 1e-12;
  static constexpr int kRiccatiMaxIterations = 100000;
  // ||x_0/c||_d = 1 up to the norm's solver tolerance (HomogeneousNorm, 1e-14 relative): above
  // 1 + this, the state is in the linear region of ct and fxt.
  static constexpr double kUnitSphereTolerance = 1e-12;

  ConsistentDiscretization(std::unique_ptr<Controller> law, const FeedbackGains& gains,
                           const Matrix& A, const Matrix& B, double h, int landing_samples)
      : law_(std::move(law)), flow_(A, B, gains), h_(h), T_(gains.T), kind_(law_->kind()) {
    const auto zoh = math::zero_order_hold(A, B, h);
    const Eigen::Index n = A.rows(), m = B.cols();
    k_land_ = static_cast<long>(std::ceil(gains.T / h - 1e-9));
    // R_j = [Ad^{j-1} Bd, ..., Bd] and Ad^j for j = 1, 2, ...: the gains G_j (the first m rows
    // of R_j^+, the only ones applied) for j up to max(nn, L).
    Matrix Ad_pow = Matrix::Identity(n, n);
    Matrix R(n, 0);
    for (long j = 1; nn_ == 0 || j <= L_; ++j) {
      Matrix next(n, m * j);
      next.leftCols(m) = Ad_pow * zoh.Bd;  // Ad^{j-1} Bd multiplies u_k
      if (j > 1) next.rightCols(m * (j - 1)) = R;
      R = next;
      Ad_pow = zoh.Ad * Ad_pow;
      Eigen::CompleteOrthogonalDecomposition<Matrix> cod(R);
      cod.setThreshold(1e-10);
      Ad_pow_.push_back(Ad_pow);
      G_.push_back(cod.pseudoInverse().topRows(m));
      if (nn_ == 0 && cod.rank() == n) {
        nn_ = static_cast<int>(j);
        L_ = landing_samples == 0 ? nn_ : landing_samples;
        check_landing_samples(landing_samples);
      }
      if (nn_ == 0 && j == n) break;  // not reachable
    }
    if (nn_ == 0) throw math::InputError(unreachable_message(A, zoh.Ad, R, h));
    origin_gain_ = residue_gain(zoh.Ad, zoh.Bd);
  }

  SampledFeedbackWorkspace make_workspace() const override {
    SampledFeedbackWorkspace ws;
    ws.law = law_->make_workspace();
    const Eigen::Index n = origin_gain_.cols(), m = origin_gain_.rows();
    ws.target.resize(n);
    ws.rhs.resize(n);
    ws.u_law.resize(m);
    return ws;
  }

  void reset(const Eigen::Ref<const Vector>& x0, SampledFeedbackWorkspace& ws) const override {
    law_->reset(x0, ws.law);
    ws.U0 = law_->filippov_set(ws.law);
    ws.normalized_norm = kNaN;
    ws.landing_scale = x0.norm();
  }

  int horizon_samples() const override { return nn_; }
  int landing_samples() const override { return L_; }

  void control(long k, double t_k, const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> u,
               SampledFeedbackWorkspace& ws) const override {
    const double rho_prev = ws.normalized_norm;
    ws.normalized_norm = kNaN;
    if (k < k_land_) {
      // rho = ||x/c||_d from the law itself (its reference c and norm). Warm start: on the
      // homogeneous flow ||x/c||_d decreases by exactly h/T per sample (proof of Theorem
      // thm:PT_hom_control: d/dt ||x/||x0|| ||_d = -1/T), so ln(rho_{k-1} - h/T) is off by the
      // scheme's tracking error only, which saves Newton iterations; it changes the result in
      // the last bits only.
      const bool homogeneous = kind_ == ControllerKind::pt || rho_prev < 1.0;
      if (homogeneous && rho_prev - h_ / T_ > 0)
        ws.law.warm_start_log = std::log(rho_prev - h_ / T_);
      law_->control(t_k, x, ws.u_law, ws.law);
      ws.normalized_norm = ws.law.normalized_norm;
    }
    const double rho = ws.normalized_norm;
    const bool at_origin = k >= k_land_ || !(rho > 0);  // rho NaN: reference c = 0 (x0 = 0)
    if (at_origin) {
      if (x.norm() <= kRoundingLevel * ws.landing_scale) {
        u.noalias() = origin_gain_.lazyProduct(x);
      } else {
        solve(nn_, x, nullptr, u, ws.rhs);
      }
      ws.U0.closest_point(u, u);
      return;
    }
    if (k >= k_land_ - L_) {  // landing: reach the origin exactly at k_land
      ws.landing_scale = std::max(ws.landing_scale, x.norm());
      solve(static_cast<int>(k_land_ - k), x, nullptr, u, ws.rhs);
      return;
    }
    const bool linear_region = kind_ != ControllerKind::pt && rho > 1.0 + kUnitSphereTolerance;
    if (linear_region) {
      flow_.advance_linear(x, nn_ * h_, ws.target);
    } else {
      flow_.advance(x, rho, nn_ * h_, ws.target);
    }
    solve(nn_, x, &ws.target, u, ws.rhs);
  }

 private:
  void check_landing_samples(int L) const {
    if (L == 0) return;
    const long upper = std::min<long>(k_land_, kMaxLandingSamples);
    if (L < nn_ || L > upper)
      throw math::InputError(
          "sampling.landing_samples: expected an integer L in [nn, min(ceil(T/h), " +
          std::to_string(kMaxLandingSamples) + ")] = [" + std::to_string(nn_) + ", " +
          std::to_string(upper) + "], got " + std::to_string(L) + " (nn = " +
          std::to_string(nn_) + ": the samples the sampled pair needs to reach the origin " +
          "from every state; ceil(T/h) = " + std::to_string(k_land_) +
          ": the landing starts at or after t = 0)");
  }

  // Why the n-step reachability matrix R_n of the sampled pair failed the rank test. A pair that
  // is reachable in continuous time loses reachability by sampling exactly when two eigenvalues
  // of A with equal real parts differ by a nonzero multiple of 2 pi i / h (the pathological
  // periods, Kalman-Ho-Narendra); otherwise R_n has rank n in exact arithmetic and failed the
  // test by its conditioning only: sigma_min / sigma_max below the threshold 1e-10 (a chain of
  // ten integrators at h = T/100: 8.6e-12 in the design's coordinates, 1e-18 in x, where its rows
  // scale as h^i / i!), or Ad beyond double
  // precision (an unstable mode growing by e^{70} per sample). The two need different remedies,
  // so the message says which it is, with the numbers.
  static std::string unreachable_message(const Matrix& A, const Matrix& Ad, const Matrix& R,
                                         double h) {
    std::ostringstream msg;
    msg.precision(3);
    msg << "sampling.period: the sampled pair (e^{Ah}, Bd) is not reachable in n = " << A.rows()
        << " samples for h = " << h << ": ";
    const Eigen::VectorXcd lambda = Eigen::EigenSolver<Matrix>(A, false).eigenvalues();
    const double scale = std::max(1.0, lambda.cwiseAbs().maxCoeff());
    for (Eigen::Index i = 0; i < lambda.size(); ++i)
      for (Eigen::Index j = 0; j < lambda.size(); ++j) {
        const double turns = (lambda[i].imag() - lambda[j].imag()) * h / (2.0 * math::kPi);
        const double k = std::round(turns);
        if (k >= 1 && std::abs(turns - k) <= 1e-9 * std::max(1.0, k) &&
            std::abs(lambda[i].real() - lambda[j].real()) <= 1e-12 * scale) {
          msg << "the eigenvalues " << lambda[i].real() << " + " << lambda[i].imag() << "i and "
              << lambda[j].real() << " + " << lambda[j].imag() << "i of A differ by " << k << " times 2 pi i / h (a pathological sampling period, "
              << "where sampling loses reachability): choose another h";
          return msg.str();
        }
      }
    msg << "it is reachable in exact arithmetic (no two eigenvalues of A differ by a multiple of "
           "2 pi i / h) but not numerically: ";
    if (!Ad.allFinite() || !R.allFinite()) {
      msg << "e^{Ah} overflows double precision";
    } else {
      const Eigen::VectorXd sv = Eigen::JacobiSVD<Matrix>(R).singularValues();
      msg << "||e^{Ah}|| = " << Ad.norm() << ", and the smallest singular value of the n-step "
          << "reachability matrix is " << (sv[0] > 0 ? sv[sv.size() - 1] / sv[0] : 0.0)
          << " times its largest (the consistent scheme needs 1e-10; its landing inputs grow as "
             "the inverse)";
    }
    msg << ": choose another h (on chains of integrators a longer h, on fast unstable modes a "
           "shorter one) or the explicit scheme";
    return msg.str();
  }

  // The gain -F of the state-weighted optimal regulator without input weight,
  //     min sum_k ||x_k||^2,  F = (Bd^T P Bd)^{-1} Bd^T P Ad,
  //     P = I + Ad^T P Ad - Ad^T P Bd (Bd^T P Bd)^{-1} Bd^T P Ad  (discrete Riccati equation),
  // by the Riccati recursion from P = I (the optimal cost of ever longer horizons, increasing
  // and bounded for a reachable pair) until it stops changing. Why this correction of the
  // rounding residue: it returns the state to the origin with the least sum of squared state
  // norms, so it cannot swing the residue through large states, as the dead-beat (J = nn samples,
  // states ~h^{1-n} times the residue) and the long-horizon minimum-energy control do (measured:
  // 1.3e-14 -> 1.4e-8 ||x0|| in five samples and 1.3e-14 -> 1.2e-13 ||x0|| in three on a random
  // n = 4 pair, h = 0.01); the
  // input is unweighted because, applied to a residue ~1e-16 ||x0||, it is negligible anyway.
  static Matrix residue_gain(const Matrix& Ad, const Matrix& Bd) {
    const Eigen::Index n = Ad.rows();
    Matrix P = Matrix::Identity(n, n), F;
    for (int i = 0; i < kRiccatiMaxIterations; ++i) {
      const Matrix PB = P * Bd;
      F = (Bd.transpose() * PB).ldlt().solve(PB.transpose() * Ad);
      Matrix next = Matrix::Identity(n, n) + Ad.transpose() * P * Ad -
                    (PB.transpose() * Ad).transpose() * F;
      next = (0.5 * (next + next.transpose())).eval();  // symmetric to rounding
      const double change = (next - P).norm() / next.norm();
      P = next;
      if (change <= kRiccatiTolerance) break;
    }
    const Matrix PB = P * Bd;
    return -(Bd.transpose() * PB).ldlt().solve(PB.transpose() * Ad);
  }

  // u = G_j (target - Ad^j x), target = 0 if null: the first input of the least-norm plan.
  // Coefficient-wise (lazy) products: the matrices are n x n and m x n with n small, where
  // Eigen's blocked matrix-vector kernel costs more than the arithmetic; no temporaries.
  void solve(int j, const Eigen::Ref<const Vector>& x, const Vector* target, Eigen::Ref<Vector> u,
             Vector& rhs) const {
    rhs.noalias() = Ad_pow_[j - 1].lazyProduct(x);
    if (target) {
      rhs = *target - rhs;
    } else {
      rhs = -rhs;
    }
    u.noalias() = G_[j - 1].lazyProduct(rhs);
  }

  std::unique_ptr<Controller> law_;
  HomogeneousFlow flow_;
  double h_, T_;
  ControllerKind kind_;
  int nn_ = 0, L_ = 0;
  long k_land_ = 0;
  std::vector<Matrix> Ad_pow_, G_;  // index j - 1: Ad^j and the first m rows of R_j^+
  Matrix origin_gain_;              // -F of residue_gain
};

}  // namespace

std::unique_ptr<SampledFeedback> make_sampled_feedback(SamplingScheme scheme, double h,
                                                       const ControllerOptions& options,
                                                       const FeedbackGains& gains,
                                                       const Matrix& A, const Matrix& B,
                                                       int landing_samples) {
  if (!(std::isfinite(h) && h > 0))
    throw math::InputError("sampling.period: expected h > 0, got " + std::to_string(h));
  if (landing_samples < 0 || (landing_samples != 0 && scheme != SamplingScheme::consistent))
    throw math::InputError("sampling.landing_samples: expected an integer >= 1 with scheme "
                           "consistent (0: the default), got " + std::to_string(landing_samples) +
                           " with scheme " + to_string(scheme));
  auto law = make_controller(options, gains);
  switch (scheme) {
    case SamplingScheme::explicit_hold:
      return std::make_unique<ExplicitHold>(std::move(law));
    case SamplingScheme::consistent: {
      const auto kind = options.kind;
      if (kind != ControllerKind::pt && kind != ControllerKind::ct && kind != ControllerKind::fxt)
        throw math::InputError("sampling.scheme: consistent needs a homogeneous law (controller "
                               "kind pt, ct or fxt), got kind " + to_string(kind));
      return std::make_unique<ConsistentDiscretization>(std::move(law), gains, A, B, h,
                                                        landing_samples);
    }
    case SamplingScheme::continuous: break;
  }
  throw math::InputError("sampling.scheme: continuous is not a sampled scheme");
}

}  // namespace ptsim::control
