#pragma once
// Initial states of sweep runs: x0 = m v with a direction v on the unit sphere of the chosen norm
// and a magnitude m = ||x0|| in that norm (sweep_spec.hpp: InitialStateDistribution), drawn from
// the run's seed only, so that run i's x0 never depends on the thread or rank that computes it.
//
// Random numbers (portable, no std:: distribution, whose algorithms are implementation-defined):
// a SplitMix64 sequence started at simulation::mix_seed(run_seed, kInitialStateStream);
// uniform u in [0, 1) = (next() >> 11) 2^-53; standard normal by Box-Muller,
// z = sqrt(-2 ln(1 - u1)) cos(2 pi u2) (two uniforms per normal, the sine is not used).
//   sphere, euclidean:  v = z / ||z||_2,  z ~ N(0, I_n): uniform on the Euclidean unit sphere.
//   sphere, PT:         v = L^{-T} w, w = z / ||z||_2, P_T = L L^T (Cholesky): v^T P_T v = 1, the
//                       image of the uniform distribution under a linear map onto the ellipsoid.
//   list:               v = d_k / ||d_k|| (chosen norm), d_k = directions[k mod size], k = the
//                       run's index within its cell (no random numbers used).
//   magnitude fixed:        m = magnitude_min;
//   magnitude log_uniform:  m = exp(ln a + u (ln b - ln a)), u uniform, [a, b] = [min, max]
//                           (drawn after the direction's normals).

#include <cstdint>

#include "math/linalg.hpp"
#include "sweep/sweep_spec.hpp"

namespace ptsim::sweep {

// The stream of the initial state's random numbers (distinct from simulation::SeedStream's).
inline constexpr std::uint64_t kInitialStateStream = 0x78300000ull;  // "x0"

// SplitMix64 (Steele, Lea, Flood 2014): a 64-bit generator with a 64-bit state.
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next();
  double uniform();   // [0, 1), 53 bits
  double normal();    // Box-Muller, see above
 private:
  std::uint64_t state_;
};

class InitialStateSampler {
 public:
  // PT: the design's P_T (n x n, symmetric positive definite). Throws math::InputError for a
  // wrong size or a P_T that is not positive definite.
  InitialStateSampler(const InitialStateDistribution& distribution, const math::Matrix& PT);
  // x0 of the run with seed `run_seed`, run `index_in_cell` of its cell.
  math::Vector sample(std::uint64_t run_seed, std::uint64_t index_in_cell) const;
  // ||x|| in the distribution's norm.
  double norm(const math::Vector& x) const;

 private:
  InitialStateDistribution d_;
  math::Matrix PT_, L_inv_T_;  // L^{-T}
};

}  // namespace ptsim::sweep
