#pragma once
// One turn of the polar loop's tail under a matched disturbance, and the turns after it in
// closed form (simulator.cpp, "The tail of matched-disturbance runs").
//
// Near the origin the disturbed loop in regularised time is homogeneous: with A = A0 - B K0
// (A0 of degree -1, homogeneous_coordinates.hpp), the law u = K0 x + c K_T pi(x/c) inside
// ||x/c||_d < 1 (eqs. PT_hom_control_robust, FxT_hom_control) and a matched disturbance B gamma
// with G_d B = B, the sigma-rates of (rho, theta) are
//     rho'   = theta^T P w / (theta^T P G_d theta),   theta' = w - rho' G_d theta,
//     w      = T (A0 theta + B (K_T pi(theta) c / N0 + gamma / N0)),
// which do not depend on rho. With gamma frozen the loop is autonomous in theta: a turn of
// theta from a point back to it lowers rho by a fixed drop D and takes a fixed sigma-period, and
// tau' = e^rho makes turn i's gain in tau q^i times the first's, q = e^-D. So the state of turn
// i >= 0 at an offset s in [0, period] of the recorded turn y_0(s) is
//     rho = rho_0(s) - i D,   theta = theta_0(s),
//     tau = tau_0(0) + G (1 - q^i) / (1 - q) + q^i (tau_0(s) - tau_0(0)),   G = tau_0(period) - tau_0(0).
// The recorded turn is the integrator's steps (their ends, with the dense output's derivative)
// and the return point, between which the state is the cubic Hermite interpolant.

#include <vector>

#include "math/linalg.hpp"

namespace ptsim::simulation {

class TailTurn {
 public:
  using Vector = math::Vector;
  static constexpr int kTau = 0, kRho = 1, kTheta = 2;

  bool recording() const { return !points_.empty(); }
  bool closed() const { return closed_; }
  void clear() {
    points_.clear();
    closed_ = false;
  }
  // Starts a record at (sigma, y) with dy = dy/dsigma there; the return section is the
  // hyperplane through theta(sigma) normal to theta'(sigma).
  void start(double sigma, const Vector& y, const Vector& dy);
  // Adds a step's end.
  void add(double sigma, const Vector& y, const Vector& dy) { points_.push_back({sigma, y, dy}); }
  // The section function (theta - theta_start) . theta'_start at y: it leaves 0 upwards at the
  // start and comes back from below at the return.
  double section(const Vector& y) const;
  // Whether theta at y has come back across the section since the last point (and is near the
  // start: a crossing of the section on the far side of the orbit is not a return).
  bool returned(const Vector& y) const;
  double last_sigma() const { return points_.back().sigma; }
  const Vector& last_state() const { return points_.back().y; }
  const Vector& start_state() const { return points_.front().y; }
  // Closes the record with the return point: afterwards period(), drop(), tau_gain() and
  // state() are the closed form above.
  void close(double sigma, const Vector& y, const Vector& dy);
  double start_sigma() const { return points_.front().sigma; }
  double period() const { return period_; }
  double drop() const { return drop_; }
  double tau_gain() const { return tau_gain_; }
  // max over the record of |theta - theta_start| at the return (the closure of the orbit).
  double closure() const { return closure_; }
  // Largest rho on the record.
  double max_rho() const;
  // The offsets of the record's points in [0, period] (the last one is the return).
  int intervals() const { return static_cast<int>(points_.size()) - 1; }
  double offset(int k) const { return points_[k].sigma - points_.front().sigma; }
  // The state of turn i at offset s (cubic Hermite on interval k, which must contain s).
  void state(int i, int k, double s, Vector& y) const;

 private:
  struct Point {
    double sigma;
    Vector y, dy;
  };
  std::vector<Point> points_;
  bool closed_ = false;
  double period_ = 0, drop_ = 0, tau_gain_ = 0, closure_ = 0;
};

}  // namespace ptsim::simulation
