#pragma once
// Exogenous time signals of the closed loop: the additive disturbance q2(t) of the plant
// (eq. system_q) and the measurement noise q1(t) of the controller's input x_hat = x + q1(t).
//
// Kinds (all vector-valued, dimension `dim`):
//   zero                       q(t) = 0
//   constant  c                q(t) = c
//   sinusoid  a, omega, phi    q(t) = a sin(omega t + phi)          (a is a vector, omega in rad/time)
//   random    held every h     q(t) = xi_k  for t in [k h, (k+1) h), k = floor(t / h) computed
//                              from integer indices; xi_k i.i.d. uniform in [-a, a] or Gaussian
//                              N(0, a^2) per component, drawn from std::mt19937_64 seeded with
//                              `seed` (the same seed gives the same samples on this platform).
// Piecewise-constant signals expose their jump times, k h, through next_breakpoint(): the
// integrator stops there and re-initialises (a jump is a known time, not a root).
// A signal never allocates in value(); random samples are generated ahead in blocks on demand
// by prepare(horizon), which the simulator calls once per run.

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "math/enum_names.hpp"
#include "math/linalg.hpp"

namespace ptsim::plant {

using math::Matrix;
using math::Vector;

// The names as in a scenario file (kind `none` is the zero signal).
enum class SignalKind { zero, constant, sinusoid, random };
inline constexpr math::EnumNames<SignalKind, 4> kSignalKindNames{{{SignalKind::zero, "none"},
                                                                  {SignalKind::constant, "constant"},
                                                                  {SignalKind::sinusoid, "sinusoid"},
                                                                  {SignalKind::random, "random"}}};
inline const char* to_string(SignalKind k) { return math::name_of(kSignalKindNames, k); }
enum class RandomDistribution { uniform, gaussian };
inline constexpr math::EnumNames<RandomDistribution, 2> kRandomDistributionNames{
    {{RandomDistribution::uniform, "uniform"}, {RandomDistribution::gaussian, "gaussian"}}};
inline const char* to_string(RandomDistribution d) { return math::name_of(kRandomDistributionNames, d); }

struct SignalSpec {
  SignalKind kind = SignalKind::zero;
  Vector amplitude;       // constant value (constant), amplitude (sinusoid), a (random)
  double frequency = 0;   // omega, rad per time unit (sinusoid)
  double phase = 0;       // phi, rad (sinusoid)
  double period = 0.01;   // h (random), > 0
  RandomDistribution distribution = RandomDistribution::uniform;
  std::uint64_t seed = 0;
};

class Signal {
 public:
  Signal() = default;
  // Throws math::InputError for a wrong amplitude size, a non-finite value, or period <= 0.
  Signal(const SignalSpec& spec, Eigen::Index dim);

  Eigen::Index dimension() const { return dim_; }
  bool is_zero() const { return spec_.kind == SignalKind::zero; }
  bool piecewise_constant() const {
    return spec_.kind == SignalKind::zero || spec_.kind == SignalKind::constant ||
           spec_.kind == SignalKind::random;
  }
  const SignalSpec& spec() const { return spec_; }

  // Generates the random samples needed on [0, horizon] (no-op for other kinds).
  void prepare(double horizon);
  // q(t) into out (size dim). For random signals t must lie in [0, prepared horizon + period).
  void value(double t, Eigen::Ref<Vector> out) const;
  // The first jump time strictly greater than t, or +infinity.
  double next_breakpoint(double t) const;
  // sup_t ||q(t)||_2 (random uniform: ||a||_2; Gaussian: +infinity).
  double sup_norm() const;

 private:
  SignalSpec spec_;
  Eigen::Index dim_ = 0;
  Matrix samples_;  // dim x K, column k = xi_k
};

// A linear map of a signal: q(t) = M s(t), e.g. the matched disturbance B gamma(t) or a signal
// expressed in other coordinates. Same breakpoints as s.
class MappedSignal {
 public:
  MappedSignal() = default;
  MappedSignal(Matrix M, Signal s) : M_(std::move(M)), s_(std::move(s)), work_(s_.dimension()) {}
  Eigen::Index dimension() const { return M_.rows(); }
  bool is_zero() const { return s_.is_zero(); }
  void prepare(double horizon) { s_.prepare(horizon); }
  void value(double t, Eigen::Ref<Vector> out) const {
    if (s_.is_zero()) {
      out.setZero();
      return;
    }
    s_.value(t, work_);
    out.noalias() = M_ * work_;
  }
  double next_breakpoint(double t) const { return s_.next_breakpoint(t); }
  const Matrix& map() const { return M_; }
  const Signal& source() const { return s_; }

 private:
  Matrix M_;
  Signal s_;
  mutable Vector work_;
};

}  // namespace ptsim::plant
