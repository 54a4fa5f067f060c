#pragma once
// The exact solution of a closed loop that is linear and time-invariant between known times
// (lin and linear for the whole run, tv after its freeze), under piecewise-constant and
// sinusoidal forcing:
//     x' = A_cl x + b + sum_k g_k sin(omega_k t + phi_k),   A_cl = A + B K,
//     b = B K q1 + q2 (the held parts of q1, q2, constant between their jumps),
//     g_k sin(omega_k t + phi_k) the sinusoidal ones (B K q1 for the noise, q2 for the disturbance).
// Each sinusoid is the output of its harmonic oscillator S_k = g_k sin(.), C_k = g_k cos(.),
// S_k' = omega_k C_k, C_k' = -omega_k S_k, so over a stretch of length dt from t0 the loop is
// autonomous in z = (x, b, S_1, C_1, ...) and
//     x(t0 + dt) = E(dt) x(t0) + F(dt) u(t0),   u(t0) = (b, S_1(t0), C_1(t0), ...)
// (the forcing vector, n (1 + 2 m) entries for m sinusoids: forcing()), E = e^{A_cl dt}, F the
// top-right block of the exponential of the augmented matrix
//     [[A_cl, I, I, 0, ...], [0, 0, 0, 0, ...], [0, 0, 0, omega_1 I, ...], [0, 0, -omega_1 I, 0, ...], ...] dt
// (math::zero_order_hold of the loop augmented with the oscillators, Van Loan 1978), exact for
// sin and cos over any dt, and with identity couplings one pair serves every value of b and
// every amplitude and phase; a singular A_cl or a resonant omega_k needs no inverse. Without
// sinusoids this is the pair of [[A_cl, I], [0, 0]]. The exponential is taken of A_cl balanced
// by a diagonal similarity of powers of 2 (Parlett-Reinsch; the oscillator blocks act on each
// component alone, so the same D balances them): the frozen tv gain makes A_cl graded
// (entries from 1 to ~1/tv_freeze_fraction^2), where scaling and squaring of A_cl itself loses
// ~11 digits.
//
// Why: integrated step by step, the time-varying baseline after its freeze (the gain frozen at
// ~1/tv_freeze_fraction times its initial size, A_cl's eigenvalues ~1e6/T at the default freeze)
// starts a transient that fast at every jump of a held input, which cost CVODE thousands of
// steps per held value or a corrector failure (under a held noise with a sinusoidal disturbance:
// CV_CONV_FAILURE in 133 of the robustness study's 32,000 runs); the exponential has no step size
// to collapse.
//
// Pairs are cached per distinct dt (the hold period and the sub-steps of a hold recur in every
// hold; kCacheSize entries, replaced round robin), so a hold costs matrix-vector products only.
// The propagator is built once per simulator (the gain and the sinusoids are the same in every
// run) and is not thread-safe (one per simulator, as the CVODE memory).
//
// Sub-steps (substep()): within a stretch of constant b the run reports what the physical phase
// reports at each step (statistics at its end, epsilon-crossings of ||x/||x0||_d between its
// ends). They follow the loop's own time scales: from 1/(8 rho(A_cl)) after a jump, doubling
// with the time since the jump, at most 1/kSubstepsPerTurn of a turn of the fastest rotation
// of A_cl and of the fastest sinusoid, and the slowest decay time; once x is at its rest point
// (rest_point(): x* = -A_cl^{-1} b, plus the periodic response to the sinusoids) to kAtRest or,
// without sinusoids, to the sub-steps' own rounding floor there (rest_floor()), the sub-steps
// are rest_substep() (the rest of the stretch without sinusoids, x* + E (x - x*):
// advance_at_rest(); with them 1/kSubstepsPerTurn of a forcing period, so the statistics see
// the periodic orbit).

#include <vector>

#include "math/linalg.hpp"

namespace ptsim::simulation {

using math::Matrix;
using math::Vector;

class LinearSegmentPropagator {
 public:
  static constexpr std::size_t kCacheSize = 32;
  // The rest point counts as reached when ||x - x*|| <= kAtRest ||x*|| (norms in the balanced
  // coordinates D^{-1} x, below): 1e3 ulp, above the rounding the products E x + F b leave at
  // the rest point (~1e-16, so a stricter test would never pass), below any printed digit; or
  // within the floor those products settle at, where that is higher (rest_floor(): 2.0e-13 on
  // rand04_stiff's frozen tv loop, whose every held value was sub-stepped to its end before).
  static constexpr double kAtRest = 1e-13;
  // Sub-steps per turn of a rotation (a forcing period 2 pi / |omega_k|, an oscillation of the
  // transient 2 pi / |Im lambda|): the statistics (sup ||x||, max |u|) taken at sub-step ends see
  // an oscillation within 1 - cos(pi / 64) = 1.2e-3 of its peak. A quarter turn missed the
  // overshoot of the frozen tv loop's transient (~7 % of a jump) by up to 1.05 % of sup ||x||.
  static constexpr double kSubstepsPerTurn = 64;
  // The largest degree of a polynomial forcing: the monomial coefficients of an interpolant on
  // [0, 1] at Chebyshev-Lobatto nodes amplify rounding by ~(3 + sqrt 8)^p / 2 (the size of the
  // shifted Chebyshev polynomial's coefficients): 1e5 at p = 7, 1e-11 of the forcing.
  static constexpr int kMaxDegree = 7;

  // A sinusoidal forcing g sin(omega t + phi) (g in the coordinates of A_cl).
  struct Sinusoid {
    Vector g;
    double omega = 0, phi = 0;
  };

  // A_cl (n x n, finite) and the sinusoids (g of size n, all finite). Throws math::InputError
  // otherwise.
  explicit LinearSegmentPropagator(Matrix A_cl, std::vector<Sinusoid> sinusoids = {});
  // The loop x' = A_cl x + b(t) with a held part that grows exponentially per component,
  // b(t0 + dt) = e^{mu dt} .* b(t0) (mu of size n, finite; no sinusoids): the pair is the top
  // row of the exponential of [[A_cl, I], [0, diag(mu)]] dt, and there is no rest point. The
  // time-varying baseline before its freeze in the time s = -ln(1 - t/T) and the dilated
  // measurement z = d(s) x_hat (simulator.cpp, "The time-varying baseline before its freeze"):
  // A_cl = G_d + T (A0 + B K_T), mu = lambda - 1.
  // With degree p > 0 the held part is an exponential times a polynomial, b(t0 + tau) =
  // e^{mu tau} .* sum_j b_j tau^j / j! (the forcing vector u = (b_0, ..., b_p), n (p + 1)
  // entries): the pair is the top row of the exponential of the Jordan chain
  //     [[A_cl, I, 0, ..., 0], [0, diag(mu), I, ...], ..., [0, ..., diag(mu)]] dt,
  // exact for that forcing (v_j' = mu .* v_j + v_{j+1} gives v_0 = b). The tv baseline before its
  // freeze under a smooth (sinusoidal) q2: its forcing T e^{(lambda - 1) s} .* phi(s), phi(s) =
  // q2(t(s)) - A q1, is interpolated per sub-step in s by polynomial_forcing() (simulator.cpp,
  // "The time-varying baseline before its freeze").
  LinearSegmentPropagator(Matrix A_cl, Vector forcing_rates, int degree = 0);

  // Degree p of the polynomial forcing (0: b itself, or no forcing rates).
  int degree() const { return degree_; }
  // The p + 1 interpolation nodes of polynomial_forcing() on [0, h]: Chebyshev-Lobatto,
  // h (1 - cos(pi k / p)) / 2, k = 0..p (the ends included, so b(t0) is the forcing itself).
  double node(int k, double h) const { return h * nodes_[k]; }
  // u = (b_0, ..., b_p) of the polynomial through the columns of `values` (n x (p + 1), the
  // forcing's polynomial factor at node(k, h)).
  void polynomial_forcing(double h, const Matrix& values, Eigen::Ref<Vector> u) const;
  // The polynomial sum_j b_j tau^j / j! of u at tau (the check of the interpolation).
  void polynomial_value(double tau, const Eigen::Ref<const Vector>& u, Eigen::Ref<Vector> out) const;

  const Matrix& matrix() const { return A_cl_; }
  Eigen::Index dimension() const { return A_cl_.rows(); }
  // Entries of the forcing vector u: n (1 + 2 m).
  Eigen::Index forcing_dimension() const {
    return A_cl_.rows() * (1 + 2 * sinusoids() + degree_);
  }
  Eigen::Index sinusoids() const { return static_cast<Eigen::Index>(sinusoids_.size()); }

  // The forcing vector at t under the held part b: u = (b, g_k sin(omega_k t + phi_k),
  // g_k cos(omega_k t + phi_k), ...) into `u` (size forcing_dimension()).
  void forcing(double t, const Eigen::Ref<const Vector>& b, Eigen::Ref<Vector> u) const;

  // out = x(t0 + dt) = E(dt) x + F(dt) u, u the forcing vector at t0, the pair cached per dt.
  // `out` may not alias x or u.
  void advance(double dt, const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
               Eigen::Ref<Vector> out);
  // The same without touching the cache (points inside a sub-step: crossings, observer nodes).
  void evaluate(double dt, const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                Eigen::Ref<Vector> out) const;

  // The rest point at the time u is taken, into `out`: x* = -A_cl^{-1} b plus the periodic
  // response Re((i omega_k - A_cl)^{-1}) S_k + Im((i omega_k - A_cl)^{-1}) C_k of each sinusoid
  // (the solution all others approach); false (out untouched) if A_cl is singular or an omega_k
  // resonant (i omega_k an eigenvalue, to the pivots' test).
  bool rest_point(const Eigen::Ref<const Vector>& u, Eigen::Ref<Vector> out) const;
  // ||D^{-1} v||: the balanced norm of the at-rest test.
  double balanced_norm(const Eigen::Ref<const Vector>& v) const { return v.cwiseQuotient(D_).norm(); }
  // Whether x is at the rest point `rest`: ||x - rest|| <= max(kAtRest ||rest||, floor) in the
  // balanced norm, `floor` from rest_floor() (0: kAtRest alone).
  bool at_rest(const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& rest,
               double floor = 0.0) const;
  // The distance from the rest point below which sub-steps of dt cannot bring x, times
  // kRestFloorMargin: the rounded map x -> fl(E x + F u) has its fixed point y = (I - E)^{-1} r
  // from `rest` (r = fl(E rest + F u) - rest, its rounding there), so the sub-stepped state
  // settles at ||y|| <= ||(I - E)^{-1}|| ||r|| (balanced norms; the gain cached with the pair).
  // Measured on the frozen tv loop of rand04_stiff (1/64 turn, 3.6e8 rad per T): ||r|| =
  // 1.4e-16..1.9e-16 ||rest||, the gain 2,769, the floor the state settled at 2.04e-13 ||rest||
  // (= ||(I - E)^{-1} r|| to 3 digits, traced) = 0.49 gain ||r|| in each of 10 held values.
  double rest_floor(double dt, const Eigen::Ref<const Vector>& rest,
                    const Eigen::Ref<const Vector>& u);
  // Margin over the gain's bound: 8x the measured 0.49; the state is then declared at rest at
  // most ~4 gain ||r|| from the rest point (1.6e-12 ||rest|| on rand04_stiff, below any printed
  // digit), and once at rest the remainder is exact whatever the distance (advance_at_rest()).
  static constexpr double kRestFloorMargin = 4;
  // out = rest + E(dt) (x - rest): the solution from x at a rest point of the held b without
  // sinusoids (E rest + F b = rest in exact arithmetic), without F's rounding at long dt (F b
  // carries 1.2e-10 of ||rest|| over a held value's remainder ~1e-2 T on rand04_stiff's frozen tv
  // loop, measured; E (x - rest) only the rounding of a vanishing transient). `out` may not
  // alias x or rest.
  void advance_at_rest(double dt, const Eigen::Ref<const Vector>& x,
                       const Eigen::Ref<const Vector>& rest, Eigen::Ref<Vector> out);
  // The same at a point inside a step, without touching the cache.
  void evaluate_at_rest(double dt, const Eigen::Ref<const Vector>& x,
                        const Eigen::Ref<const Vector>& rest, Eigen::Ref<Vector> out) const;
  // The next sub-step's length (see above), `since_jump` the time since b last changed.
  double substep(double since_jump) const;
  // The sub-step once at rest: +infinity (the rest of the stretch) without sinusoids.
  double rest_substep() const { return h_forcing_; }

  // Spectral data of A_cl the sub-steps follow: rho(A_cl), max |Im lambda|, min |Re lambda|
  // over the modes with Re lambda != 0 (0 if none: no decay time caps the sub-steps).
  double spectral_radius() const { return rho_; }
  double fastest_rotation() const { return omega_; }
  double slowest_decay() const { return decay_; }

 private:
  struct Pair {
    double dt;
    Matrix E, F;
    double floor_gain = -1;  // ||(I - D^{-1} E D)^{-1}||_2 (rest_floor()), -1 until needed
  };
  Pair& pair(double dt);
  Pair compute(double dt) const;

  Matrix A_cl_, A_balanced_;  // A_balanced_ = D^{-1} A_cl D, D = diag(D_) (powers of 2)
  std::vector<Sinusoid> sinusoids_;
  Vector forcing_rates_;  // mu (empty: a held b constant between jumps)
  int degree_ = 0;
  Vector nodes_;             // the interpolation nodes on [0, 1] (degree_ > 0)
  Matrix vandermonde_inv_;   // inverse of x_k^j at the nodes: monomial coefficients on [0, 1]
  Vector D_;
  Eigen::PartialPivLU<Matrix> lu_;
  // Per sinusoid [Re, Im] of (i omega_k - A_cl)^{-1} (n x 2n), for the periodic rest point.
  std::vector<Matrix> periodic_response_;
  bool invertible_ = false;
  double rho_ = 0, omega_ = 0, decay_ = 0, h_min_ = 0, h_max_ = 0, h_forcing_ = 0;
  std::vector<Pair> cache_;
  std::size_t victim_ = 0;
  Vector scratch_;  // n entries: rest_floor(), advance_at_rest() (no allocation per call)
};

}  // namespace ptsim::simulation
