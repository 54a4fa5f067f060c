#pragma once
// Sampled-data feedback: at the sampling instants t_k = k h the controller sees a measurement and
// returns the input held (zero-order hold) on [t_k, t_k + h). Two discretizations of the
// homogeneous feedback:
//
// explicit_hold   u_k = u(t_k, x_hat_k): the continuous law evaluated at the sample. Near the
//                 origin the law has degree 0 (|u| does not shrink with x), so the held input
//                 overshoots and the state chatters in an O(h ||x0||) neighbourhood: it stalls.
//
// consistent      the sampled loop follows the continuous closed-loop flow and lands on the
//                 origin (in the spirit of Polyakov, Efimov, Ping, Automatica 2023: a
//                 discretization that keeps the continuous loop's exact settling). With the ZOH
//                 model x_{k+1} = Ad x_k + Bd u_k (math::zero_order_hold) and nn the smallest j for
//                 which the j-step reachability matrix R_j = [Ad^{j-1} Bd, ..., Ad Bd, Bd] has rank
//                 n (nn = the controllability index for a generic h):
//   * flow phase (k < k_land - L): the inputs u_k..u_{k+nn-1} are the least-norm solution of
//       Ad^nn x_k + R_nn U = F(x_k, nn h),
//     F the continuous flow of the homogeneous law from x_k (control::HomogeneousFlow; in the
//     linear region ||x/c||_d > 1 of ct and fxt, the flow of u_lin: the first sample, where
//     ||x_0/c||_d = 1, follows the homogeneous flow, as u_ct's trajectory does), and u_k is applied
//     (receding horizon): nominally the state is on the continuous trajectory every nn samples;
//   * landing phase (k_land - L <= k < k_land), L = landing_samples >= nn (default nn): the
//     fixed-terminal least-norm problem
//       min ||U||  subject to  Ad^j x_k + R_j U = 0,  j = k_land - k
//     (least squares for j < nn), with k_land = ceil(T/h) the first sampling instant >= T: the
//     state reaches the origin exactly (to rounding) at t = k_land h. The tail of a least-norm
//     plan is the least-norm plan from the state it reaches (the cost is a sum over samples, the
//     constraint terminal), so nominally re-solving at every sample follows the plan made at
//     k_land - L, also for j < nn where R_j has rank < n. A longer landing spreads the
//     correction of the flow phase's O(h) drift over more samples: smaller inputs;
//   * at the origin (k >= k_land), two cases:
//     - ||x_k|| <= kRoundingLevel (1e-13) S, S = max(||x_hat_0||, ||x_k|| over the landing
//       samples), the rounding residue of the landing (nominal run; measured <= 4.6e-16 S): the
//       equivalent control of the origin (u = 0 holds x = 0 for the model) plus a
//       correction of the residue that does not amplify it, u = -F x with F the regulator
//       minimising sum_k ||x_k||^2 (discrete Riccati equation, no input weight): the residue stays
//       at its size and decays. The dead-beat (nn samples) would steer it back through states
//       ~h^{1-n} times larger (measured with it: 1.3e-14 -> 1.4e-8 ||x0|| in 5 samples, random
//       n = 4 pair, h = 0.01), the receding-horizon minimum-energy control over ~T through ~10
//       times larger;
//     - otherwise (noise, disturbance): the dead-beat, the least-norm U with
//       Ad^nn x_k + R_nn U = 0, projected onto the Filippov set U0 (eq. Filippov_regularization):
//       the sampled counterpart of the sliding mode, which keeps the input bounded by U0, as the
//       continuous law does.
//   Why not shrink ||x_k||_d by h/T per sample with the continuous law's shape: with one input
//   the set reachable in one sample is a line, and no sequence of such steps can hit the origin
//   at a prescribed instant; matching the flow every nn samples is what makes the origin
//   reachable. For m > 1 (MIMO), nn is smaller (R_nn is n x m nn with m nn >= n) and the
//   least-norm solution is used; the landing at k_land h holds for any controllable pair.
//   Defined for the homogeneous laws pt, ct, fxt (whose flow is known in closed form).

#include <limits>
#include <memory>
#include <vector>

#include "control/controller.hpp"
#include "control/homogeneous_flow.hpp"

namespace ptsim::control {

enum class SamplingScheme { continuous, explicit_hold, consistent };
inline constexpr math::EnumNames<SamplingScheme, 3> kSamplingSchemeNames{
    {{SamplingScheme::continuous, "continuous"},
     {SamplingScheme::explicit_hold, "explicit"},
     {SamplingScheme::consistent, "consistent"}}};
// "continuous", "explicit", "consistent".
inline const char* to_string(SamplingScheme scheme) { return math::name_of(kSamplingSchemeNames, scheme); }

// The per-run data of a sampled feedback (see ControllerWorkspace): the workspace of the law it
// discretizes, what the scheme carries from sample to sample, and preallocated scratch. Owned by
// the run that calls control(); make it with SampledFeedback::make_workspace().
struct SampledFeedbackWorkspace {
  ControllerWorkspace law;
  // ||x_hat_k / c||_d of the measurement of the last control() call (NaN when that call did not
  // evaluate it), with c = law.normalization. The sampled simulator takes it for its own r when
  // the measurement is the state and c = ||x_0||.
  double normalized_norm = std::numeric_limits<double>::quiet_NaN();
  double landing_scale = 0;  // consistent: max(||x_hat_0||, ||x_k|| over the landing samples)
  FilippovSet U0;            // consistent: U0 of the run's x_hat_0
  Vector target, rhs, u_law;  // scratch (consistent)
};

class SampledFeedback {
 public:
  virtual ~SampledFeedback() = default;
  // A workspace for one run (scratch preallocated; not yet reset).
  virtual SampledFeedbackWorkspace make_workspace() const = 0;
  // Called once per run with the measured initial state (x_hat_0, or y_hat_0 with a predictor).
  virtual void reset(const Eigen::Ref<const Vector>& x0_measured,
                     SampledFeedbackWorkspace& ws) const = 0;
  // The input u_k held on [t_k, t_k + h), t_k = k h, from the measurement at t_k, for the run of
  // `ws`. No allocation.
  virtual void control(long k, double t_k, const Eigen::Ref<const Vector>& x_measured,
                       Eigen::Ref<Vector> u, SampledFeedbackWorkspace& ws) const = 0;
  // The controllability index nn used (consistent), 1 for explicit_hold.
  virtual int horizon_samples() const = 0;
  // The landing samples L (consistent), 0 for explicit_hold.
  virtual int landing_samples() const = 0;
};

// The largest landing_samples accepted: the construction solves one least-norm problem per
// landing sample, O(n^2 m L^2) in all (L = 1000: ~0.1 s for n = 4).
constexpr int kMaxLandingSamples = 1000;

// The plant model (A, B) is needed by the consistent scheme; landing_samples = L (0: L = nn).
// Throws math::InputError for scheme continuous, h <= 0, a consistent scheme with a
// non-homogeneous law (lin, tv, linear), a pair whose sampled reachability matrix never reaches
// rank n (h pathological), L != 0 with scheme explicit, or L outside [nn, min(k_land,
// kMaxLandingSamples)] (the landing must start at or after t = 0).
std::unique_ptr<SampledFeedback> make_sampled_feedback(SamplingScheme scheme, double h,
                                                       const ControllerOptions& options,
                                                       const FeedbackGains& gains,
                                                       const Matrix& A, const Matrix& B,
                                                       int landing_samples);

}  // namespace ptsim::control
