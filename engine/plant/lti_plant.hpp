#pragma once
// The plant of the paper, eq. mainsystem with tau = 0 and eq. system_q:
//   x' = A x + B u + q2(t),
// q2 an additive disturbance: zero, matched B gamma(t) (gamma in R^m), or a general vector signal.
// The plant knows nothing of the controller or the integrator: it evaluates its right-hand side.

#include "plant/signal.hpp"

namespace ptsim::plant {

class LtiPlant {
 public:
  // Throws math::InputError for wrong sizes or non-finite entries.
  LtiPlant(Matrix A, Matrix B, MappedSignal disturbance);

  Eigen::Index state_dimension() const { return A_.rows(); }
  Eigen::Index input_dimension() const { return B_.cols(); }
  const Matrix& A() const { return A_; }
  const Matrix& B() const { return B_; }
  const MappedSignal& disturbance() const { return q2_; }
  MappedSignal& disturbance() { return q2_; }

  // dx = A x + B u + q2(t). No allocation.
  void derivative(double t, const Eigen::Ref<const Vector>& x, const Eigen::Ref<const Vector>& u,
                  Eigen::Ref<Vector> dx) const;
  // q2(t) alone.
  void disturbance_value(double t, Eigen::Ref<Vector> out) const { q2_.value(t, out); }

 private:
  Matrix A_, B_;
  MappedSignal q2_;
  mutable Vector q_;
};

}  // namespace ptsim::plant
