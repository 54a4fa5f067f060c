#include "simulation/rest_point.hpp"

#include <cmath>
#include <complex>

#include <Eigen/Eigenvalues>

namespace ptsim::simulation {
namespace {

constexpr int kMaxNewtonIterations = 8;
// Newton gives up once a correction after the first is above this fraction of ||w|| (scaled):
// from a state still far from the rest point (the transient's collapse onto it, simulator.cpp "The
// fast regime") its corrections stay ~1 and it failed after all 8 iterations (40 evaluations);
// where it converged, every correction after the first was <= 0.26 (ct and fxt, noise 1e-6
// ||x0|| held 1e-2 on the paper's oscillator). A give-up only defers the rest point to a later
// attempt (Simulator::Run::rest_until): what is accepted, and how, is unchanged.
constexpr double kNewtonContraction = 0.5;
constexpr double kDifferenceStep = 1e-6;

bool field(OdeSystem& loop, double t, const Vector& w, Vector& f, int& evaluations) {
  ++evaluations;
  return loop.rhs(t, w.data(), f.data()) == 0 && f.allFinite();
}

bool jacobian(OdeSystem& loop, double t, const Vector& w, const Vector& scale, Matrix& J,
              int& evaluations) {
  const Eigen::Index n = w.size();
  Vector wp = w, fp(n), fm(n);
  for (Eigen::Index j = 0; j < n; ++j) {
    const double h = kDifferenceStep * scale[j];
    wp[j] = w[j] + h;
    if (!field(loop, t, wp, fp, evaluations)) return false;
    wp[j] = w[j] - h;
    if (!field(loop, t, wp, fm, evaluations)) return false;
    wp[j] = w[j];
    J.col(j) = (fp - fm) / (2.0 * h);
  }
  return J.allFinite();
}

}  // namespace

RestPoint find_rest_point(OdeSystem& loop, double t, const Vector& w, const Vector& scale,
                          double rtol) {
  RestPoint rest;
  const Eigen::Index n = w.size();
  Vector ws = w, f(n);
  Matrix J(n, n);
  const Vector inv_scale = scale.cwiseInverse();
  bool converged = false;
  for (int it = 0; it < kMaxNewtonIterations && !converged; ++it) {
    rest.newton_iterations = it + 1;
    if (!field(loop, t, ws, f, rest.evaluations) ||
        !jacobian(loop, t, ws, scale, J, rest.evaluations))
      return rest;
    const Eigen::PartialPivLU<Matrix> lu(J);
    const Vector dw = lu.solve(f);
    if (!dw.allFinite()) return rest;
    ws -= dw;
    // In the scaled norm (below): every component converged relative to its own size.
    const double correction =
        dw.cwiseProduct(inv_scale).norm() / ws.cwiseProduct(inv_scale).norm();
    if (it > 0 && !(correction <= kNewtonContraction)) return rest;
    converged = correction <= kNewtonTolerance;
  }
  if (!converged || !jacobian(loop, t, ws, scale, J, rest.evaluations)) return rest;
  // In the coordinates z = D^{-1} w, D = diag(scale), every component is O(1) at the rest
  // point's homogeneous size: the eigenvectors' condition and the distance are measured there
  // (in w the components differ by the homogeneous weights, ~1e-7 apart at r* ~ 1e-7, which
  // would make kappa that large).
  const Matrix Js = inv_scale.asDiagonal() * J * scale.asDiagonal();
  const Eigen::EigenSolver<Matrix> es(Js);
  if (es.info() != Eigen::Success) return rest;
  rest.decay_rate = -es.eigenvalues().real().maxCoeff();
  const Eigen::MatrixXcd& V = es.eigenvectors();
  const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(V);
  const auto& sv = svd.singularValues();
  rest.condition = sv[0] / sv[sv.size() - 1];
  rest.distance = (w - ws).cwiseProduct(inv_scale).norm() / ws.cwiseProduct(inv_scale).norm();
  rest.w = ws;
  rest.inv_scale = inv_scale;
  rest.mu = es.eigenvalues();
  rest.V = V;
  rest.V_inv = V.inverse();
  rest.jacobian_norm = Js.norm();
  rest.found = rest.decay_rate > 0 && std::isfinite(rest.condition) &&
               rest.condition * rest.distance <= rtol;
  return rest;
}

Vector RestPoint::linearised(const Vector& w_c, double tau) const {
  const Eigen::VectorXcd z = V_inv * (w_c - w).cwiseProduct(inv_scale).cast<std::complex<double>>();
  const Eigen::VectorXcd e = (mu * tau).array().exp().matrix().cwiseProduct(z);
  const Vector dz = (V * e).real();
  return w + dz.cwiseQuotient(inv_scale);
}

}  // namespace ptsim::simulation
