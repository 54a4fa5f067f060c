#include "math/homogeneous_norm.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <sstream>
#include <unsupported/Eigen/MatrixFunctions>

#include "math/constants.hpp"

namespace ptsim::math {

namespace {

// Stopping rule |Delta s| <= max(kRelativeTolerance, 4 ulp(s)). Below |s| = 16, 4 ulp(s) <= 7.1e-15
// < 1e-14, so the ulp is computed only where it can matter.
inline double step_tolerance(double s) {
  const double a = std::abs(s);
  if (a < 16.0) return HomogeneousNorm::kRelativeTolerance;
  return std::max(HomogeneousNorm::kRelativeTolerance, 4.0 * (std::nextafter(a, kInf) - a));
}

inline bool normal_positive(double q) { return q >= DBL_MIN && q <= DBL_MAX; }  // false for NaN

// x = 2^e xh keeps y = V^{-1}x and x^T P x inside the double range. Inputs with max|x_i| in
// [2^-400, 2^400] (every state a simulation meets) are used as they are (e = 0); others are scaled
// by an exact power of two, and e ln 2 is carried in every exponent
// (u_i = yh_i e^{e ln 2 - lambda_i s}).
struct PowerOfTwo {
  int e = 0;
  explicit PowerOfTwo(double amax) {
    if (!(amax >= 0x1p-400 && amax <= 0x1p400)) std::frexp(amax, &e);
  }
  double operator()(double v) const { return e == 0 ? v : std::ldexp(v, -e); }
  double log_scale() const { return e * 0.69314718055994530942; }
};

// Bracket of s_x from one evaluation f(s0): f' in [-beta, -alpha] gives
//   s_x in s0 + f(s0) [1/beta, 1/alpha]   (ordered by the sign of f(s0)).
// For s0 = 0 (cold start) this is the bracket [ln||x||/beta, ln||x||/alpha] of the header.
// alpha and beta come from a symmetric eigensolver (error ~ eps ||S||): widening by 1e-6 of the
// bracket's extent keeps s_x inside for rates accurate to 1e-6 relative, and costs nothing (the
// bracket only safeguards Newton).
constexpr double kBracketWidening = 1e-6;

// Safeguarded Newton on the decreasing function f: the first evaluation (at the warm start or at
// 0) fixes the bracket, every later evaluation moves one end of it (f > 0: the root is to the
// right), and a Newton step that leaves the bracket (non-finite, or from a slope that is not in
// [-beta, -alpha] because of rounding) is replaced by bisection.
// `eval(s, f, step)` evaluates f at s and the Newton step -f/f'; it returns false if f cannot be
// evaluated (the result is then flagged not converged). The step is returned instead of f' because
// it is f q / r: q / r can be divided while ln q is being computed, which takes two dependent
// divisions off each iteration's critical path (exp -> q -> ln q -> step -> next s).
template <class Eval>
inline NormResult safeguarded_newton(double s, double alpha, double beta, Eval&& eval) {
  NormResult res;
  res.iterations = 1;
  double f, step;
  if (eval(s, f, step)) {
    const double a = f / beta, b = f / alpha;  // same sign as f, |a| <= |b|
    double lo = s + std::min(a, b) - kBracketWidening * std::abs(b);
    double hi = s + std::max(a, b) + kBracketWidening * std::abs(b);
    for (;;) {
      if (f == 0.0) {  // exact root
        res.converged = true;
        break;
      }
      double next = s + step;
      if (!(next >= lo && next <= hi)) next = 0.5 * (lo + hi);  // also for NaN
      const double ds = next - s;
      s = next;
      // The error after this step is O(ds^2) for Newton, and <= |ds| for bisection: either way
      // below the tolerance once |ds| is.
      if (std::abs(ds) <= step_tolerance(s)) {
        res.converged = true;
        break;
      }
      if (res.iterations >= HomogeneousNorm::kMaxIterations) break;
      ++res.iterations;
      if (!eval(s, f, step)) break;
      if (f > 0.0) {
        lo = s;
      } else if (f < 0.0) {
        hi = s;
      }
    }
  }
  res.log_value = s;
  res.value = std::exp(s);
  return res;
}

// Fast path, in the eigenbasis: z(s) = d(-s)x = V u(s) with
//   u_i(s) = yh_i E_i(s),  E_i(s) = e^{c - lambda_i s},  c = e ln 2,  yh = V^{-1} xh,
//   q = ||z||^2 = u^T P_eig u,
//   r = z^T P G_d z = u^T P_eig Lambda u = sum_j lambda_j u_j (P_eig u)_j,
// so one n x n product per iterate gives both f = ln(q)/2 and f' = -r/q, for n exponentials (one
// for an integer spectrum, below) and one logarithm per iterate. (Updating E multiplicatively by
// Taylor polynomials of e^{-lambda ds} after small steps, or ln q by its series near q = 1, was
// measured: no faster than libm's exp/log on x86-64 without FMA, so it is not done.)
struct FastData {
  int n;
  const double* lambda;  // eigenvalues of G_d
  const double* P_eig;   // V^T P V, column major, exactly symmetric
  const double* V_inv;   // V^{-1}, column major
  double alpha, beta;
  const int* powers;     // lambda_i = powers[i] * lambda_min, or nullptr
  double lambda_min;
  int max_power;
};

// Integer spectra. For lambda_i = m_i lambda_min, e^{-lambda_i s} is formed as the m_i-th power of
// b = e^{-lambda_min s}, b^m = b^{floor(m/2)} b^{m - floor(m/2)} (one multiplication per power,
// log2(m) roundings deep). Its relative error is m times that of b plus <= log2(m) ulp: for m <= 16
// at most ~12 ulp = 2.7e-15, and the m-fold amplification of the argument's rounding is exactly
// what a direct exp(-lambda_i s) suffers too. The snap tolerance is 4 ulp of lambda_i, so the
// powers reproduce the eigenvalues as computed (a spectrum that is integer only to 1e-12 is left
// to the direct exponentials, whose answer would otherwise change at that level).
constexpr int kMaxPower = 16;
constexpr double kPowerSnap = 4 * std::numeric_limits<double>::epsilon();

template <int N>
inline void quadratic_forms(int n, const double* P_eig, const double* lambda, const double* u,
                            double& q, double& r) {
  if constexpr (N > 0) n = N;
  q = 0.0;
  r = 0.0;
  for (int j = 0; j < n; ++j) {
    const double* col = P_eig + static_cast<std::ptrdiff_t>(j) * n;
    double w = 0.0;  // (P_eig u)_j, column j = row j by symmetry (contiguous access)
    for (int i = 0; i < n; ++i) w += col[i] * u[i];
    q += u[j] * w;
    r += lambda[j] * u[j] * w;
  }
}

// Log domain: t_i = ln|yh_i| + c - lambda_i s, m = max t_i, u_i = sign(yh_i) e^{t_i - m}; then
// ln||z|| = m + ln(u^T P_eig u)/2 with u of order one (f' = -r/q is scale invariant). Used only
// when the direct form's q is 0, subnormal, inf or NaN, i.e. far from the root for extreme ||x||,
// so the n logs are not cached, and kept out of line so that the direct form inlines into the
// Newton loop.
template <int N>
[[gnu::noinline, gnu::cold]] bool eval_log_domain(const FastData& d, const double* y, double c,
                                                  double s, double* u, double& f,
                                                  double& step) {
  const int n = N > 0 ? N : d.n;
  double m = -kInf;
  for (int i = 0; i < n; ++i) {
    u[i] = y[i] != 0.0 ? std::log(std::abs(y[i])) + c - d.lambda[i] * s : -kInf;
    m = std::max(m, u[i]);
  }
  if (!std::isfinite(m)) return false;
  for (int i = 0; i < n; ++i) u[i] = std::copysign(std::exp(u[i] - m), y[i]);
  double q, r;
  quadratic_forms<N>(n, d.P_eig, d.lambda, u, q, r);
  if (!normal_positive(q)) return false;
  f = m + 0.5 * std::log(q);
  step = f * (q / r);
  return std::isfinite(f);
}

// One call of the fast path. N > 0: compile-time size (loops unroll, work arrays on the stack);
// N = -1: run-time size n, work array `work_u` (one of the object's preallocated vectors).
// On return `y_out` holds yh and `c_out` = e ln 2 (for projection and gradient).
template <int N>
NormResult solve_fast(const FastData& d, const double* x, double warm_start_log, double* y_out,
                      double* work_u, double& c_out) {
  const int n = N > 0 ? N : d.n;
  NormResult res;
  c_out = 0.0;
  double amax = 0.0;
  bool finite = true;
  for (int i = 0; i < n; ++i) {
    const double a = std::abs(x[i]);
    finite = finite && a <= DBL_MAX;  // false for inf and NaN
    amax = std::max(amax, a);
  }
  if (!finite) {  // a state, not user input: report, do not throw
    res.value = res.log_value = kNaN;
    return res;
  }
  if (amax == 0.0) {
    res.value = 0.0;
    res.log_value = -kInf;
    res.converged = true;
    return res;
  }
  const PowerOfTwo scale(amax);
  const double c = scale.log_scale();
  c_out = c;

  constexpr int kStack = N > 0 ? N : 1;
  double y_stack[kStack], u_stack[kStack];
  double* y = N > 0 ? y_stack : y_out;
  double* u = N > 0 ? u_stack : work_u;

  // yh = V^{-1} xh, once per call.
  for (int i = 0; i < n; ++i) y[i] = 0.0;
  for (int j = 0; j < n; ++j) {
    const double xj = scale(x[j]);
    const double* col = d.V_inv + static_cast<std::ptrdiff_t>(j) * n;
    for (int i = 0; i < n; ++i) y[i] += col[i] * xj;
  }

  // Forced inline: called from two places in safeguarded_newton, and an out-of-line call would
  // keep u in memory and reload every captured value (measured: ~20% of the instructions).
  const auto eval = [&](double s, double& f, double& step) __attribute__((always_inline)) {
    if (s == 0.0) {  // cold start: every factor is e^c (1 for unscaled x)
      const double ec = c == 0.0 ? 1.0 : std::exp(c);
      for (int i = 0; i < n; ++i) u[i] = y[i] * ec;
    } else if (d.powers != nullptr && c == 0.0) {  // one exponential (c = 0 for most inputs)
      double power[kMaxPower + 1];
      power[1] = std::exp(-d.lambda_min * s);
      for (int m = 2; m <= d.max_power; ++m) power[m] = power[m / 2] * power[m - m / 2];
      for (int i = 0; i < n; ++i) u[i] = y[i] * power[d.powers[i]];
    } else {
      for (int i = 0; i < n; ++i) u[i] = y[i] * std::exp(c - d.lambda[i] * s);
    }
    double q, r;
    quadratic_forms<N>(n, d.P_eig, d.lambda, u, q, r);
    if (normal_positive(q)) {
      const double ratio = q / r;  // 1 / |f'|, independent of the logarithm
      f = 0.5 * std::log(q);
      step = f * ratio;
      return true;
    }
    return eval_log_domain<N>(d, y, c, s, u, f, step);  // some u_i over- or underflowed
  };
  const double s0 = std::isfinite(warm_start_log) ? warm_start_log : 0.0;
  res = safeguarded_newton(s0, d.alpha, d.beta, eval);
  if constexpr (N > 0)
    for (int i = 0; i < n; ++i) y_out[i] = y[i];
  return res;
}

// Eigen-coordinates of z = d(-s)x at a given s, unscaled, component by component: in the direct
// form where it is a normal number (or 0), else through the log domain of that component alone.
void fast_coordinates(const FastData& d, const double* y, double c, double s, double* u) {
  for (int i = 0; i < d.n; ++i) {
    u[i] = y[i] * std::exp(c - d.lambda[i] * s);
    if (!std::isfinite(u[i]) || (u[i] != 0.0 && std::abs(u[i]) < DBL_MIN))
      u[i] = y[i] == 0.0
                 ? 0.0
                 : std::copysign(std::exp(std::log(std::abs(y[i])) + c - d.lambda[i] * s), y[i]);
  }
}

// General path: d(-s) = e^{-s mu} exp(-s (G_d - mu I)) with mu = max Re(lambda) for s < 0 and
// min Re(lambda) for s >= 0, so that the remaining exponential has eigenvalues with non-positive
// real part and cannot overflow for any s the bracket allows; e^{-s mu} and 2^e are carried in the
// logarithm. Returns mu and the remaining exponential in `D`.
double general_propagator(const Dilation& dil, double s, Matrix& D) {
  const double mu = s < 0 ? dil.max_real_eigenvalue() : dil.min_real_eigenvalue();
  Matrix M = (-s) * dil.generator();
  M.diagonal().array() += s * mu;
  D = M.exp();  // scaling and squaring with Pade approximants (allocates)
  return mu;
}

}  // namespace

HomogeneousNorm::HomogeneousNorm(Dilation dilation, const Matrix& P)
    : dilation_(std::move(dilation)) {
  // Validates P: n x n, finite, symmetric, positive definite (throws InputError naming P).
  const Dilation::MonotonicityRates rates = dilation_.monotonicity_rates(P);
  if (!(rates.alpha > 0.0)) {
    std::ostringstream msg;
    msg << "P: the dilation exp(s G_d) is not strictly monotone with respect to sqrt(x^T P x): "
           "eq. mon_d_P needs P G_d + G_d^T P > 0, but lambda_min(P^{-1/2}(P G_d + G_d^T P)"
           "P^{-1/2})/2 = "
        << rates.alpha;
    throw InputError(msg.str());
  }
  alpha_ = rates.alpha;
  beta_ = rates.beta;
  P_ = 0.5 * (P + P.transpose());
  PG_ = P_ * dilation_.generator();
  if (dilation_.diagonalizable()) {
    const Matrix& V = dilation_.eigenvectors();
    P_eig_ = V.transpose() * P_ * V;
    P_eig_ = (0.5 * (P_eig_ + P_eig_.transpose())).eval();  // exactly symmetric (quadratic_forms)
    const Vector& lambda = dilation_.eigenvalues();
    const double lmin = dilation_.min_real_eigenvalue();
    Eigen::VectorXi powers(lambda.size());
    bool integer = true;
    for (Eigen::Index i = 0; i < lambda.size() && integer; ++i) {
      const double m = std::round(lambda(i) / lmin);
      powers(i) = static_cast<int>(m);
      integer =
          m >= 1 && m <= kMaxPower && std::abs(lambda(i) - m * lmin) <= kPowerSnap * lambda(i);
    }
    if (integer) powers_ = std::move(powers);
  }
  // With P = L L^T and w = L^T z: q = |w|^2 and f'' = -(|Hw|^2 + w^T H^2 w)/q + 2 (w^T H w/q)^2
  // for H = L^T G_d L^{-T}, so |f''| <= 4 ||H||^2 (log_near_unit's bound).
  const Eigen::LLT<Matrix> llt(P_);
  const Matrix LT = llt.matrixU();
  const Matrix H = LT * dilation_.generator() *
                   LT.triangularView<Eigen::Upper>().solve(Matrix::Identity(LT.rows(), LT.cols()));
  const double h_norm = Eigen::JacobiSVD<Matrix>(H).singularValues()(0);
  near_unit_error_factor_ = 2.0 * h_norm * h_norm / (alpha_ * alpha_ * alpha_);
  const Eigen::Index n = dilation_.dimension();
  y_.resize(n);
  z_.resize(n);
  w_.resize(n);
  d_.resize(n, n);
}

double HomogeneousNorm::log_near_unit(const Eigen::Ref<const Vector>& x, double max_error) const {
  const Eigen::Index n = dilation_.dimension();
  if (x.size() != n) {
    std::ostringstream msg;
    msg << "HomogeneousNorm: expected x of size " << n << ", got " << x.size();
    throw InputError(msg.str());
  }
  // q = x^T P x and r = x^T P G_d x = -f'(0) q, by loops (no temporary).
  double q = 0.0, r = 0.0;
  for (Eigen::Index j = 0; j < n; ++j) {
    q += x(j) * P_.col(j).dot(x);
    r += x(j) * PG_.col(j).dot(x);
  }
  if (!(q > 0.5 && q < 2.0) || !(r > 0.0)) return kNaN;  // far from the sphere, 0 or NaN
  const double f0 = 0.5 * std::log(q);
  if (!(near_unit_error_factor_ * f0 * f0 <= max_error)) return kNaN;
  return f0 * (q / r);
}

void HomogeneousNorm::small_dilation(double s, const Eigen::Ref<const Vector>& x,
                                     Eigen::Ref<Vector> out) const {
  const Eigen::Index n = dilation_.dimension();
  if (x.size() != n || out.size() != n) {
    std::ostringstream msg;
    msg << "HomogeneousNorm::small_dilation: expected x and out of size " << n << ", got "
        << x.size() << " and " << out.size();
    throw InputError(msg.str());
  }
  const Matrix& G = dilation_.generator();
  // out = x - s G (x - (s/2) G x), by loops into the work vector (out may not alias x).
  w_.noalias() = G * x;
  z_ = x - (0.5 * s) * w_;
  w_.noalias() = G * z_;
  out = x - s * w_;
}

NormResult HomogeneousNorm::solve(const Eigen::Ref<const Vector>& x, double warm_start_log,
                                  double& log_scale) const {
  const Eigen::Index n = dilation_.dimension();
  if (x.size() != n) {
    std::ostringstream msg;
    msg << "HomogeneousNorm: expected x of size " << n << ", got " << x.size();
    throw InputError(msg.str());
  }

  if (dilation_.diagonalizable()) {
    const FastData d{static_cast<int>(n),
                     dilation_.eigenvalues().data(),
                     P_eig_.data(),
                     dilation_.eigenvectors_inverse().data(),
                     alpha_,
                     beta_,
                     powers_.size() > 0 ? powers_.data() : nullptr,
                     dilation_.min_real_eigenvalue(),
                     powers_.size() > 0 ? powers_.maxCoeff() : 0};
    double* y = y_.data();
    double* u = z_.data();
    // Compile-time sizes for the common small dimensions: the loops unroll and the work arrays
    // stay in registers.
    switch (n) {
      case 1: return solve_fast<1>(d, x.data(), warm_start_log, y, u, log_scale);
      case 2: return solve_fast<2>(d, x.data(), warm_start_log, y, u, log_scale);
      case 3: return solve_fast<3>(d, x.data(), warm_start_log, y, u, log_scale);
      case 4: return solve_fast<4>(d, x.data(), warm_start_log, y, u, log_scale);
      default: return solve_fast<-1>(d, x.data(), warm_start_log, y, u, log_scale);
    }
  }

  // General path (defective or complex spectrum): d(-s) by matrix exponential at every iterate.
  log_scale = 0.0;
  NormResult res;
  if (!x.allFinite()) {  // a state, not user input: report, do not throw
    res.value = res.log_value = kNaN;
    return res;
  }
  const double amax = x.cwiseAbs().maxCoeff();
  if (amax == 0.0) {
    res.value = 0.0;
    res.log_value = -kInf;
    res.converged = true;
    return res;
  }
  const PowerOfTwo scale(amax);
  const double c = scale.log_scale();
  log_scale = c;
  for (Eigen::Index i = 0; i < n; ++i) y_(i) = scale(x(i));
  const double s0 = std::isfinite(warm_start_log) ? warm_start_log : 0.0;
  return safeguarded_newton(s0, alpha_, beta_, [&](double s, double& f, double& step) {
    const double mu = general_propagator(dilation_, s, d_);
    z_.noalias() = d_ * y_;  // z = e^{s mu - c} d(-s) x
    w_.noalias() = P_ * z_;
    const double q = z_.dot(w_);
    w_.noalias() = PG_ * z_;
    const double r = z_.dot(w_);
    if (!normal_positive(q)) return false;
    f = c - s * mu + 0.5 * std::log(q);
    step = f * (q / r);
    return std::isfinite(f);
  });
}

NormResult HomogeneousNorm::evaluate(const Eigen::Ref<const Vector>& x,
                                     double warm_start_log) const {
  double log_scale;
  return solve(x, warm_start_log, log_scale);
}

double HomogeneousNorm::log_upper_bound(const Eigen::Ref<const Vector>& x) const {
  if (x.size() != dilation_.dimension()) {
    std::ostringstream msg;
    msg << "HomogeneousNorm: expected x of size " << dilation_.dimension() << ", got " << x.size();
    throw InputError(msg.str());
  }
  if (!x.allFinite()) return kNaN;
  const double amax = x.cwiseAbs().maxCoeff();
  if (amax == 0.0) return -kInf;
  // ln||x|| = ln amax + ln||x/amax||: x^T P x cannot under- or overflow.
  w_ = x / amax;
  z_.noalias() = P_.lazyProduct(w_);
  const double f = std::log(amax) + 0.5 * std::log(w_.dot(z_));
  const double a = f / beta_, b = f / alpha_;  // safeguarded_newton's bracket at s0 = 0
  return std::max(a, b) + kBracketWidening * std::abs(b);
}

NormResult HomogeneousNorm::solve_for_output(const char* who, const Eigen::Ref<const Vector>& x,
                                             Eigen::Ref<Vector> out, double warm_start_log,
                                             double& log_scale) const {
  const Eigen::Index n = dilation_.dimension();
  if (out.size() != n) {
    std::ostringstream msg;
    msg << "HomogeneousNorm::" << who << ": expected out of size " << n << ", got " << out.size();
    throw InputError(msg.str());
  }
  const NormResult res = solve(x, warm_start_log, log_scale);
  if (!std::isfinite(res.log_value)) out.setConstant(kNaN);
  return res;
}

NormResult HomogeneousNorm::projection(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> out,
                                       double warm_start_log) const {
  const Eigen::Index n = dilation_.dimension();
  double c;
  const NormResult res = solve_for_output("projection", x, out, warm_start_log, c);
  if (!std::isfinite(res.log_value)) return res;  // x = 0 or non-finite x: pi(x) is undefined
  const double s = res.log_value;
  if (dilation_.diagonalizable()) {
    // pi(x) = z(s) = V u(s).
    const FastData d{static_cast<int>(n), dilation_.eigenvalues().data(), P_eig_.data(),
                     dilation_.eigenvectors_inverse().data(), alpha_, beta_, nullptr, 0.0, 0};
    fast_coordinates(d, y_.data(), c, s, z_.data());
    const Matrix& V = dilation_.eigenvectors();
    out.setZero();
    for (Eigen::Index k = 0; k < n; ++k) out += z_(k) * V.col(k);
  } else {
    const double mu = general_propagator(dilation_, s, d_);
    out.noalias() = d_ * y_;
    out *= std::exp(c - s * mu);
  }
  return res;
}

NormResult HomogeneousNorm::gradient(const Eigen::Ref<const Vector>& x, Eigen::Ref<Vector> out,
                                     double warm_start_log) const {
  const Eigen::Index n = dilation_.dimension();
  double c;
  const NormResult res = solve_for_output("gradient", x, out, warm_start_log, c);
  if (!std::isfinite(res.log_value)) return res;  // x = 0 or non-finite x: no gradient
  const double s = res.log_value;
  if (dilation_.diagonalizable()) {
    // Eq. hom_norm_der in the eigenbasis, with z = V u, w = P_eig u and
    // d(-s) = V e^{-Lambda s} V^{-1}:
    //   d^T(-s) P z = V^{-T} (e^{-Lambda s} w),   z^T P G_d z = sum_j lambda_j u_j w_j,
    //   grad = V^{-T} v,   v_j = e^{s (1 - lambda_j)} w_j / (z^T P G_d z),
    // where ||x||_d e^{-lambda_j s} = e^{s(1 - lambda_j)} is formed as one exponential.
    const FastData d{static_cast<int>(n), dilation_.eigenvalues().data(), P_eig_.data(),
                     dilation_.eigenvectors_inverse().data(), alpha_, beta_, nullptr, 0.0, 0};
    fast_coordinates(d, y_.data(), c, s, z_.data());
    const Vector& lambda = dilation_.eigenvalues();
    w_.setZero();
    for (Eigen::Index j = 0; j < n; ++j) w_ += z_(j) * P_eig_.col(j);
    double r = 0.0;
    for (Eigen::Index j = 0; j < n; ++j) r += lambda(j) * z_(j) * w_(j);
    for (Eigen::Index j = 0; j < n; ++j) w_(j) *= std::exp(s * (1.0 - lambda(j))) / r;
    const Matrix& Vinv = dilation_.eigenvectors_inverse();
    for (Eigen::Index i = 0; i < n; ++i) out(i) = Vinv.col(i).dot(w_);
  } else {
    // With d(-s) = e^{-s mu} D and z = e^{c - s mu} D xh, every exponential factor cancels except
    //   grad = e^{s - c} D^T P (D xh) / ((D xh)^T P G_d (D xh)).
    general_propagator(dilation_, s, d_);
    z_.noalias() = d_ * y_;
    w_.noalias() = P_ * z_;
    const double r = z_.dot(PG_ * z_);
    out.noalias() = d_.transpose() * w_;
    out *= std::exp(s - c) / r;
  }
  return res;
}

}  // namespace ptsim::math
