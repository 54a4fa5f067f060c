#pragma once
// Artstein's predictor of the input-delay plant x' = A x + B u(t - tau) (eq. predictor):
//     y(t) = e^{A tau} x(t) + int_{-tau}^0 e^{-A theta} B u(t + theta) dtheta
//          = e^{A tau} x(t) + int_{t - tau}^{t} e^{A (t - s)} B u(s) ds,
// the state the plant will have at t + tau (x(t + tau) = y(t) when q2 = 0), computed from the
// history buffer of u (control_history.hpp; for t < tau the window reaches into [-tau, 0), where
// u = phi, eq. initial_condition).
//
// The integral is a sum over the pieces [a, b] of the history met by [t - tau, t], swept from the
// newest to the oldest with Phi = e^{A (t - b)} carried along (Phi <- Phi e^{A (b - a)}):
//   * constant u = c:  Phi Bd(b - a) c  with the zero-order-hold pair (Ad, Bd) of
//     math::zero_order_hold: exact (to rounding) for piecewise-constant u, singular A included.
//   * smooth (polynomial) u: Gauss-Legendre quadrature with G points (default 8) of
//     e^{A (b - s)} B u(s) on [a, b]: exact for integrands of degree <= 2G - 1, with the error
//       (b - a)^{2G+1} (G!)^4 / ((2G + 1) ((2G)!)^3) sup ||f^{(2G)}||,  f(s) = e^{A(b-s)} B u(s),
//     i.e. for G = 8 about 1.4e-24 (b - a)^17 sup ||f^{(16)}||: below rounding for the pieces of
//     the feedback loop (one CVODE step each, b - a << 1/||A||).
// Every e^{A delta} is a matrix exponential (Eigen, scaling and squaring): the predictor is a
// check of the engine (tests, the delayed simulator's optional self-check), not part of the
// feedback loop's right-hand side, which integrates the predictor's own ODE (eq. system_y,
// delayed_simulator.hpp).

#include "simulation/control_history.hpp"

namespace ptsim::simulation {

class Predictor {
 public:
  static constexpr int kDefaultGaussPoints = 8;

  // Throws math::InputError for a non-square A, B with another row count, non-finite entries,
  // tau < 0 or gauss_points outside 1..32.
  Predictor(const Matrix& A, const Matrix& B, double tau, int gauss_points = kDefaultGaussPoints);

  double tau() const { return tau_; }
  const Matrix& exp_A_tau() const { return eAtau_; }

  // y(t) = e^{A tau} x + int_{t - tau}^t e^{A(t - s)} B u(s) ds. Throws math::InputError if x has
  // the wrong size or the history does not cover [t - tau, t].
  Vector apply(const Eigen::Ref<const Vector>& x, const ControlHistory& history, double t) const;
  // int_{lo}^{hi} e^{A(hi - s)} B u(s) ds over the history (lo <= hi, covered).
  Vector integral(const ControlHistory& history, double lo, double hi) const;

 private:
  Matrix A_, B_, eAtau_;
  double tau_;
  Vector gl_nodes_, gl_weights_;  // Gauss-Legendre on [-1, 1]
};

}  // namespace ptsim::simulation
