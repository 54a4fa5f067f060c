#pragma once
// The closed loop in physical time, in the coordinates xi where G_d is diagonal (see
// homogeneous_coordinates.hpp): the near-origin phase of the simulator (simulator.hpp).
//
//     xi' = A xi + B u(t, xi + q1(t)) + q2(t),     xi = c + S w,
//
// integrated for w = (xi - c) / S, where the centre c and the scale S > 0 are fixed between
// restarts and S is reset to the current ||xi - c||_2 whenever ||w||_2 leaves
// [kRescaleLow, kRescaleHigh] (a root): every component stays O(1) relative to the distance from
// the centre, so one absolute tolerance keeps the relative accuracy while that distance shrinks by
// hundreds of decades (laws continuous at the origin decay exponentially). Centred on x_hat
// (noise) a held value's transient stays within a few decades of its start, so the same root
// moves the integrator's tolerances to the new distance instead (follow_scale: equivalent to the
// rescale for the error test, without the restart, which cost ~120 steps per held value).
//
// The centre. Without measurement noise c = 0 (w is the state itself, scaled). Under noise the
// phase is centred on the law's singular point x_hat = xi + q1 = 0: c = -q1(t_segment), so that
// S w = x_hat exactly for a held (piecewise-constant) q1, with no cancellation. Why: between jumps
// x_hat obeys x_hat' = A x_hat + B u(x_hat) + (q2 - A q1) (a constant, unmatched perturbation),
// and after T the discontinuous laws (ct, fxt) hold x_hat at a rest point (or a slow manifold
// when q2 varies) of homogeneous size r far below the noise (measured: r ~ 5e-9 for noise 1e-6
// and ||x0|| = 27), where the loop's time scale is ~r T. In coordinates centred on x = 0 the
// components of x_hat there are differences of O(||q1||) numbers: the difference-quotient
// Jacobian perturbs them by more than their size and the step size collapses to ~1e-12 T
// (200,000 steps within 2e-4 T after T). Centred on x_hat = 0 the same loop is an ordinary stiff
// problem. Its rest regime is a stable equilibrium x_hat* of the smooth field (rest_point.hpp:
// measured a focus of homogeneous size ~2e-7 for noise 1e-6 ||x0||, eigenvalues ~-6.7e6 +-
// 3.9e6 i), reached in finite time ~r0 T from the homogeneous size r0 ~ 1e-4 after each jump.
// The simulator integrates the transient with the configured method and, once the state is
// certified to be where the linearised solution about x_hat* is the solution to the run's
// tolerance (rest_point.hpp, "The linearised transient"), advances to the next jump in one step
// on it (Simulator::Run::rest_until); for pt, ct, fxt that replaces the switch to BDF, which the
// laws without rest points keep (more than kStiffSegmentSteps steps in one held value,
// simulator.cpp). The transient before it costs ~120-290 Adams steps at the run's own accuracy
// (rtol ||x0|| absolute, simulator.cpp "The accuracy of noisy runs"; ~600-800 at rtol relative to
// w; README, known limits).
//
// Why this phase exists: the polar coordinates and the regularised time of PolarClosedLoop are
// centred on x = 0, the singular point of the *nominal* law. Two cases have no singularity there
// and make that formulation singular instead: laws continuous at 0 (lin, linear, tv; their
// exponential decay needs ever more regularised time, dt/dsigma = T r), and a noisy measurement,
// where the law's singular point is x_hat = x + q1 = 0, i.e. x = -q1, while the state itself
// passes through x = 0 with a non-zero velocity (each passage costs ~ln(1/r) units of sigma and
// many steps). In physical time both are benign: the right-hand side is bounded and smooth away
// from x_hat = 0, and the known times of the inputs are CVODE stop times.
//
// Known times (jumps of piecewise-constant q1, q2, the horizon) are CVODE stop times set by the
// caller; inside a segment [t_segment, t_stop] a piecewise-constant signal is evaluated at
// t_segment, so the corrector's evaluation at the stop time itself still sees the held value of
// the segment and never the next one.
//
// Root functions, in this order:
//   0            ln||w|| - ln kRescaleLow   (-1)  rescale (the state shrank)
//   1            ln||w|| - ln kRescaleHigh  (+1)  rescale (the state grew)
//   2 .. 2+E-1   ln r - ln eps_j            (both) epsilon-crossings, r = ||xi/N0||_d
//   2+E ..       the controller's switch surfaces (both)

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "control/controller.hpp"
#include "math/homogeneous_norm.hpp"
#include "plant/signal.hpp"
#include "simulation/cvode_integrator.hpp"
#include "simulation/homogeneous_coordinates.hpp"

namespace ptsim::simulation {

class PhysicalClosedLoop final : public OdeSystem {
 public:
  static constexpr int kRootShrink = 0, kRootGrow = 1, kRootEpsilon = 2;
  // The band of ||w|| between restarts: three decades either way keeps every component within
  // a factor 1e3 of the tolerance's scale, at one restart per three decades of decay.
  static constexpr double kRescaleLow = 1e-3, kRescaleHigh = 1e3;
  // No rescaling below S = kRescaleFloor ||x0||: there the absolute tolerance takes over, so an
  // exponential decay (e.g. the time-varying baseline after its freeze, rate ~1e6/T) is not
  // followed to relative accuracy through hundreds of decades that no output can show. 1e-30 is
  // far below every epsilon level (>= 1e-15 in practice) and every printed residual.
  static constexpr double kRescaleFloor = 1e-30;

  // The events of one root return, by name (from CvodeIntegrator::roots_found()).
  struct Events {
    bool rescale = false;         // ||w|| left [kRescaleLow, kRescaleHigh]
    bool switch_surface = false;  // a switch surface of the controller
    std::vector<int> epsilon;     // per level: -1 down, +1 up, 0 none (observations only)
  };
  Events events(const std::vector<int>& found) const;

  PhysicalClosedLoop(const HomogeneousCoordinates& coordinates,
                     const control::Controller& controller, const plant::MappedSignal& q2, const plant::MappedSignal& q1,
                     std::vector<double> epsilons);

  // Per run: ||x0|| (P_T norm), the normaliser of r, and the run's controller workspace (owned
  // by the run) that rhs() and roots() evaluate the law with.
  void start_run(double x0_norm, control::ControllerWorkspace& workspace) {
    N0_ = x0_norm;
    workspace_ = &workspace;
    log_r_warm_ = std::numeric_limits<double>::quiet_NaN();  // a run depends on no earlier run
  }
  // ||x0|| of the run (the normaliser of r).
  double x0_norm() const { return N0_; }
  // Whether the shrink root is active for the current scale (S >= kRescaleFloor ||x0||).
  bool rescaling_down() const { return S_tol_ >= kRescaleFloor * N0_; }
  // Whether the phase is centred on the measurement's singular point (noise; see above).
  void set_centred(bool centred) { centred_ = centred; }
  // A new segment at t_segment (where piecewise-constant inputs are evaluated) through the state
  // xi: the centre c (0, or -q1(t_segment) when centred) and the scale S = max(||xi - c||,
  // scale_floor); returns w = (xi - c) / S. `scale_floor` > 0.
  const Vector& start_segment(double t_segment, const Eigen::Ref<const Vector>& xi,
                              double scale_floor);
  double scale() const { return S_; }
  // The scale the integrator's tolerances follow (the distance from the centre at the last
  // rescale): S itself, except that the centred phase does not rescale w within a held value but
  // follows ||x_hat|| here instead (follow_scale; simulator.cpp, "The accuracy of noisy runs").
  double tolerance_scale() const { return S_tol_; }
  // Centred phase, at a rescale root: the tolerance scale becomes the current ||x_hat|| = S ||w||;
  // w and S are unchanged (no restart), and the rescale roots follow the new scale.
  void follow_scale(const Eigen::Ref<const Vector>& w) {
    S_tol_ = std::max(S_ * w.norm(), kRescaleFloor * N0_);  // > 0, like S
    log_scale_ratio_ = std::log(S_ / S_tol_);
  }
  // The distance ||xi - c|| the scale follows (xi from the state), for the caller's floor rules.
  double distance_from_centre(double t, const Eigen::Ref<const Vector>& xi);
  bool centred() const { return centred_; }
  // xi = c + S w.
  void state(const Eigen::Ref<const Vector>& w, Eigen::Ref<Vector> xi) const;
  int first_switch_root() const { return kRootEpsilon + static_cast<int>(log_eps_.size()); }

  int dimension() const override { return static_cast<int>(c_.lambda.size()); }
  int root_count() const override;
  std::vector<int> root_directions() const override;
  int rhs(double t, const double* w, double* dw) override;
  int roots(double t, const double* w, double* g) override;
  // rhs() with the law evaluated on `ws` (a copy of the run's workspace leaves the run
  // unperturbed: CentredPolarIntegrator's dense output), and the run's workspace itself.
  int rhs_with(double t, const double* w, double* dw, control::ControllerWorkspace& ws);
  control::ControllerWorkspace& workspace() const { return *workspace_; }

  // Physical quantities at (t, w), in xi coordinates: the state, the measurement, the control,
  // with the law evaluated on `ws` (a copy of the run's workspace leaves the run unperturbed).
  void evaluate(double t, const double* w, Eigen::Ref<Vector> xi, Eigen::Ref<Vector> xi_measured,
                Eigen::Ref<Vector> u, control::ControllerWorkspace& ws);
  // ln r = ln ||xi/N0||_d at w (warm-started along the trajectory).
  double log_r(const double* w);
  // The size of each component of w at the homogeneous size of the distance from the centre,
  // c rho^lambda_i / S with rho = ||(xi - centre)/c||_d, c the law's normalisation (the steps of a
  // difference Jacobian, the scaled components of a rest point, rest_point.hpp). The law's field
  // is homogeneous about c, so a rest point has components ~c rho^lambda_i. For fxt from
  // ||x0|| < 1 (c = 1) the scales of ||x0|| had another shape: DC motor at T = 100 (||x0|| =
  // 6.3e-5, fxt, noise 1e-3 held 1e-2) at a rest point rho = 0.18 in ||x0||, 7.4e-4 in c, so
  // the scales of lambda = 1, 2, 3 were 1.1e-5, 2.0e-6, 3.7e-7 against 7.4e-4, 5.5e-7, 4.1e-10;
  // its eigenvector condition kappa came out 3e3-8e4 instead of 1.5 and the linearised solution
  // (bound ~kappa^3) never took over: 195,174 steps, now 120,733. pt, ct (c = ||x0||): as before.
  void component_scales(const Eigen::Ref<const Vector>& w, Eigen::Ref<Vector> scale);

 private:
  void measured_state(double t, const double* w);  // fills xi_, xi_hat_
  double signal_time(const plant::MappedSignal& q, double t) const {
    return q.source().piecewise_constant() ? t_segment_ : t;
  }

  const HomogeneousCoordinates& c_;
  const control::Controller& controller_;
  control::ControllerWorkspace* workspace_ = nullptr;  // the run's (start_run)
  const plant::MappedSignal& q2_;
  const plant::MappedSignal& q1_;
  std::vector<double> log_eps_;
  math::HomogeneousNorm norm_;  // ||.||_d in xi (G = diag(lambda), P_T)
  double N0_ = 1, S_ = 1, t_segment_ = 0, log_r_warm_;
  double S_tol_ = 1, log_scale_ratio_ = 0;  // tolerance_scale() and ln(S / S_tol)
  bool centred_ = false;
  Vector centre_, w0_, xi_, xi_hat_, u_, F_, q_;
};

}  // namespace ptsim::simulation
