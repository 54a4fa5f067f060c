#include "simulation/tail_turn.hpp"

#include <algorithm>
#include <cmath>

namespace ptsim::simulation {
namespace {

// A crossing of the section farther than this from the start (theta is O(1) on the sphere) is
// on the far side of the orbit, not the return.
constexpr double kReturnDistance = 0.5;

}  // namespace

void TailTurn::start(double sigma, const Vector& y, const Vector& dy) {
  clear();
  points_.push_back({sigma, y, dy});
}

double TailTurn::section(const Vector& y) const {
  const Point& p = points_.front();
  const Eigen::Index n = y.size() - kTheta;
  return (y.tail(n) - p.y.tail(n)).dot(p.dy.tail(n));
}

bool TailTurn::returned(const Vector& y) const {
  if (points_.size() < 3) return false;
  const Eigen::Index n = y.size() - kTheta;
  return section(points_.back().y) < 0 && section(y) >= 0 &&
         (y.tail(n) - points_.front().y.tail(n)).norm() <= kReturnDistance;
}

void TailTurn::close(double sigma, const Vector& y, const Vector& dy) {
  points_.push_back({sigma, y, dy});
  const Point& a = points_.front();
  const Eigen::Index n = y.size() - kTheta;
  period_ = sigma - a.sigma;
  drop_ = a.y[kRho] - y[kRho];
  tau_gain_ = y[kTau] - a.y[kTau];
  closure_ = (y.tail(n) - a.y.tail(n)).cwiseAbs().maxCoeff();
  closed_ = true;
}

double TailTurn::max_rho() const {
  double m = -HUGE_VAL;
  for (const Point& p : points_) m = std::max(m, p.y[kRho]);
  return m;
}

void TailTurn::state(int i, int k, double s, Vector& y) const {
  const Point& a = points_[k];
  const Point& b = points_[k + 1];
  const double h = b.sigma - a.sigma, u = (s - (a.sigma - points_.front().sigma)) / h;
  const double u2 = u * u, u3 = u2 * u;
  const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2,
               h11 = u3 - u2;
  y = h00 * a.y + (h10 * h) * a.dy + h01 * b.y + (h11 * h) * b.dy;
  // tau = tau0 + G (1 - q^i) / (1 - q) + q^i (tau_0(s) - tau0) (tail_turn.hpp).
  const double tau0 = points_.front().y[kTau], qi = std::exp(-i * drop_);
  y[kTau] = tau0 + tau_gain_ * (1.0 - qi) / (1.0 - std::exp(-drop_)) + qi * (y[kTau] - tau0);
  y[kRho] -= i * drop_;
}

}  // namespace ptsim::simulation
