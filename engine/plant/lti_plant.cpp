#include "plant/lti_plant.hpp"

#include <sstream>

namespace ptsim::plant {

LtiPlant::LtiPlant(Matrix A, Matrix B, MappedSignal disturbance)
    : A_(std::move(A)), B_(std::move(B)), q2_(std::move(disturbance)) {
  const Eigen::Index n = A_.rows();
  math::require_shape(A_, n, n, "A");
  math::require_shape(B_, n, -1, "B");
  math::require_finite(A_, "A");
  math::require_finite(B_, "B");
  // A zero disturbance may be a default-constructed MappedSignal (dimension 0): it is never
  // evaluated as a product, so its size is irrelevant. Any other must map into R^n, and its map
  // must accept the source signal (MappedSignal's constructor does not check this).
  if (!q2_.is_zero()) {
    if (q2_.dimension() != n) {
      std::ostringstream msg;
      msg << "disturbance: expected dimension " << n << ", got " << q2_.dimension();
      throw math::InputError(msg.str());
    }
    math::require_shape(q2_.map(), n, q2_.source().dimension(), "disturbance map");
    math::require_finite(q2_.map(), "disturbance map");
  }
  q_.resize(n);
}

void LtiPlant::derivative(double t, const Eigen::Ref<const Vector>& x,
                          const Eigen::Ref<const Vector>& u, Eigen::Ref<Vector> dx) const {
  const Eigen::Index n = A_.rows();
  if (x.size() != n || u.size() != B_.cols() || dx.size() != n) {
    std::ostringstream msg;
    msg << "LtiPlant::derivative: expected x, u, dx of sizes " << n << ", " << B_.cols() << ", "
        << n << ", got " << x.size() << ", " << u.size() << ", " << dx.size();
    throw math::InputError(msg.str());
  }
  dx.noalias() = A_ * x;
  dx.noalias() += B_ * u;
  if (!q2_.is_zero()) {
    q2_.value(t, q_);
    dx += q_;
  }
}

}  // namespace ptsim::plant
