#include "simulation/integrator.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "simulation/sundials_state.hpp"

namespace ptsim::simulation {
namespace {

// CVODE's vector operations on the loops' few components (issue 17: cheaper steps). With n <= ~10
// the work of a step is CVODE's calls, not arithmetic: the Nordsieck predictor alone makes
// q (q + 1) / 2 linear sums a step (36 at order 8), and NVECTOR_SERIAL's N_VLinearSum reaches its
// loop through a chain of special cases and a second call (~160 instructions for 4 components,
// callgrind). These are the same operations with the same arithmetic in every case (the products
// by +-1 that the special cases skip are exact, and the cases a = b, a = -b keep their factored
// form c (x + y), c (x - y)), so every result is bit for bit NVECTOR_SERIAL's; only the calls
// are fewer. A scale-add of several vectors and NVECTOR_SERIAL's fused linear combination replace
// CVODE's loops of linear sums in the step's completion and the dense output (the same sums in the
// same order).

// z += a x, a = +-1 as an addition or a subtraction.
void add_multiple(realtype a, const realtype* x, realtype* z, sunindextype n) {
  if (a == 1.0)
    for (sunindextype i = 0; i < n; ++i) z[i] += x[i];
  else if (a == -1.0)
    for (sunindextype i = 0; i < n; ++i) z[i] -= x[i];
  else
    for (sunindextype i = 0; i < n; ++i) z[i] += a * x[i];
}

void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z) {
  const sunindextype n = NV_LENGTH_S(z);
  const realtype* xd = NV_DATA_S(x);
  const realtype* yd = NV_DATA_S(y);
  realtype* zd = NV_DATA_S(z);
  if (b == 1.0 && z == y) return add_multiple(a, xd, zd, n);
  if (a == 1.0 && z == x) return add_multiple(b, yd, zd, n);
  if (a == 1.0 && b == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] + yd[i];
  } else if (a == 1.0 && b == -1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i] - yd[i];
  } else if (a == -1.0 && b == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = yd[i] - xd[i];
  } else if (a == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = b * yd[i] + xd[i];
  } else if (b == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + yd[i];
  } else if (a == -1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = b * yd[i] - xd[i];
  } else if (b == -1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] - yd[i];
  } else if (a == b) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] + yd[i]);
  } else if (a == -b) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * (xd[i] - yd[i]);
  } else {
    for (sunindextype i = 0; i < n; ++i) zd[i] = a * xd[i] + b * yd[i];
  }
}

void scale(realtype c, N_Vector x, N_Vector z) {
  const sunindextype n = NV_LENGTH_S(z);
  const realtype* xd = NV_DATA_S(x);
  realtype* zd = NV_DATA_S(z);
  if (z == x) {
    for (sunindextype i = 0; i < n; ++i) zd[i] *= c;
  } else if (c == 1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = xd[i];
  } else if (c == -1.0) {
    for (sunindextype i = 0; i < n; ++i) zd[i] = -xd[i];
  } else {
    for (sunindextype i = 0; i < n; ++i) zd[i] = c * xd[i];
  }
}

// Z_k = a_k x + Y_k for k < count (Y_k += a_k x where Z is Y): the completion of every step.
int scale_add_multi(int count, realtype* a, N_Vector x, N_Vector* Y, N_Vector* Z) {
  if (count < 1) return -1;
  if (count == 1) {
    linear_sum(a[0], x, 1.0, Y[0], Z[0]);
    return 0;
  }
  const sunindextype n = NV_LENGTH_S(x);
  const realtype* xd = NV_DATA_S(x);
  for (int k = 0; k < count; ++k) {
    const realtype* yd = NV_DATA_S(Y[k]);
    realtype* zd = NV_DATA_S(Z[k]);
    if (Y == Z)
      for (sunindextype i = 0; i < n; ++i) zd[i] += a[k] * xd[i];
    else
      for (sunindextype i = 0; i < n; ++i) zd[i] = a[k] * xd[i] + yd[i];
  }
  return 0;
}

// sqrt(sum (x_i w_i)^2 / n), summed in order.
realtype wrms_norm(N_Vector x, N_Vector w) {
  const sunindextype n = NV_LENGTH_S(x);
  const realtype* xd = NV_DATA_S(x);
  const realtype* wd = NV_DATA_S(w);
  realtype sum = 0.0;
  for (sunindextype i = 0; i < n; ++i) {
    const realtype p = xd[i] * wd[i];
    sum += p * p;
  }
  const realtype mean = sum / static_cast<realtype>(n);
  return mean <= 0.0 ? 0.0 : std::sqrt(mean);
}

// The operations above on a serial vector (its clones, CVODE's and ARKODE's work vectors, inherit
// them).
void use_compact_operations(N_Vector v) {
  v->ops->nvlinearsum = linear_sum;
  v->ops->nvscale = scale;
  v->ops->nvwrmsnorm = wrms_norm;
  v->ops->nvscaleaddmulti = scale_add_multi;
  N_VEnableLinearCombination_Serial(v, SUNTRUE);
}

}  // namespace

Integrator::Integrator(OdeSystem& system, const ToleranceSettings& settings)
    : system_(system), sun_(std::make_unique<SundialsState>()), rtol_(settings.rtol),
      atol_(settings.atol) {
  const int n = system.dimension();
  if (static_cast<int>(settings.atol.size()) != n)
    throw std::invalid_argument("Integrator: atol has the wrong size");
  if (SUNContext_Create(nullptr, &sun_->ctx) < 0)
    throw std::runtime_error("SUNDIALS: SUNContext_Create failed");
  sun_->y = N_VNew_Serial(n, sun_->ctx);
  sun_->scratch = N_VNew_Serial(n, sun_->ctx);
  sun_->atol = N_VNew_Serial(n, sun_->ctx);
  if (!sun_->y || !sun_->scratch || !sun_->atol)
    throw std::runtime_error("SUNDIALS: N_VNew_Serial failed");
  if (settings.compact_vector_operations)
    for (N_Vector v : {sun_->y, sun_->scratch}) use_compact_operations(v);
  for (int i = 0; i < n; ++i) NV_Ith_S(sun_->atol, i) = settings.atol[i];
  N_VConst(0.0, sun_->y);
  sun_->system = &system_;
  sun_->rtol = settings.rtol;
  roots_found_.assign(system.root_count(), 0);
  y_.resize(n);
}

Integrator::~Integrator() = default;

void Integrator::check(int flag, const char* call) const {
  if (flag < 0)
    throw std::runtime_error(std::string(solver_name()) + ": " + call + " failed: " +
                             flag_name(flag));
}

double* Integrator::state_data() { return N_VGetArrayPointer(sun_->y); }

void Integrator::set_tolerance_factor(double factor, double atol_factor) {
  if (!(factor > 0) || !(atol_factor > 0))
    throw std::invalid_argument("Integrator: tolerance factor must be > 0");
  if (factor == factor_ && atol_factor == atol_factor_) return;
  factor_ = factor;
  atol_factor_ = atol_factor;
  for (std::size_t i = 0; i < atol_.size(); ++i)
    NV_Ith_S(sun_->atol, static_cast<sunindextype>(i)) = atol_factor * atol_[i];
  apply_tolerances(factor * rtol_);
}

void Integrator::reset(double s0, const Eigen::Ref<const math::Vector>& y0, double initial_step) {
  // Totals accumulate over restarts: CVodeReInit zeroes CVODE's counters, ERKStepReset keeps
  // ARKODE's; counting what the restart changed covers both.
  const Counters own = counters();
  for (int i = 0; i < y0.size(); ++i) NV_Ith_S(sun_->y, i) = y0[i];
  restart(s0, initial_step > 0 ? initial_step : 0.0);
  const Counters after = counters();
  before_.steps += own.steps - after.steps;
  before_.rhs += own.rhs - after.rhs;
  s_ = s0;
  reached_limit_ = false;
  y_ = y0;
  failure_.clear();
}

Integrator::Outcome Integrator::step(double s_limit) {
  double s_ret = s_;
  const Advance a = advance(s_limit, s_ret);
  if (a.flag < 0) {
    failure_ = flag_name(a.flag) + ": " + sun_->last_error;
    return Outcome::failure;
  }
  s_ = s_ret;
  reached_limit_ = a.stop_time || s_ret == s_limit;
  const double* data = N_VGetArrayPointer(sun_->y);
  for (int i = 0; i < y_.size(); ++i) y_[i] = data[i];
  return a.root ? Outcome::root : Outcome::step;
}

std::string failure_text(const Integrator& integrator, double t) {
  std::ostringstream msg;
  msg << integrator.solver_name() << " failed at t = " << t << ": "
      << integrator.failure_message();
  return msg.str();
}

std::string step_limit_text(long max_steps, double t) {
  std::ostringstream msg;
  msg << "max_steps (" << max_steps << ") reached at t = " << t;
  return msg.str();
}

std::string interrupted_text(double t) {
  std::ostringstream msg;
  msg << "interrupted at t = " << t;
  return msg.str();
}

}  // namespace ptsim::simulation
