#include "plant/signal.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>
#include <stdexcept>

#include "math/constants.hpp"

namespace ptsim::plant {

namespace {

// prepare() refuses to hold more than this many samples (dim * K doubles, 400 MB): a horizon/period
// ratio that large is a configuration error (e.g. a period in the wrong unit), and failing with a
// message beats an out-of-memory kill in the middle of a sweep.
constexpr double kMaxSamples = 5e7;

void require_finite_number(double v, const char* name) {
  if (std::isfinite(v)) return;
  std::ostringstream msg;
  msg << name << ": expected a finite number, got " << v;
  throw math::InputError(msg.str());
}

void require_out_size(Eigen::Index got, Eigen::Index expected, const char* who) {
  if (got == expected) return;
  std::ostringstream msg;
  msg << who << ": expected out of size " << expected << ", got " << got;
  throw math::InputError(msg.str());
}

double hold_index(double t, double h) {
  // k = floor(t / h), corrected so that k h <= t < (k + 1) h holds for the products k h as they
  // are computed in double precision: t / h may round across an integer (t = 29 * 0.01 = 0.29
  // gives t / h = 28.999999999999996; 68 of k = 1..1000 do so for h = 0.01), and the integrator
  // stops at the breakpoint (k + 1) h as computed by next_breakpoint(). With the correction,
  // value() at a breakpoint returns the new sample, and the breakpoint after t is always
  // (k + 1) h > t: the jump times are exactly the products k * h (integer sample indices, not
  // accumulated sums).
  double k = std::floor(t / h);
  if ((k + 1.0) * h <= t) {
    k += 1.0;
  } else if (k * h > t) {
    k -= 1.0;
  }
  return k;
}

}  // namespace

Signal::Signal(const SignalSpec& spec, Eigen::Index dim) : spec_(spec), dim_(dim) {
  if (dim < 0) {
    std::ostringstream msg;
    msg << "signal dimension: expected a size >= 0, got " << dim;
    throw math::InputError(msg.str());
  }
  // A zero signal has no amplitude; an empty one is accepted (the default spec), a non-empty one
  // must still have the right size, so that a mis-sized field in a scenario file is not silently
  // ignored when the kind is switched back on.
  const bool amplitude_optional = spec.kind == SignalKind::zero && spec.amplitude.size() == 0;
  if (!amplitude_optional && spec.amplitude.size() != dim) {
    std::ostringstream msg;
    msg << "amplitude: expected " << dim << " entries, got " << spec.amplitude.size();
    throw math::InputError(msg.str());
  }
  for (Eigen::Index i = 0; i < spec.amplitude.size(); ++i) {
    if (!std::isfinite(spec.amplitude(i))) {
      std::ostringstream msg;
      msg << "amplitude: entry " << i + 1 << " is " << spec.amplitude(i)
          << ", expected a finite number";
      throw math::InputError(msg.str());
    }
    // uniform(-a, a) needs a >= 0 (std::uniform_real_distribution requires min <= max), and a
    // standard deviation is >= 0: a negative random amplitude is a sign error in the input.
    if (spec.kind == SignalKind::random && spec.amplitude(i) < 0.0) {
      std::ostringstream msg;
      msg << "amplitude: entry " << i + 1 << " is " << spec.amplitude(i)
          << ", expected a value >= 0 for a random signal";
      throw math::InputError(msg.str());
    }
  }
  require_finite_number(spec.frequency, "frequency");
  require_finite_number(spec.phase, "phase");
  if (!(spec.period > 0.0) || !std::isfinite(spec.period)) {
    std::ostringstream msg;
    msg << "period: expected a finite number > 0, got " << spec.period;
    throw math::InputError(msg.str());
  }
}

void Signal::prepare(double horizon) {
  if (spec_.kind != SignalKind::random) return;
  if (!(horizon >= 0.0) || !std::isfinite(horizon)) {
    std::ostringstream msg;
    msg << "horizon: expected a finite number >= 0, got " << horizon;
    throw math::InputError(msg.str());
  }
  // K = floor(horizon / h) + 2 columns: indices 0..floor(horizon/h) cover [0, horizon], and one
  // more covers the rounding of hold_index at t = horizon and the interval [horizon, horizon + h).
  const double columns = std::floor(horizon / spec_.period) + 2.0;
  if (columns * static_cast<double>(std::max<Eigen::Index>(dim_, 1)) > kMaxSamples) {
    std::ostringstream msg;
    msg << "period: horizon " << horizon << " / period " << spec_.period << " needs " << columns
        << " random samples of dimension " << dim_ << ", more than the limit of " << kMaxSamples
        << " values";
    throw math::InputError(msg.str());
  }
  const auto K = static_cast<Eigen::Index>(columns);
  samples_.resize(dim_, K);

  // Column by column, component by component, from one engine: the first columns do not depend
  // on the horizon (a longer run replays a shorter one's noise), and the sequence is fixed by the
  // C++ standard for mt19937_64. One distribution object per kind for the whole block: the
  // Gaussian's second polar-method value is then used, not thrown away. N(0, a_i^2) is drawn as
  // a_i z, z ~ N(0, 1) (what std::normal_distribution(0, a_i) computes, and defined for a_i = 0).
  std::mt19937_64 engine(spec_.seed);
  if (spec_.distribution == RandomDistribution::uniform) {
    std::uniform_real_distribution<double> uniform;
    using Param = std::uniform_real_distribution<double>::param_type;
    for (Eigen::Index k = 0; k < K; ++k)
      for (Eigen::Index i = 0; i < dim_; ++i) {
        const double a = spec_.amplitude(i);
        samples_(i, k) = uniform(engine, Param(-a, a));
      }
  } else {
    std::normal_distribution<double> standard(0.0, 1.0);
    for (Eigen::Index k = 0; k < K; ++k)
      for (Eigen::Index i = 0; i < dim_; ++i)
        samples_(i, k) = spec_.amplitude(i) * standard(engine);
  }
}

void Signal::value(double t, Eigen::Ref<Vector> out) const {
  require_out_size(out.size(), dim_, "Signal::value");
  switch (spec_.kind) {
    case SignalKind::zero:
      out.setZero();
      return;
    case SignalKind::constant:
      out = spec_.amplitude;
      return;
    case SignalKind::sinusoid:
      out = std::sin(spec_.frequency * t + spec_.phase) * spec_.amplitude;
      return;
    case SignalKind::random: {
      if (samples_.cols() == 0)
        throw std::logic_error("Signal::value: random signal used before prepare(horizon)");
      if (std::isnan(t)) {
        out.setConstant(kNaN);
        return;
      }
      // Clamped: t slightly below 0 (an integrator's trial point) uses xi_0, and t beyond the
      // prepared range uses the last sample rather than reading out of bounds.
      const double k = std::clamp(hold_index(t, spec_.period), 0.0,
                                  static_cast<double>(samples_.cols() - 1));
      out = samples_.col(static_cast<Eigen::Index>(k));
      return;
    }
  }
}

double Signal::next_breakpoint(double t) const {
  if (spec_.kind != SignalKind::random) return kInf;  // constant and zero never jump
  if (!(t < kInf)) return kInf;                       // NaN or +inf
  return (hold_index(t, spec_.period) + 1.0) * spec_.period;
}

double Signal::sup_norm() const {
  switch (spec_.kind) {
    case SignalKind::zero:
      return 0.0;
    case SignalKind::constant:
      return spec_.amplitude.norm();
    case SignalKind::sinusoid:
      // omega = 0 is the constant a sin(phi); otherwise |sin| reaches 1.
      return spec_.frequency == 0.0 ? spec_.amplitude.norm() * std::abs(std::sin(spec_.phase))
                                    : spec_.amplitude.norm();
    case SignalKind::random:
      if (spec_.distribution == RandomDistribution::uniform) return spec_.amplitude.norm();
      return spec_.amplitude.isZero(0.0) ? 0.0 : kInf;
  }
  return kNaN;
}

}  // namespace ptsim::plant
