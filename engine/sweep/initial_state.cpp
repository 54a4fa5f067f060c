#include "sweep/initial_state.hpp"

#include <cmath>

#include "simulation/seeds.hpp"

namespace ptsim::sweep {

std::uint64_t SplitMix64::next() {
  std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

double SplitMix64::uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

double SplitMix64::normal() {
  constexpr double kTwoPi = 6.283185307179586476925286766559;
  const double u1 = uniform(), u2 = uniform();
  return std::sqrt(-2.0 * std::log(1.0 - u1)) * std::cos(kTwoPi * u2);  // 1 - u1 in (0, 1]
}

InitialStateSampler::InitialStateSampler(const InitialStateDistribution& distribution,
                                         const math::Matrix& PT)
    : d_(distribution), PT_(PT) {
  const Eigen::Index n = PT.rows();
  math::require_shape(PT, n, n, "initial state sampler: P_T");
  Eigen::LLT<math::Matrix> llt(PT);
  if (llt.info() != Eigen::Success)
    throw math::InputError("initial state sampler: P_T is not positive definite");
  const math::Matrix L = llt.matrixL();
  L_inv_T_ = L.transpose().triangularView<Eigen::Upper>().solve(math::Matrix::Identity(n, n));
  for (const auto& v : d_.directions) math::require_shape(v, n, 1, "sweep.initial_state.directions");
}

double InitialStateSampler::norm(const math::Vector& x) const {
  return d_.norm == DirectionNorm::euclidean ? x.norm() : math::quadratic_norm(PT_, x);
}

math::Vector InitialStateSampler::sample(std::uint64_t run_seed, std::uint64_t index_in_cell) const {
  const Eigen::Index n = PT_.rows();
  SplitMix64 rng(simulation::mix_seed(run_seed, kInitialStateStream));
  math::Vector v(n);
  if (d_.direction == DirectionKind::list) {
    const math::Vector& dk = d_.directions[index_in_cell % d_.directions.size()];
    v = dk / norm(dk);
  } else {
    math::Vector z(n);
    double zz = 0;
    do {  // ||z|| = 0 has probability 0 (and needs every normal to be exactly 0)
      for (Eigen::Index i = 0; i < n; ++i) z[i] = rng.normal();
      zz = z.norm();
    } while (!(zz > 0));
    z /= zz;
    v = d_.norm == DirectionNorm::euclidean ? z : math::Vector(L_inv_T_ * z);
  }
  double m = d_.magnitude_min;
  if (d_.magnitude == MagnitudeKind::log_uniform && d_.magnitude_max > d_.magnitude_min) {
    const double a = std::log(d_.magnitude_min), b = std::log(d_.magnitude_max);
    m = std::exp(a + rng.uniform() * (b - a));
  }
  return m * v;
}

}  // namespace ptsim::sweep
