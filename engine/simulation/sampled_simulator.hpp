#pragma once
// The sampled-data closed loop (spec.sampling.scheme explicit or consistent, period h):
//     x' = A x + B u(t - tau) + q2(t),   u(t) = u_k on [t_k, t_k + h),   t_k = k h,
//     u_k = feedback(y_hat_k),  y_hat_k = y_k + q1(t_k),
// with the discretizations of control/sampled_feedback.hpp. Instants are integer multiples k h,
// never accumulated sums.
//
// Coordinates: those of the continuous simulator (homogeneous_coordinates.hpp), xi = Phi^{-1} x,
// where G_d = diag(lambda) and the design is refined and certified (the pair (P_T, K_T) rounded
// in x can miss the settling rate by far more: the certificate's settling_rate_error_x). The
// plant (A_xi, B_xi), its ZOH pair, the predictor sum, the law, its flow and ||.||_d are all in
// xi; the noise and disturbance enter through Phi^{-1} (a matched disturbance through B_xi). What
// is recorded and judged (x, x_measured, y, arrival on ||x_k||) is mapped back, x = Phi xi.
//
// Plant between instants: without a disturbance the plant is LTI with a constant input and is
// advanced exactly, x_{k+1} = Ad x_k + Bd v_k (math::zero_order_hold); with a disturbance q2 it is
// integrated by CVODE in physical time from t_k to t_{k+1}, restarted at every instant and at every
// jump of q2 (stop times), in the scaled state xi/||xi0||_{P_T} so that integrator.atol is relative
// to the initial state (P_T has a unit diagonal in xi).
//
// Delay tau = N h (the validation requires an integer N). The predictor of eq. predictor at the
// instants is the exact sum of the paper's numerical section,
//     y_k = e^{A tau} x_k + sum_{j=1}^{N} Ad^{j-1} Bd u_{k-j},
// since u is constant on each [t_i, t_i + h): integral_{(j-1)h}^{jh} e^{A s} ds B = Ad^{j-1} Bd,
// which equals A^{-1}(e^{jhA} - e^{(j-1)hA}) B when A is invertible and needs no A^{-1}. The plant
// receives v_k = u_{k-N}; the past inputs u_{-1}, ..., u_{-N} are the initial control sampled at
// the instants, phi(-j h) (a ZOH controller applies phi as held samples). The last N inputs are
// kept in a ring buffer: memory N m doubles, independent of the horizon. Nominally
// y_{k+1} = Ad y_k + Bd u_k (the sampled eq. system_y) and y_k = x_{k+N}: the consistent scheme
// lands x on the origin at k_land h + tau, k_land = ceil(T/h).
//
// Outcomes, measured at the instants t_k (and at the horizon), so that they do not depend on
// whether samples are kept: r_k = ||x_k/||x0|| ||_d; settling_time = the first instant from which
// ||x_k|| <= kArrivalRelativeNorm ||x0|| (1e-12) at every later instant up to the horizon (status
// settled). The level sits above the rounding floor of the sampled state: delay-free, the last
// landing steps cancel states of size S (the trajectory near T) and leave ~1e-16 S (measured
// 1e-17 to 1.3e-14 ||x0|| on the oscillator, a triple integrator, a cart-pole and a random n = 4
// pair, whose S is up to 46 ||x0||), which the at-origin correction does not amplify
// (sampled_feedback.hpp); with a delay, the predictor sum also cancels N terms of size ||x||
// (y_k ~ 0 while x_k = O(||x0||)). The test is on ||x|| / ||x0||, not on r: r ~
// ||x||^{1/lambda_max} would put the rounding floor at r ~ 1e-9; integrator.arrival_threshold is a
// property of the continuous loop.
// settling_time_error_bound = h (the level is crossed inside the last hold interval);
// epsilon-settling times likewise; final_residual = max ||x_k|| over the instants in
// [horizon - final_window, horizon]; max_abs_u over the held inputs; steps = the instants
// processed, rhs_evaluations = CVODE's (0 for the exact ZOH). Dense samples (at the output sample
// times, output_grid.hpp; recorded by RunRecorder without entering these statistics) hold x(t)
// exactly between instants (ZOH or CVODE dense output); u, x_measured and y are the held values
// of the last instant (what the controller computed and saw).

#include <memory>
#include <vector>

#include "math/homogeneous_norm.hpp"
#include "math/zero_order_hold.hpp"
#include "simulation/homogeneous_coordinates.hpp"
#include "simulation/simulator.hpp"

namespace ptsim::simulation {

class SampledSimulator final : public RunSimulator {
 public:
  static constexpr double kArrivalRelativeNorm = 1e-12;

  // Validates the spec; throws math::InputError for scheme continuous or a consistent scheme with
  // a law that is not homogeneous (see make_sampled_feedback).
  explicit SampledSimulator(const ClosedLoopSpec& spec);
  ~SampledSimulator() override;
  SampledSimulator(const SampledSimulator&) = delete;
  SampledSimulator& operator=(const SampledSimulator&) = delete;
  RunResult run(const Vector& x0, std::uint64_t seed) override;
  const ClosedLoopSpec& spec() const override { return spec_; }

 private:
  class HeldInputPlant;
  class Run;
  ClosedLoopSpec spec_;
  double h_ = 0;
  long N_ = 0;                       // tau = N h
  math::ZeroOrderHold zoh_;          // over one hold h
  Matrix Ad_N_;                      // e^{A tau} = Ad^N (in xi, as every matrix below)
  std::vector<Matrix> delay_terms_;  // [j - 1]: Ad^{j-1} Bd, j = 1..N
  std::unique_ptr<HomogeneousCoordinates> coordinates_;  // xi = Phi^{-1} x and the plant in xi
  std::unique_ptr<const control::SampledFeedback> feedback_;  // the law; per-run data in run()
  std::unique_ptr<math::HomogeneousNorm> norm_;  // ||.||_d of the design in xi
  plant::MappedSignal q1_, q2_;
  std::unique_ptr<HeldInputPlant> plant_;
  std::unique_ptr<CvodeIntegrator> cvode_;
  std::vector<double> sample_times_;  // output sample times (empty: none kept)
};

}  // namespace ptsim::simulation
