#pragma once
// Artstein's predictor of the input-delay plant x' = A x + B u(t - tau) (eq. predictor):
//     y(t) = e^{A tau} x(t) + int_{-tau}^0 e^{-A theta} B u(t + theta) dtheta
//          = e^{A tau} x(t) + int_{t - tau}^{t} e^{A (t - s)} B u(s) ds,
// the state the plant will have at t + tau (x(t + tau) = y(t) when q2 = 0), computed from the
// history buffer of u (control_history.hpp; for t < tau the window reaches into [-tau, 0), where
// u = phi, eq. initial_condition).
//
// The integral is a sum over the pieces [a, b] of the history met by [t - tau, t], swept from the
// newest to the oldest with Phi = e^{A (t - b)} carried along (Phi <- Phi e^{A (b - a)}), each
// piece's part exact to rounding for any A (stiff, singular, unstable), by response():
//   u on [lo, hi] is a polynomial of degree d in sigma = (2 s - lo - hi) / (hi - lo) in [-1, 1]
//   (d = 0 for a constant piece, the history's degree p for a smooth one), B u = sum_j g_j sigma^j
//   with the coefficients g_j from the values at the d + 1 Chebyshev points of the first kind
//   (fit(): strictly inside [lo, hi], so no one-sided limit is read), and the chain w_j = sigma^j,
//   dw_j/dsigma = j w_{j-1}, generates the forcing, so
//       x(hi) = e^{A (hi - lo)} x(lo) + int_lo^hi e^{A (hi - s)} B u(s) ds
//   is the top row of one matrix exponential (Van Loan 1978) of
//       [[A (hi - lo), (hi - lo) [g_0, ..., g_d]], [0, 2 N]],   N(j, j - 1) = j,
//   applied to (x(lo), w(-1)), w_j(-1) = (-1)^j: size n + d + 1, no quadrature, no step size
//   from A's spectrum (d = 0 is the zero-order hold of math::zero_order_hold).
//   Rounding: centred monomials amplify the values' rounding by the size of T_d's coefficients,
//   ~(1 + sqrt 2)^d / 2 = 577 at d = 8 (6.7e5 for monomials on [0, 1]), applied to u's variation
//   over [lo, hi] (the coefficients come from differences to one node's value); e^{2 N}'s rows
//   sum to at most 3^d.
// The delayed simulator propagates the plant with the same fit() and response() (delayed_simulator.hpp).

#include <vector>

#include "simulation/control_history.hpp"

namespace ptsim::simulation {

class Predictor {
 public:
  // Throws math::InputError for a non-square A, B with another row count, non-finite entries or
  // tau < 0.
  Predictor(const Matrix& A, const Matrix& B, double tau);

  double tau() const { return tau_; }
  const Matrix& exp_A_tau() const { return eAtau_; }

  // y(t) = e^{A tau} x + int_{t - tau}^t e^{A(t - s)} B u(s) ds. Throws math::InputError if x has
  // the wrong size or the history does not cover [t - tau, t].
  Vector apply(const Eigen::Ref<const Vector>& x, const ControlHistory& history, double t) const;
  // int_{lo}^{hi} e^{A(hi - s)} B u(s) ds over the history (lo <= hi, covered).
  Vector integral(const ControlHistory& history, double lo, double hi) const;
  // G (n x (d + 1)): the coefficients g_j of the degree-d interpolant of B u(s) over [lo, hi]
  // (lo < hi inside the history, unchecked) in sigma = (2 s - lo - hi) / (hi - lo), through the
  // d + 1 Chebyshev points of the first kind (the history's values there, Side::right). Returns
  // the largest ||B u - interpolant||_inf at the d midpoints between the nodes and at lo+ and hi-
  // (0 for d = 0: only the value at the middle is read). `componentwise`, if given, receives that
  // largest deviation per component of B u (n entries; zero for d = 0).
  double fit(const ControlHistory& history, double lo, double hi, int d, Matrix& G,
             Vector* componentwise = nullptr) const;
  // E = e^{A len} and f = int_0^len e^{A (len - r)} sum_j g_j sigma(r)^j dr, sigma = 2 r / len - 1,
  // for the columns g_j of G: x(lo + len) = E x(lo) + f.
  void response(double len, const Matrix& G, Matrix& E, Vector& f) const;
  // B u at sigma in [-1, 1] of the polynomial with coefficients G (Horner).
  static void polynomial(const Matrix& G, double sigma, Eigen::Ref<Vector> out);

 private:
  Matrix A_, B_, eAtau_;
  double tau_;
  // Per degree d (set on first use): the d + 1 first-kind Chebyshev nodes in [-1, 1] and the
  // inverse of their Vandermonde matrix sigma_k^j (values -> centred monomial coefficients).
  struct Fit {
    Vector nodes;
    Matrix vandermonde_inv;
  };
  const Fit& fit_of(int d) const;
  mutable std::vector<Fit> fits_;
  mutable Matrix augmented_, values_, G_;
  mutable Vector u_, bu_, p_;
};

}  // namespace ptsim::simulation
