#pragma once
// The rest point of a held value (simulator.hpp, "Phases"; physical_closed_loop.hpp, "The
// centre"). Between two jumps of piecewise-constant noise and disturbance, the measurement of a
// time-invariant law obeys the autonomous loop
//     x_hat' = F(x_hat) = A x_hat + B u(x_hat) + p,     p = q2 - A q1 (held),
// smooth away from x_hat = 0. After T the discontinuous laws (pt, ct, fxt) under small noise drive
// x_hat, in finite time ~r0 T from its homogeneous size r0 after the jump, to a stable
// equilibrium x_hat* with F(x_hat*) = 0, a focus of homogeneous size r* ~ T ||p||/c far below the
// noise whose Jacobian has eigenvalues ~1/(r* T) (measured on the paper's oscillator, noise 1e-6
// ||x0||: r* ~ 2e-7, eigenvalues -6.7e6 +- 3.9e6 i). There the trajectory is constant to rounding
// for the rest of the held value, but any integrator must keep steps ~r* T to stay stable on it
// (Adams: 68,000 to 94,000 steps per held value of 1e-2; BDF ~100 after its transient).
//
// find_rest_point() certifies such a rest point from a state w of a step's end, in the loop's
// coordinates (w = x_hat / S): Newton's method on F(w) = 0 with a central-difference Jacobian
// (steps 1e-6 of each component's scale: truncation ~1e-12, rounding ~1e-10 relative, which
// only slows Newton down; the residual itself is evaluated exactly), then the eigenvalues
// mu_i = a_i + i b_i of the Jacobian J at w* and the condition number kappa of their
// eigenvectors. It is accepted when
//   * Newton converged: the last correction is <= kNewtonTolerance ||w*||;
//   * it is stable: alpha = -max a_i > 0;
//   * the state has arrived: kappa ||w - w*|| <= rtol ||w*|| (the remaining distance is below
//     the tolerance the run integrates with).
// Norms, kappa and Newton's test are taken in the components scaled by their size at the state's
// homogeneous size (z = D^{-1} w, `scale` = diag D), where every component is O(1): in w itself
// they differ by the homogeneous weights (~1e-7 apart at r* ~ 2e-7), and kappa was ~5e6 there.
// Then, for the rest of the held value (duration D), the exact solution is
//     w(t) = w* + e^{J (t - t_c)} (w - w*) + O(||w - w*||^2 / ||w*||),
// whose distance from w* is <= kappa ||w - w*|| e^{-alpha (t - t_c)} <= rtol ||w*||: the constant
// w* is the solution to the run's tolerance throughout and, at the end of the held value, to
// kappa e^{-alpha D} rtol (e^{-alpha D} < 1e-300 for the case above): exact to rounding.
//
// The linearised transient. From a state at distance d (relative, scaled components) the
// solution is, with z = D^{-1} (w - w*) and J_s = D^{-1} J D = V diag(mu) V^{-1},
//     w(t_c + tau) = w* + D V e^{diag(mu) tau} V^{-1} z(t_c) + R(tau),
// where, by variation of constants with a quadratic remainder |N(z)| <= (L/2) |z|^2 of the field
// (L ~ ||J_s||: the centred field is homogeneous, it changes by O(1) of itself when z changes by
// O(1), and ||z*|| = 1 in the scaled components),
//     |R(tau)| <= kappa^3 L d^2 / (2 alpha)      (linearisation_error(d)).
// Where that bound is <= tol (the physical phase's tolerance relative to w: rtol, or under noise
// the looser one of simulator.cpp, "The accuracy of noisy runs") the linear solution is the
// solution to the run's tolerance: the simulator takes it from d ~ sqrt(tol) (1e-6 at 1e-12,
// 1e-4..1e-3 at the noisy runs' cap 1e-6) instead of integrating the last decades of the spiral
// into the focus step by step (Simulator::Run::rest_until). Measured against the full integration in
// tests/simulation/rest_point_test.cpp.
#include "simulation/cvode_integrator.hpp"

namespace ptsim::simulation {

using math::Matrix;
using math::Vector;

struct RestPoint {
  bool found = false;
  Vector w;                 // w* (loop coordinates)
  double decay_rate = 0;    // alpha = -max Re mu_i (1 / time)
  double condition = 0;     // kappa, cond of J's eigenvectors
  Vector inv_scale;         // D^{-1}: the distances are ||D^{-1} (w - w*)|| / ||D^{-1} w*||
  double distance = 0;      // at the call
  double distance_from(const Vector& w_now) const {
    return (w_now - w).cwiseProduct(inv_scale).norm() / w.cwiseProduct(inv_scale).norm();
  }
  int newton_iterations = 0;
  int evaluations = 0;  // of the loop's rhs by find_rest_point (the run's rhs_evaluations)
  // J_s = V diag(mu) V^{-1} (the scaled Jacobian at w*) and ||J_s||.
  Eigen::VectorXcd mu;
  Eigen::MatrixXcd V, V_inv;
  double jacobian_norm = 0;
  // The bound of the linearised solution's error relative to ||w*|| (above) from distance d.
  double linearisation_error(double d) const {
    return condition * condition * condition * jacobian_norm * d * d / (2.0 * decay_rate);
  }
  // The linearised solution tau >= 0 after a state w_c: w* + D V e^{diag(mu) tau} V^{-1} D^{-1}
  // (w_c - w*) (above).
  Vector linearised(const Vector& w_c, double tau) const;
};

// Newton's last correction relative to ||w*|| for convergence: 1e3 eps (the residual's own
// rounding, with the few-digit Jacobian, leaves corrections of a few hundred eps).
inline constexpr double kNewtonTolerance = 1e3 * 2.220446049250313e-16;

// The rest point of the autonomous `loop` (its rhs at time t, held inputs) near w, with
// `scale` the size of each component of w at the state's homogeneous size (the Jacobian's
// difference steps). Evaluates the loop's rhs 2n + 1 times per Newton iteration (<= 8; it gives
// up after the second once a correction is above kNewtonContraction of the state, rest_point.cpp)
// and 2n times for the final Jacobian, counted in RestPoint::evaluations.
RestPoint find_rest_point(OdeSystem& loop, double t, const Vector& w, const Vector& scale,
                          double rtol);

}  // namespace ptsim::simulation
