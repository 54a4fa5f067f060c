#include "control/sampled_feedback.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "math/zero_order_hold.hpp"

namespace ptsim::control {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

class ExplicitHold final : public SampledFeedback {
 public:
  explicit ExplicitHold(std::unique_ptr<Controller> law) : law_(std::move(law)) {}
  void reset(const Eigen::Ref<const Vector>& x0) override { law_->reset(x0); }
  void control(long /*k*/, double t_k, const Eigen::Ref<const Vector>& x,
               Eigen::Ref<Vector> u) override {
    law_->control(t_k, x, u);
  }
  int horizon_samples() const override { return 1; }
  double last_normalized_norm() const override { return law_->last_normalized_norm(); }
  double normalization() const override { return law_->normalization(); }

 private:
  std::unique_ptr<Controller> law_;
};

class ConsistentDiscretization final : public SampledFeedback {
 public:
  ConsistentDiscretization(std::unique_ptr<Controller> law, const FeedbackGains& gains,
                           const Matrix& A, const Matrix& B, double h)
      : law_(std::move(law)), flow_(A, B, gains), h_(h), T_(gains.T), kind_(law_->kind()) {
    const auto zoh = math::zero_order_hold(A, B, h);
    const Eigen::Index n = A.rows(), m = B.cols();
    // R_j = [Ad^{j-1} Bd, ..., Bd] and Ad^j for j = 1, 2, ... until rank n.
    Matrix Ad_pow = Matrix::Identity(n, n);
    Matrix R(n, 0);
    for (int j = 1; j <= n; ++j) {
      Matrix next(n, m * j);
      next.leftCols(m) = Ad_pow * zoh.Bd;  // Ad^{j-1} Bd multiplies u_k
      if (j > 1) next.rightCols(m * (j - 1)) = R;
      R = next;
      Ad_pow = zoh.Ad * Ad_pow;
      Eigen::CompleteOrthogonalDecomposition<Matrix> cod(R);
      cod.setThreshold(1e-10);
      Ad_pow_.push_back(Ad_pow);
      R_pinv_.push_back(cod.pseudoInverse());
      if (cod.rank() == n) {
        nn_ = j;
        break;
      }
    }
    if (nn_ == 0)
      throw math::InputError(
          "sampling.period: the sampled pair (e^{Ah}, Bd) is not reachable in n samples for h = " +
          std::to_string(h) + " (a pathological sampling period): choose another h");
    k_land_ = static_cast<long>(std::ceil(gains.T / h - 1e-9));
    target_.resize(n);
    rhs_.resize(n);
    U_.resize(m * nn_);
    u_law_.resize(m);
  }

  void reset(const Eigen::Ref<const Vector>& x0) override {
    law_->reset(x0);
    U0_ = law_->filippov_set();
    rho_ = kNaN;
  }

  int horizon_samples() const override { return nn_; }
  double last_normalized_norm() const override { return rho_; }
  double normalization() const override { return law_->normalization(); }

  void control(long k, double t_k, const Eigen::Ref<const Vector>& x,
               Eigen::Ref<Vector> u) override {
    const Eigen::Index m = u.size();
    const double rho_prev = rho_;
    rho_ = kNaN;
    if (k < k_land_) {
      // rho = ||x/c||_d from the law itself (its reference c and norm). Warm start: on the
      // homogeneous flow ||x/c||_d decreases by exactly h/T per sample (proof of Theorem
      // thm:PT_hom_control: d/dt ||x/||x0|| ||_d = -1/T), so ln(rho_{k-1} - h/T) is off by the
      // scheme's tracking error only, which saves Newton iterations; it changes the result in
      // the last bits only.
      const bool homogeneous = kind_ == ControllerKind::pt || rho_prev < 1.0;
      if (homogeneous && rho_prev - h_ / T_ > 0) law_->set_warm_start(std::log(rho_prev - h_ / T_));
      law_->control(t_k, x, u_law_);
      rho_ = law_->last_normalized_norm();
    }
    const double rho = rho_;
    const bool at_origin = k >= k_land_ || !(rho > 0);  // rho NaN: reference c = 0 (x0 = 0)
    if (at_origin) {
      solve(nn_, x, nullptr);
      U0_.closest_point(U_.head(m), u);
      return;
    }
    if (k >= k_land_ - nn_) {  // landing: reach the origin exactly at k_land
      solve(static_cast<int>(k_land_ - k), x, nullptr);
      u = U_.head(m);
      return;
    }
    const bool linear_region = kind_ != ControllerKind::pt && rho >= 1.0;
    if (linear_region) {
      flow_.advance_linear(x, nn_ * h_, target_);
    } else {
      flow_.advance(x, rho, nn_ * h_, target_);
    }
    solve(nn_, x, &target_);
    u = U_.head(m);
  }

 private:
  // U (first m j entries) = R_j^+ (target - Ad^j x), target = 0 if null.
  // Coefficient-wise (lazy) products: the matrices are n x n and m nn x n with n small, where
  // Eigen's blocked matrix-vector kernel costs more than the arithmetic; no temporaries.
  void solve(int j, const Eigen::Ref<const Vector>& x, const Vector* target) {
    rhs_.noalias() = Ad_pow_[j - 1].lazyProduct(x);
    if (target) {
      rhs_ = *target - rhs_;
    } else {
      rhs_ = -rhs_;
    }
    U_.head(R_pinv_[j - 1].rows()).noalias() = R_pinv_[j - 1].lazyProduct(rhs_);
  }

  std::unique_ptr<Controller> law_;
  HomogeneousFlow flow_;
  double h_, T_;
  ControllerKind kind_;
  double rho_ = kNaN;  // ||x_k/c||_d of the last call, NaN if not evaluated
  int nn_ = 0;
  long k_land_ = 0;
  std::vector<Matrix> Ad_pow_, R_pinv_;  // index j - 1: Ad^j and R_j^+
  FilippovSet U0_;
  Vector target_, rhs_, U_, u_law_;
};

}  // namespace

const char* to_string(SamplingScheme scheme) {
  switch (scheme) {
    case SamplingScheme::continuous: return "continuous";
    case SamplingScheme::explicit_hold: return "explicit";
    case SamplingScheme::consistent: return "consistent";
  }
  return "unknown";
}

std::unique_ptr<SampledFeedback> make_sampled_feedback(SamplingScheme scheme, double h,
                                                       const ControllerOptions& options,
                                                       const FeedbackGains& gains,
                                                       const Matrix& A, const Matrix& B) {
  if (!(std::isfinite(h) && h > 0))
    throw math::InputError("sampling.period: expected h > 0, got " + std::to_string(h));
  auto law = make_controller(options, gains);
  switch (scheme) {
    case SamplingScheme::explicit_hold:
      return std::make_unique<ExplicitHold>(std::move(law));
    case SamplingScheme::consistent: {
      const auto kind = options.kind;
      if (kind != ControllerKind::pt && kind != ControllerKind::ct && kind != ControllerKind::fxt)
        throw math::InputError("sampling.scheme: consistent needs a homogeneous law (controller "
                               "kind pt, ct or fxt), got kind " + to_string(kind));
      return std::make_unique<ConsistentDiscretization>(std::move(law), gains, A, B, h);
    }
    case SamplingScheme::continuous: break;
  }
  throw math::InputError("sampling.scheme: continuous is not a sampled scheme");
}

}  // namespace ptsim::control
