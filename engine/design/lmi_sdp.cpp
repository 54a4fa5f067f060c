#include "design/lmi_sdp.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <mutex>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <csdp/declarations.h>

namespace ptsim::design {

namespace {

using math::Matrix;
using math::Vector;

// ---------------------------------------------------------------------------------------------
// Symmetric matrices as vectors. The basis E_(i,j), i <= j, is Frobenius-orthonormal:
// E_(i,i) = e_i e_i^T and E_(i,j) = (e_i e_j^T + e_j e_i^T)/sqrt(2). Orthonormality matters:
// the kernel basis computed below is then orthonormal in the Frobenius inner product too, so the
// SDP's variables are all of the same scale (no hidden ill-conditioning from the encoding).
// ---------------------------------------------------------------------------------------------
std::vector<std::pair<int, int>> sym_index(int n) {
  std::vector<std::pair<int, int>> ij;
  ij.reserve(static_cast<std::size_t>(n * (n + 1) / 2));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i <= j; ++i) ij.emplace_back(i, j);
  return ij;
}

template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> sym_unvec(
    const Eigen::Matrix<Scalar, Eigen::Dynamic, 1>& x, const std::vector<std::pair<int, int>>& ij,
    int n) {
  const Scalar kInvSqrt2 = Scalar(1) / std::sqrt(Scalar(2));
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> X =
      Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>::Zero(n, n);
  for (std::size_t p = 0; p < ij.size(); ++p) {
    const auto [i, j] = ij[p];
    if (i == j) {
      X(i, i) = x(static_cast<Eigen::Index>(p));
    } else {
      X(i, j) = X(j, i) = x(static_cast<Eigen::Index>(p)) * kInvSqrt2;
    }
  }
  return X;
}

// Matrix of the linear map X -> (F X + X F^T)_tail (tail = rows/cols r..n-1), from the symmetric
// basis above to the upper-triangle entries of the tail block. In double for the SDP's data, in
// long double for the final projection (see solve_equality_lmi).
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> tail_map(
    const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>& F, int r) {
  using M = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using V = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  const int n = static_cast<int>(F.rows());
  const int t = n - r;
  const auto ij = sym_index(n);
  M L(t * (t + 1) / 2, static_cast<Eigen::Index>(ij.size()));
  V e = V::Zero(static_cast<Eigen::Index>(ij.size()));
  for (std::size_t p = 0; p < ij.size(); ++p) {
    e.setZero();
    e(static_cast<Eigen::Index>(p)) = Scalar(1);
    const M E = sym_unvec(e, ij, n);
    const M C = F * E + E * F.transpose();
    Eigen::Index row = 0;
    for (int j = 0; j < t; ++j)
      for (int i = 0; i <= j; ++i) L(row++, static_cast<Eigen::Index>(p)) = C(r + i, r + j);
  }
  return L;
}

// ---------------------------------------------------------------------------------------------
// CSDP problem data. CSDP takes ownership of nothing but frees everything in free_prob() with
// free(), so all arrays are malloc'ed; all CSDP arrays are 1-based (element 0 unused).
// ---------------------------------------------------------------------------------------------
template <typename T>
T* csdp_alloc(std::size_t count) {
  void* p = std::calloc(count + 1, sizeof(T));  // + 1: CSDP's arrays start at index 1
  if (p == nullptr) throw std::bad_alloc();
  return static_cast<T*>(p);
}

// Adds the upper triangle of the symmetric n x n matrix S as block `block` (1-based) of
// constraint `k` (1-based). Exact zeros are skipped (CSDP exploits sparsity of the I blocks).
void add_constraint_block(constraintmatrix* constraints, int k, int block, const Matrix& S) {
  const int n = static_cast<int>(S.rows());
  int nnz = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i <= j; ++i)
      if (S(i, j) != 0.0) ++nnz;
  if (nnz == 0) return;
  auto* blk = static_cast<sparseblock*>(std::calloc(1, sizeof(sparseblock)));
  if (blk == nullptr) throw std::bad_alloc();
  blk->blocknum = block;
  blk->blocksize = n;
  blk->constraintnum = k;
  blk->next = nullptr;
  blk->nextbyblock = nullptr;
  blk->numentries = nnz;
  blk->entries = csdp_alloc<double>(static_cast<std::size_t>(nnz));
  blk->iindices = csdp_alloc<int>(static_cast<std::size_t>(nnz));
  blk->jindices = csdp_alloc<int>(static_cast<std::size_t>(nnz));
  int q = 1;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i <= j; ++i)
      if (S(i, j) != 0.0) {
        blk->iindices[q] = i + 1;
        blk->jindices[q] = j + 1;
        blk->entries[q] = S(i, j);
        ++q;
      }
  blk->next = constraints[k].blocks;  // CSDP's lists are in any block order
  constraints[k].blocks = blk;
}

std::string csdp_status_message(int status) {
  // Meanings from the CSDP user's guide (return codes of sdp()/easy_sdp()). Note the roles: in
  // our encoding the LMI is CSDP's *dual* problem, so "dual infeasible" means "the LMI has no
  // solution".
  switch (status) {
    case 0: return "solved to full accuracy";
    case 1: return "primal infeasible (the LMI's objective is unbounded: cannot happen, t <= 1)";
    case 2: return "dual infeasible (the LMI has no solution)";
    case 3: return "partial success: solution found, but not to full accuracy";
    case 4: return "failure: maximum iterations reached";
    case 5: return "failure: stuck at edge of primal feasibility";
    case 6: return "failure: stuck at edge of dual infeasibility";
    case 7: return "failure: lack of progress";
    case 8: return "failure: X, Z or O was singular";
    case 9: return "failure: detected NaN or Inf values";
    default: return "failure: CSDP error code " + std::to_string(status);
  }
}

// CSDP's easy_sdp() prints its iteration log with printf. It is captured in a temporary file by
// pointing file descriptor 1 there for the duration of the call. This is process-global state,
// so concurrent CSDP calls (e.g. designs in a parallel sweep) are serialised by a mutex.
std::mutex& csdp_mutex() {
  static std::mutex m;
  return m;
}

class StdoutCapture {
 public:
  StdoutCapture() {
    std::fflush(stdout);
    file_ = std::tmpfile();
    saved_ = dup(STDOUT_FILENO);
    if (file_ != nullptr && saved_ >= 0) {
      dup2(fileno(file_), STDOUT_FILENO);
    } else {  // fall back to discarding the output
      const int devnull = open("/dev/null", O_WRONLY);
      if (devnull >= 0 && saved_ >= 0) {
        dup2(devnull, STDOUT_FILENO);
        close(devnull);
      }
    }
  }
  StdoutCapture(const StdoutCapture&) = delete;
  StdoutCapture& operator=(const StdoutCapture&) = delete;
  // Restores fd 1 and returns the last non-empty line captured (CSDP's final verdict).
  std::string finish() {
    if (done_) return {};
    done_ = true;
    std::fflush(stdout);
    if (saved_ >= 0) {
      dup2(saved_, STDOUT_FILENO);
      close(saved_);
    }
    std::string last;
    if (file_ != nullptr) {
      std::rewind(file_);
      char buf[512];
      while (std::fgets(buf, sizeof buf, file_) != nullptr) {
        std::string line(buf);
        while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
        if (!line.empty()) last = line;
      }
      std::fclose(file_);
      file_ = nullptr;
    }
    return last;
  }
  ~StdoutCapture() { finish(); }

 private:
  std::FILE* file_ = nullptr;
  int saved_ = -1;
  bool done_ = false;
};

using VectorL = Eigen::Matrix<long double, Eigen::Dynamic, 1>;

}  // namespace

void project_onto_tail_equality(const ExtendedMatrix& F, int r, ExtendedMatrix& X) {
  const int n = static_cast<int>(F.rows());
  if (r >= n) return;  // no tail block: nothing to project
  const auto ij = sym_index(n);
  VectorL x(static_cast<Eigen::Index>(ij.size()));
  for (std::size_t p = 0; p < ij.size(); ++p) {
    const auto [i, j] = ij[p];
    // Coordinates in the orthonormal basis of sym_unvec (off-diagonal entries carry sqrt(2)),
    // from the symmetric part of X.
    x(static_cast<Eigen::Index>(p)) =
        i == j ? X(i, i) : (X(i, j) + X(j, i)) * (std::sqrt(2.0L) / 2.0L);
  }
  const ExtendedMatrix L = tail_map<long double>(F, r);
  Eigen::CompleteOrthogonalDecomposition<ExtendedMatrix> cod(L);
  x -= cod.solve(VectorL(L * x));
  X = sym_unvec<long double>(x, ij, n);
}

LmiSolution solve_equality_lmi(const math::Matrix& F, const math::Matrix& G, int r) {
  const int n = static_cast<int>(F.rows());
  if (F.cols() != n || G.rows() != n || G.cols() != n || r < 1 || r > n)
    throw std::invalid_argument("solve_equality_lmi: F, G must be n x n and 1 <= r <= n");

  // 1. Eliminate the equality L(X)_tail = 0: X = sum_j z_j E_j over an orthonormal basis {E_j}
  //    of the kernel (right singular vectors of the map's matrix beyond its numerical rank).
  //    This turns the problem into a pure LMI in (z, kappa), CSDP's dual form, and avoids
  //    writing equalities as pairs of inequalities (which has no interior).
  const auto ij = sym_index(n);
  const int q = static_cast<int>(ij.size());
  const Matrix L = tail_map<double>(F, r);
  Matrix kernel;  // q x d
  if (L.rows() == 0) {
    kernel = Matrix::Identity(q, q);
  } else {
    // The map is onto (full row rank): the eigenvalues of F are those of G (F = c A0 + G is
    // similar to G + c' A0 for every c' > 0 by the dilation, eq. hom_A0, hence to G), all >= 1, so
    // X -> F X + X F^T is invertible and its restriction to the tail block is surjective. The
    // kernel's dimension is therefore known exactly; deciding it from a numerical rank threshold
    // would misjudge it when the map is ill-conditioned (and CSDP would then see too few or too
    // many directions).
    Eigen::JacobiSVD<Matrix> svd(L, Eigen::ComputeFullV);
    kernel = svd.matrixV().rightCols(q - L.rows());
  }
  const int d = static_cast<int>(kernel.cols());
  if (d == 0) {
    LmiSolution sol;
    sol.status = 2;
    sol.message = "the equality constraint admits only X = 0 (no solution)";
    return sol;
  }

  // 2. CSDP data. The problem is solved in the equivalent normalisation
  //      max t  s.t.  X >= t I,  X <= I,  G X + X G^T >= t I
  //    (X / t is the minimiser of the header's problem with kappa = 1 / t): every variable is
  //    then O(1), whereas X >= I, X <= kappa I makes them O(kappa), and CSDP's absolute
  //    feasibility tolerance (1e-8) then reports an ill-conditioned but feasible problem as
  //    infeasible (measured: random pairs needing kappa ~ 1e5 were declared dual infeasible).
  //    CSDP's dual: min a^T y  s.t.  sum_i y_i A_i - C >= 0 with y = (z_1..z_d, t),
  //    a = (0, .., 0, -1) and three n x n blocks
  //      block 1: X - t I >= 0,   block 2: I - X >= 0,   block 3: G X + X G^T - t I >= 0.
  //    So A_j = diag(E_j, -E_j, G E_j + E_j G^T), A_{d+1} = diag(-I, 0, -I), C = diag(0, -I, 0).
  //    Both problems are strictly feasible (X = X_0 / (2 ||X_0||) for any solution X_0 with a
  //    small t; the CSDP primal has interior points for the same reason as before), so the
  //    interior-point method has no trouble with the encoding itself.
  const int k = d + 1;
  const int total = 3 * n;
  blockmatrix C;
  C.nblocks = 3;
  C.blocks = csdp_alloc<blockrec>(3);
  for (int b = 1; b <= 3; ++b) {
    C.blocks[b].blockcategory = MATRIX;
    C.blocks[b].blocksize = n;
    C.blocks[b].data.mat = static_cast<double*>(std::calloc(static_cast<std::size_t>(n * n),
                                                            sizeof(double)));
    if (C.blocks[b].data.mat == nullptr) throw std::bad_alloc();
  }
  for (int i = 1; i <= n; ++i) C.blocks[2].data.mat[ijtok(i, i, n)] = -1.0;
  double* a = csdp_alloc<double>(static_cast<std::size_t>(k));
  a[k] = -1.0;
  auto* constraints = csdp_alloc<constraintmatrix>(static_cast<std::size_t>(k));
  for (int j = 0; j < d; ++j) {
    const Matrix E = sym_unvec<double>(kernel.col(j), ij, n);
    const Matrix GE = G * E + E * G.transpose();
    add_constraint_block(constraints, j + 1, 3, GE);
    add_constraint_block(constraints, j + 1, 2, -E);
    add_constraint_block(constraints, j + 1, 1, E);
  }
  add_constraint_block(constraints, k, 3, -Matrix::Identity(n, n));
  add_constraint_block(constraints, k, 1, -Matrix::Identity(n, n));

  blockmatrix Xp, Zd;
  double* y = nullptr;
  double pobj = 0, dobj = 0;
  int status = 0;
  std::string last_line;
  {
    std::lock_guard<std::mutex> lock(csdp_mutex());
    StdoutCapture capture;
    initsoln(total, k, C, a, constraints, &Xp, &y, &Zd);
    status = easy_sdp(total, k, C, a, constraints, 0.0, &Xp, &y, &Zd, &pobj, &dobj);
    last_line = capture.finish();
  }

  LmiSolution sol;
  sol.status = status;
  sol.message = csdp_status_message(status);
  if (status != 0 && !last_line.empty()) sol.message += " (CSDP: " + last_line + ")";
  // Back to the header's normalisation X >= I, G X + X G^T >= I: divide by t.
  const double t = y[k];
  Vector z(d);
  for (int j = 0; j < d; ++j) z(j) = y[j + 1] / t;
  sol.kappa = 1.0 / t;
  free_prob(total, k, C, a, constraints, Xp, y, Zd);

  // 3. Projection onto the constraint, in long double (project_onto_tail_equality). X = sum z_j
  //    E_j is in the kernel only up to the accuracy of the computed kernel basis; the projection
  //    brings L(X)_tail down to the rounding level of evaluating the map (measured on integrator
  //    chains n = 8..10 at T = 1: the rate error of a projection in double was 3e-9 to 9e-9).
  sol.X_extended = sym_unvec<long double>(VectorL((kernel * z).cast<long double>()), ij, n);
  project_onto_tail_equality(F.cast<long double>(), r, sol.X_extended);
  sol.X = sol.X_extended.cast<double>();
  return sol;
}

}  // namespace ptsim::design
