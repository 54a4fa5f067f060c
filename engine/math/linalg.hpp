#pragma once
// Small linear-algebra helpers shared by the engine: input checks with messages that name the
// sizes, symmetric eigenvalue bounds and condition numbers. Everything here is a thin layer over
// Eigen; nothing is re-implemented that Eigen already does.

#include <Eigen/Dense>
#include <stdexcept>
#include <string>

namespace ptsim::math {

using Matrix = Eigen::MatrixXd;
using Vector = Eigen::VectorXd;

// pi in double precision (C++17 has no std::numbers::pi).
inline constexpr double kPi = 3.14159265358979323846;

// Thrown for malformed user input (wrong sizes, NaN/Inf, T <= 0, uncontrollable pair, ...).
// The CLI maps it to exit code 2. `what()` names the field and what was expected.
class InputError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Throws InputError("<name>: expected <rows>x<cols>, got <r>x<c>") unless M has that shape.
// A negative expected dimension means "any".
void require_shape(const Matrix& M, Eigen::Index rows, Eigen::Index cols, const std::string& name);
// Throws InputError naming the first non-finite entry (row, column, value).
void require_finite(const Matrix& M, const std::string& name);

// Smallest and largest eigenvalue of the symmetric part (M + M^T)/2.
double lambda_min_sym(const Matrix& M);
double lambda_max_sym(const Matrix& M);
// max |eig(M)| (0 for an empty M); infinity if the eigensolver does not converge.
double spectral_radius(const Matrix& M);
// 2-norm condition number sigma_max / sigma_min (infinity for a singular matrix).
double condition_number(const Matrix& M);
// sqrt(x^T P x) for P > 0 without overflow or underflow of the square: where x^T P x lies in
// [1e-280, 1e280] the plain formula (bitwise), else with x scaled by its largest |entry| first
// (a state of size 1e150 in coordinates where P_T has a unit diagonal at T = 1e-6 has entries
// ~1e162, whose squares overflow; 1e-150 at T = 1e6 gives ~1e-162, whose squares underflow).
double quadratic_norm(const Matrix& P, const Eigen::Ref<const Vector>& x);
// Frobenius norm of M relative to max(1, scale): the residual measure used by every certificate.
double relative_residual(const Matrix& M, double scale);

}  // namespace ptsim::math
