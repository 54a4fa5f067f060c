#include "design/prescribed_time_design.hpp"

#include <exception>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include <unsupported/Eigen/MatrixFunctions>

#include "design/lmi_sdp.hpp"
#include "design/lyapunov_rounding.hpp"

namespace ptsim::design {

namespace {

using math::InputError;
using math::Vector;

void require_T(double T) {
  if (!(std::isfinite(T) && T > 0.0)) {
    std::ostringstream msg;
    msg << "T: expected a finite number > 0, got " << T;
    throw InputError(msg.str());
  }
}

// A n x n with n >= 1, B n x m with 1 <= m <= n, both finite. Returns (n, m).
std::pair<Eigen::Index, Eigen::Index> require_plant(const Matrix& A, const Matrix& B) {
  if (A.rows() < 1 || A.rows() != A.cols()) {
    std::ostringstream msg;
    msg << "A: expected a square n x n matrix with n >= 1, got " << A.rows() << "x" << A.cols();
    throw InputError(msg.str());
  }
  const Eigen::Index n = A.rows();
  math::require_shape(B, n, -1, "B");
  if (B.cols() < 1 || B.cols() > n) {
    std::ostringstream msg;
    msg << "B: expected n x m with 1 <= m <= n = " << n << ", got " << B.rows() << "x" << B.cols();
    throw InputError(msg.str());
  }
  math::require_finite(A, "A");
  math::require_finite(B, "B");
  return {n, B.cols()};
}

// Orthogonal staircase (controllability-flag) basis: Q = [Q_1 .. Q_k], range[Q_1 .. Q_i] =
// range[B, AB, .., A^{i-1}B]. Q_{i+1} spans the part of A Q_i orthogonal to the previous
// columns; its numerical rank is decided by the SVD with an absolute threshold relative to
// ||[A B]||, because the blocks' singular values are measured against the data's scale.
struct Staircase {
  Matrix Q;
  std::vector<int> blocks;
};

Staircase staircase(const Matrix& A, const Matrix& B, double rank_tolerance) {
  const Eigen::Index n = A.rows(), m = B.cols();
  Matrix AB(n, n + m);
  AB << A, B;
  const double scale = std::max(1.0, Eigen::JacobiSVD<Matrix>(AB).singularValues()(0));
  const double tol = rank_tolerance * scale;

  Staircase s;
  s.Q.resize(n, 0);
  Matrix V = B;
  Eigen::Index found = 0;
  bool first = true;
  while (found < n) {
    // Classical Gram-Schmidt, applied twice ("twice is enough"): one pass loses orthogonality
    // in proportion to the condition of V, the second restores it to rounding level.
    if (found > 0)
      for (int pass = 0; pass < 2; ++pass) V -= s.Q * (s.Q.transpose() * V);
    Eigen::JacobiSVD<Matrix> svd(V, Eigen::ComputeThinU);
    const auto& sv = svd.singularValues();
    Eigen::Index r = 0;
    while (r < sv.size() && sv(r) > tol) ++r;
    if (first && r < m) {
      std::ostringstream msg;
      msg << "B: expected full column rank " << m << ", got rank " << r << " (tolerance " << tol
          << ")";
      throw InputError(msg.str());
    }
    if (r == 0) {
      std::ostringstream msg;
      msg << "uncontrollable: rank of the controllability matrix is " << found << " < " << n
          << " (tolerance " << tol << ")";
      throw InputError(msg.str());
    }
    r = std::min(r, n - found);
    const Matrix Qi = svd.matrixU().leftCols(r);
    Matrix Qn(n, found + r);
    Qn << s.Q, Qi;
    s.Q = std::move(Qn);
    s.blocks.push_back(static_cast<int>(r));
    found += r;
    V = A * Qi;
    first = false;
  }
  return s;
}

// Part 1 in staircase coordinates (At = Q^T A Q, Bt = Q^T B). With G = D + N, D =
// blockdiag(i I_{r_i}) and N strictly block upper triangular, and W = K0 G, eq. Y_0G_0
// (G0 = I - G, Y0 = -W) reads  G At - At G - Bt W = At,  linear in (N, W):
//   N At - At N - Bt W = At - (D At - At D).
// Solved in the least-squares sense, minimum norm (complete orthogonal decomposition): the
// solution set is an affine space and the minimum-norm member keeps N and W small.
struct Part1 {
  Matrix G;  // generator in staircase coordinates
  Matrix W;  // K0 G in staircase coordinates
};

Part1 solve_part1(const Matrix& At, const Matrix& Bt, const std::vector<int>& blocks) {
  const Eigen::Index n = At.rows(), m = Bt.cols();
  std::vector<int> level(static_cast<std::size_t>(n));  // block index (1-based) of each row
  {
    Eigen::Index p = 0;
    for (std::size_t b = 0; b < blocks.size(); ++b)
      for (int i = 0; i < blocks[b]; ++i) level[static_cast<std::size_t>(p++)] = int(b) + 1;
  }
  Matrix D = Matrix::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) D(i, i) = level[static_cast<std::size_t>(i)];

  std::vector<std::pair<Eigen::Index, Eigen::Index>> nidx;  // strictly block upper entries
  for (Eigen::Index b = 0; b < n; ++b)
    for (Eigen::Index a = 0; a < n; ++a)
      if (level[static_cast<std::size_t>(a)] < level[static_cast<std::size_t>(b)])
        nidx.emplace_back(a, b);
  const Eigen::Index nn = static_cast<Eigen::Index>(nidx.size());
  const Eigen::Index unknowns = nn + m * n;

  // Column-major vectorisation: entry (i, j) of the n x n residual is row i + j n.
  Matrix S = Matrix::Zero(n * n, unknowns);
  for (Eigen::Index c = 0; c < nn; ++c) {
    const auto [a, b] = nidx[static_cast<std::size_t>(c)];
    // E_ab At - At E_ab: row a gets At(b, :), column b loses At(:, a).
    for (Eigen::Index j = 0; j < n; ++j) S(a + j * n, c) += At(b, j);
    for (Eigen::Index i = 0; i < n; ++i) S(i + b * n, c) -= At(i, a);
  }
  for (Eigen::Index b = 0; b < n; ++b)
    for (Eigen::Index a = 0; a < m; ++a)
      for (Eigen::Index i = 0; i < n; ++i) S(i + b * n, nn + a + b * m) = -Bt(i, a);
  const Matrix R = At - (D * At - At * D);
  const Vector rhs = Eigen::Map<const Vector>(R.data(), n * n);
  const Vector sol = Eigen::CompleteOrthogonalDecomposition<Matrix>(S).solve(rhs);

  Part1 p;
  p.G = D;
  for (Eigen::Index c = 0; c < nn; ++c) {
    const auto [a, b] = nidx[static_cast<std::size_t>(c)];
    p.G(a, b) = sol(c);
  }
  p.W = Eigen::Map<const Matrix>(sol.data() + nn, m, n);
  return p;
}

// The unit upper triangular W with G W = W diag(lambda) (structured_eigenbasis in the header: the
// back substitution there, in the arithmetic of Scalar).
template <typename Scalar>
Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> generator_eigenvectors(
    const Matrix& G_in, const std::vector<int>& blocks) {
  using M = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  const M G = G_in.cast<Scalar>();
  const Eigen::Index n = G.rows();
  std::vector<Eigen::Index> start{0};  // first row of each block
  for (const int r : blocks) start.push_back(start.back() + r);
  const Eigen::Index k = static_cast<Eigen::Index>(blocks.size());
  M W = M::Zero(n, n);
  for (Eigen::Index i = 0; i < k; ++i) {  // block i + 1 (eigenvalue i + 1)
    const Eigen::Index ri = blocks[static_cast<std::size_t>(i)];
    auto Wi = W.middleCols(start[i], ri);
    Wi.middleRows(start[i], ri).setIdentity();
    for (Eigen::Index j = i - 1; j >= 0; --j) {
      const Eigen::Index rj = blocks[static_cast<std::size_t>(j)];
      // Rows of block j: N[j, l] W_i[l] over l = j+1..i, i.e. G's rows of block j from the
      // start of block j + 1 up to the end of block i.
      const Eigen::Index from = start[j + 1], len = start[i + 1] - from;
      Wi.middleRows(start[j], rj) =
          G.block(start[j], from, rj, len) * Wi.middleRows(from, len) / static_cast<Scalar>(i - j);
    }
  }
  return W;
}

// lambda = (1 x r_1, 2 x r_2, ..., k x r_k).
Vector block_eigenvalues(const std::vector<int>& blocks) {
  Vector lambda(std::accumulate(blocks.begin(), blocks.end(), Eigen::Index{0}));
  Eigen::Index p = 0;
  for (std::size_t i = 0; i < blocks.size(); ++i)
    for (int j = 0; j < blocks[i]; ++j) lambda(p++) = static_cast<double>(i + 1);
  return lambda;
}

// Solves X Z = rhs: Cholesky when X is SPD (the designed case), a full-pivoting LU otherwise
// (gains read from a file may be anything; the certificate judges them, this must not throw).
Matrix solve_with(const Matrix& X, const Matrix& rhs) {
  Eigen::LLT<Matrix> llt(X);
  if (llt.info() == Eigen::Success) return llt.solve(rhs);
  return X.fullPivLu().solve(rhs);
}

Matrix symmetric(const Matrix& M) { return 0.5 * (M + M.transpose()); }
ExtendedMatrix symmetric(const ExtendedMatrix& M) { return 0.5L * (M + M.transpose()); }

// d(s) = exp(s G) by Eigen's scaling-and-squaring Pade approximant (exp(0) = I exactly). Only a
// handful of evaluations per design, so there is no point in the eigenbasis fast path here.
Matrix dilation(const Matrix& G, double s) { return (s * G).exp(); }
ExtendedMatrix dilation(const ExtendedMatrix& G, long double s) { return (s * G).exp(); }

// Part 2 at time scale c, in staircase coordinates: the SDP for F_c = c At0 + G, the formula for
// Y, and K_c = Y_c X_c^{-1} with (c At0 + c Bt K_c + G) X_c + X_c (...)^T = 0. Everything after
// the SDP is in long double (from the SDP's projected X, see lmi_sdp.hpp) and rounded once, when
// the design's matrices are formed: the equality then holds to the rounding of its final entries.
struct Part2 {
  bool ok = false;
  int status = 0;
  double kappa = 0;  // the SDP's condition bound of X_c
  std::string message;
  ExtendedMatrix Xc, Kc;
};

Part2 solve_part2(const Matrix& At0, const Matrix& Bt, const Matrix& G, int r, double c) {
  Part2 p;
  const Eigen::Index n = At0.rows();
  const LmiSolution lmi = solve_equality_lmi(c * At0 + G, G, r);
  p.status = lmi.status;
  p.kappa = lmi.kappa;
  p.message = lmi.message;
  // Status 3 (partial success) is accepted: CSDP's accuracy only affects the margins X >= I and
  // G X + X G^T >= I, the equality is restored exactly, and the margins are checked right here.
  if (lmi.status != 0 && lmi.status != 3) return p;
  // CSDP meets the unit margins to its feasibility tolerance (1e-8 relative); anything below 1/2
  // means the solver's answer is not the SDP's optimum, so try another time scale.
  if (!(math::lambda_min_sym(lmi.X) > 0.5 &&
        math::lambda_min_sym(G * lmi.X + lmi.X * G.transpose()) > 0.5)) {
    p.message += " (margins of X not met)";
    return p;
  }
  const ExtendedMatrix& X = lmi.X_extended;
  const ExtendedMatrix F = static_cast<long double>(c) * At0.cast<long double>() +
                           G.cast<long double>();
  const ExtendedMatrix C = F * X + X * F.transpose();
  // B Y + Y^T B^T = -C with Bt = [B1; 0]: the (1,2) block gives B1 Y_2 = -C_12, the (1,1) block
  // is met by the symmetric choice B1 Y_1 = -C_11 / 2; the (2,2) block is the SDP's equality.
  const ExtendedMatrix B1 = Bt.topRows(r).cast<long double>();
  ExtendedMatrix rhsY(r, n);
  rhsY << -0.5L * C.topLeftCorner(r, r), -C.topRightCorner(r, n - r);
  // C contains c Bt Y_c.
  const ExtendedMatrix Yc = B1.colPivHouseholderQr().solve(rhsY) / static_cast<long double>(c);
  p.Xc = X;
  p.Kc = Eigen::LLT<ExtendedMatrix>(X).solve(Yc.transpose()).transpose();
  p.ok = true;
  return p;
}

// The design in the simulator's coordinates (HomogeneousRepresentation, prescribed_time_design.hpp),
// from the staircase-coordinate data (At0 = Q^T A0 Q, Bt = [B1; 0], K0t = K0 Q, the generator G
// and its blocks) and the SDP's long-double (X_c, K_c) at time scale c. In long double throughout:
//  1. zeta = W^{-1} x_t with G W = W diag(lambda): G -> diag(lambda), B -> [B1; 0] (W is unit
//     upper triangular with identity diagonal blocks), A0 -> W^{-1} At0 W with its entries off the
//     structure of eq. hom_A0 (rounding level) set to zero, and X_T = d^{-1} X_c d^{-T} with the
//     diagonal d = d(ln(c/T)) = diag((c/T)^lambda) (see design_in_coordinates);
//  2. eta = diag(X_T)^{-1/2} zeta: X_T gets a unit diagonal, its conditioning close to the best a
//     diagonal scaling allows;
//  3. there eq. (PT-LMI) is projected again (project_onto_tail_equality) and K_T is corrected for
//     the projected X_T by the formula of solve_part2: what the projection leaves of the equality
//     is the long-double rounding of a well-conditioned X (~1e-19 cond), not of the
//     ill-conditioned x_t;
//  4. P_T = X_T^{-1}, and xi = diag(P_T)^{1/2} eta gives P_T a unit diagonal.
// Each matrix is rounded to double once, at the end.
HomogeneousRepresentation homogeneous_representation(const Matrix& At0, const Matrix& Bt,
                                                     const Matrix& K0t, const Matrix& Q,
                                                     const Matrix& G, const std::vector<int>& blocks,
                                                     const Part2& p2, double c, double T) {
  using L = ExtendedMatrix;
  using VectorL = Eigen::Matrix<long double, Eigen::Dynamic, 1>;
  const Eigen::Index n = G.rows(), m = Bt.cols();
  const int r = blocks.front();
  HomogeneousRepresentation h;
  h.lambda = block_eigenvalues(blocks);
  const VectorL lambda = h.lambda.cast<long double>();
  // 1.
  const L W = generator_eigenvectors<long double>(G, blocks);
  const L W_inv = W.triangularView<Eigen::UnitUpper>().solve(L::Identity(n, n));
  L A0 = W_inv * At0.cast<long double>() * W;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j)
      if (lambda(i) != lambda(j) + 1.0L) A0(i, j) = 0.0L;
  L B = L::Zero(n, m);
  B.topRows(r) = Bt.topRows(r).cast<long double>();
  const long double log_ratio =
      std::log(static_cast<long double>(c)) - std::log(static_cast<long double>(T));
  const VectorL d_inv = (-log_ratio * lambda).array().exp();  // d(ln(c/T))^{-1} in zeta
  L X = d_inv.asDiagonal() * L(W_inv * p2.Xc * W_inv.transpose()) * d_inv.asDiagonal();
  // 2.
  const VectorL jacobi = X.diagonal().cwiseSqrt();
  X = jacobi.cwiseInverse().asDiagonal() * X * jacobi.cwiseInverse().asDiagonal();
  A0 = jacobi.cwiseInverse().asDiagonal() * A0 * jacobi.asDiagonal();
  B = jacobi.cwiseInverse().asDiagonal() * B;
  // 3. F = T A0 + G_d; C = F X + X F^T = -T (B Y + Y^T B^T), met by the formula of solve_part2.
  const long double Tl = T;
  const L F = Tl * A0 + L(lambda.asDiagonal());
  project_onto_tail_equality(F, r, X);
  // K_T of the SDP's design transformed (K_T = K_c d(ln(c/T)) in staircase coordinates, x_t =
  // W zeta, zeta = diag(jacobi) eta), then corrected by the least change of Y that meets the
  // equality for the projected X: R = C + T (B Y + Y^T B^T) with Y = K X, and B dY + dY^T B^T = -R
  // by the formula (R's tail block is zero: X meets the tail equality and B Y cannot reach it).
  // Correcting instead of re-forming Y keeps the gain that of the design in x: Y is not unique
  // (any B dY with B dY + dY^T B^T = 0 may be added), and the formula's symmetric choice of the
  // leading block depends on the coordinates it is made in.
  const VectorL d_T = (log_ratio * lambda).array().exp();
  const L K_tr = p2.Kc * W * d_T.asDiagonal() * jacobi.asDiagonal();
  const L BY = B * L(K_tr * X);
  const L R = F * X + X * F.transpose() + Tl * (BY + BY.transpose());
  L rhsY(r, n);
  rhsY << -0.5L * R.topLeftCorner(r, r), -R.topRightCorner(r, n - r);
  const L dY = B.topRows(r).colPivHouseholderQr().solve(rhsY) / Tl;
  const Eigen::LLT<L> llt(X);
  L K = K_tr + L(llt.solve(dY.transpose()).transpose());
  L P = llt.solve(L::Identity(n, n));
  P = L(0.5L * (P + P.transpose()));
  // 4.
  const VectorL sigma = P.diagonal().cwiseSqrt().cwiseInverse();  // x_eta = sigma xi
  P = sigma.asDiagonal() * P * sigma.asDiagonal();
  K = K * sigma.asDiagonal();
  A0 = sigma.cwiseInverse().asDiagonal() * A0 * sigma.asDiagonal();
  B = sigma.cwiseInverse().asDiagonal() * B;
  const VectorL scale = jacobi.cwiseProduct(sigma);  // x_zeta = diag(scale) xi
  const L Phi_t = W * scale.asDiagonal();              // x_t = Phi_t xi
  const L Phi_t_inv = scale.cwiseInverse().asDiagonal() * W_inv;
  const L Ql = Q.cast<long double>();
  h.Phi = L(Ql * Phi_t).cast<double>();
  h.Phi_inv = L(Phi_t_inv * Ql.transpose()).cast<double>();
  h.A0 = A0.cast<double>();
  h.B = B.cast<double>();
  h.K0 = L(K0t.cast<long double>() * Phi_t).cast<double>();
  h.KT = K.cast<double>();
  // P_T is rounded for the settling rate of the loop as exported (lyapunov_rounding.hpp): the
  // closed loop from the rounded A0, B, K_T.
  const L M_exported = Tl * (h.A0.cast<long double>() +
                             h.B.cast<long double>() * h.KT.cast<long double>()) +
                       L(lambda.asDiagonal());
  h.PT = round_for_settling_rate(P, M_exported);
  h.XT = L(sigma.cwiseInverse().asDiagonal() * X * sigma.cwiseInverse().asDiagonal()).cast<double>();
  return h;
}

// The plant's own time scale for the SDP: c0 = 1 / (geometric mean of ||At_{i+1,i}||), the norms
// of the staircase's sub-diagonal blocks, i.e. of the couplings of the integrator chain that
// A0 is (by eq. hom_A0 A0 maps the eigenspace of G_d for i + 1 into that for i; K0 only changes
// the first block row). Why: c A0 = d(ln c) A0 d(-ln c), so the SDPs at every c are the same
// problem up to a congruence, but their objective (the best-conditioned X_c) is not invariant: as
// c / c0 grows, cond X_c -> 1 and the closed loop M = c A0 + c B K_c + G_d rotates ever faster
// (|Im eig M| ~ c / c0: the double integrator's best X at c = 1e6 is ~I with |Im eig M| = 1e6,
// i.e. 1e6 rotations per e-fold of ||x||_d, more than any step budget; and its u is ~||x0||
// instead of ~||x0|| / T^2); as c / c0 shrinks, cond X_c grows until CSDP fails (a chain of three
// at c = 1e-6). Without a chain (one block, A0 = 0) every c gives the same loop: c0 = T.
double plant_time_scale(const Matrix& At, const std::vector<int>& blocks, double T) {
  if (blocks.size() < 2) return T;
  double log_sum = 0.0;
  Eigen::Index start = 0;
  for (std::size_t i = 0; i + 1 < blocks.size(); ++i) {
    const Eigen::Index next = start + blocks[i];
    const Matrix coupling = At.block(next, start, blocks[i + 1], blocks[i]);
    log_sum += std::log(Eigen::JacobiSVD<Matrix>(coupling).singularValues()(0));
    start = next;
  }
  return std::exp(-log_sum / static_cast<double>(blocks.size() - 1));
}

// The SDP is solved at T while T is within a factor W = 4^(k-1) of the plant's time scale c0 (k
// the controllability index), so the designs for T of the order of the plant's time scale are the
// best-conditioned X_T for T itself; else at the nearest end of that window, and the design at T
// is that design dilated (design_in_coordinates): exact, and the loop in homogeneous coordinates
// is then the same for every T beyond the window. Why W grows with k: the best-conditioned X_c of
// a longer chain lies at a larger c / c0 (cond X at c = c0 grows super-exponentially with k, see
// the header), and the random family's certified designs with k = 4, 5, 9 at T / c0 ~ 15..50
// need it; why 4 for k = 2: the double integrator's run at T = 4 takes 2,449 steps with a relative
// settling error of 8.5e-12, at T = 8 11,985 steps and 2.7e-10, at T = 64 93,071 and 2.1e-9
// (rtol 1e-12; the steps grow like the rotation |Im eig M| ~ c / c0).
double sdp_time_scale_window(std::size_t controllability_index) {
  return std::ldexp(1.0, 2 * static_cast<int>(std::max<std::size_t>(controllability_index, 1) - 1));
}

// Time scales tried for the SDP: c = T clamped to the window above first, then c 2^{+-j}
// alternately. 2^12 = 4096 either way covers plants whose best-conditioned scale lies more than
// three decades from it.
std::vector<double> time_scales(double T, double plant_scale, std::size_t controllability_index) {
  const double window = sdp_time_scale_window(controllability_index);
  const double first = std::clamp(T, plant_scale / window, plant_scale * window);
  std::vector<double> c{first};
  for (int j = 1; j <= 12; ++j) {
    c.push_back(first * std::ldexp(1.0, j));
    c.push_back(first * std::ldexp(1.0, -j));
  }
  return c;
}

// K_T, P_T from the unit-time (X, K) (complete_design) and the certificates.
void finish_from_unit_time(PrescribedTimeDesign& d) {
  const Matrix dT = dilation(d.Gd, -std::log(d.T));
  d.KT = d.K * dT;
  d.PT = symmetric(Matrix(dT.transpose() * solve_with(d.X, dT)));
}

// max |eig(M)|, M = T (A0 + B K_T) + G_d (see PrescribedTimeDesign::rotation_rate); infinity if
// the eigensolver does not converge.
double rotation_rate(const PrescribedTimeDesign& d) {
  return math::spectral_radius(d.T * (d.A0 + d.B * d.KT) + d.Gd);
}

// Rotation rate (radians per T) above which the design is repeated at smaller time scales, and
// how many halvings of c are tried. The step count of a run grows in proportion to the rate
// (measured with Adams at rtol 1e-12: ~540 steps per radian on pair 13 of the random family,
// ~330 on the fast-mode plant at rate 17): 64 rad keeps a run at a few 1e4 steps, far below the
// default step cap (2e5), and every design with a moderate rate is left as it was (integrator
// chains n <= 9 turn at <= 44 rad, the paper's oscillator at ~2). 16 halvings reach c = T/65536,
// beyond which the SDP's X is too ill-conditioned for CSDP on every plant tried.
constexpr double kMaxRotationRate = 64.0;
constexpr int kMaxRotationHalvings = 16;

void certify_both(PrescribedTimeDesign& d, const Matrix& XT) {
  d.certificate_unit_time = certify(d.A, d.B, d.G0, d.Y0, d.Gd, d.K0, d.X, d.Y, d.K);
  if (!d.xi.empty()) {
    // The exported representation, in xi: A = A0 - B K0, G0 = I - G_d, Y0 = K0 (G0 - I).
    const HomogeneousRepresentation& h = d.xi;
    const Eigen::Index n = h.lambda.size();
    const Matrix G = h.lambda.asDiagonal();
    const Matrix G0 = Matrix::Identity(n, n) - G;
    d.certificate = certify(d.T * (h.A0 - h.B * h.K0), d.T * h.B, G0, Matrix(-h.K0 * G), G, h.K0,
                            h.XT, h.KT * h.XT, h.KT);
  } else if (d.T == 1.0) {
    d.certificate = d.certificate_unit_time;
  } else {
    d.certificate = certify(d.T * d.A, d.T * d.B, d.G0, d.Y0, d.Gd, d.K0, XT, d.KT * XT, d.KT);
  }
  // The exported pair is judged as exported: (P_T, K_T), not X_T (formed separately); a computed
  // design exports its representation in xi (PrescribedTimeDesign::xi), and the pair rounded in x
  // is reported beside it (the sampled and delayed simulators integrate that one).
  const double in_x = settling_rate_error(d.A0, d.B, d.KT, d.Gd, d.PT, d.T);
  d.certificate.settling_rate_error_x = in_x;
  d.certificate.settling_rate_error =
      d.xi.empty() ? in_x
                   : settling_rate_error(d.xi.A0, d.xi.B, d.xi.KT, Matrix(d.xi.lambda.asDiagonal()),
                                         d.xi.PT, d.T);
  d.rotation_rate = rotation_rate(d);
}

// The design in the given coordinates, without its certificates (design_prescribed_time adds the
// balancing and certifies); X_T = P_T^{-1} formed directly is returned in XT. part1, if given,
// receives the design after Part 1 (before the SDP, which may throw).
PrescribedTimeDesign design_in_coordinates(const Matrix& A, const Matrix& B, double T,
                                           const DesignOptions& options, Matrix& XT,
                                           PrescribedTimeDesign* part1 = nullptr) {
  const auto [n, m] = require_plant(A, B);
  PrescribedTimeDesign d;
  d.A = A;
  d.B = B;
  d.T = T;

  // Part 1.
  const Staircase st = staircase(A, B, options.rank_tolerance);
  const Matrix& Q = st.Q;
  d.block_sizes = st.blocks;
  const Matrix At = Q.transpose() * A * Q;
  const Matrix Bt = Q.transpose() * B;
  const Part1 p1 = solve_part1(At, Bt, st.blocks);
  // G is upper triangular (block upper triangular with scalar diagonal blocks), diagonal >= 1.
  const Matrix K0t =
      p1.G.transpose().triangularView<Eigen::Lower>().solve(p1.W.transpose()).transpose();
  d.Gd = Q * p1.G * Q.transpose();
  d.staircase_basis = Q;
  d.staircase_generator = p1.G;
  d.G0 = Matrix::Identity(n, n) - d.Gd;
  d.Y0 = -p1.W * Q.transpose();  // = K0 (G0 - I) = -K0 G_d
  d.K0 = K0t * Q.transpose();
  d.A0 = A + B * d.K0;
  if (part1 != nullptr) *part1 = d;

  // Part 2 in staircase coordinates, where Bt = [B1; 0] with B1 m x m invertible (r_1 = m).
  const Matrix At0 = At + Bt * K0t;  // Q^T A0 Q
  const int r = st.blocks.front();
  Part2 p2;
  std::string first_failure;
  const std::vector<double> scales =
      options.sdp_time_scale > 0.0
          ? std::vector<double>{options.sdp_time_scale}
          : time_scales(T, plant_time_scale(At, st.blocks, T), st.blocks.size());
  for (const double c : scales) {
    p2 = solve_part2(At0, Bt, p1.G, r, c);
    if (p2.ok) {
      d.sdp_time_scale = c;
      break;
    }
    if (first_failure.empty())
      first_failure = "CSDP status " + std::to_string(p2.status) + ": " + p2.message;
  }
  if (!p2.ok) {
    throw std::runtime_error("design_prescribed_time: the SDP for eq. LMI_Rn failed at every time "
                             "scale tried; at the first, c = " + std::to_string(scales.front()) +
                             ": " + first_failure);
  }
  const double c = d.sdp_time_scale;
  // Unit time: X = d(-ln c) X_c d(-ln c)^T, K = K_c d(ln c) (all in staircase coordinates), then
  // time T: with S = d(ln(c/T)), K_T = K_c S, P_T = S^T X_c^{-1} S and X_T = S^{-1} X_c S^{-T}
  // (for c = T: S = I and X_T = X_c, the SDP's own well-conditioned matrix). In long double from
  // the SDP's projected X_c, each rounded once.
  const ExtendedMatrix Gl = p1.G.cast<long double>(), Ql = Q.cast<long double>();
  const long double lc = std::log(static_cast<long double>(c));
  const ExtendedMatrix Ec = dilation(Gl, -lc);
  const ExtendedMatrix Xt = Ec * p2.Xc * Ec.transpose();
  const ExtendedMatrix Kt = p2.Kc * dilation(Gl, lc);
  d.X = symmetric(ExtendedMatrix(Ql * Xt * Ql.transpose())).cast<double>();
  d.K = ExtendedMatrix(Kt * Ql.transpose()).cast<double>();
  // Y is re-formed from the gain actually used by the controller, so that (X, Y, K) are
  // consistent to rounding and the certificate's eq. LMI_Rn residual is the one of (X, K).
  d.Y = d.K * d.X;
  const long double sT = lc - std::log(static_cast<long double>(T));
  const ExtendedMatrix S = dilation(Gl, sT), Sinv = dilation(Gl, -sT);
  d.KT = ExtendedMatrix(p2.Kc * S * Ql.transpose()).cast<double>();
  const ExtendedMatrix PTt = S.transpose() * Eigen::LLT<ExtendedMatrix>(p2.Xc).solve(S);
  // P_T in x is rounded to nearest: the sampled and delayed simulators integrate it, and their
  // landing tests are tuned to that rounding (round_for_settling_rate would lower the chain
  // n = 10's rate error in x from 1.8e-9 to 3.1e-11, measured).
  d.PT = symmetric(ExtendedMatrix(Ql * PTt * Ql.transpose())).cast<double>();
  XT = symmetric(ExtendedMatrix(Ql * (Sinv * p2.Xc * Sinv.transpose()) * Ql.transpose()))
           .cast<double>();
  d.xi = homogeneous_representation(At0, Bt, K0t, Q, p1.G, st.blocks, p2, c, T);
  return d;
}

// cond(V) above which the design is repeated in balanced coordinates (see design_prescribed_time):
// well-conditioned eigenbases (the paper's oscillator: ~3) keep their design unchanged.
constexpr double kBalancingTrigger = 1e3;

// Power-of-two state scaling s (x = diag(s) x~) that equilibrates the eigenbasis V of G_d: a few
// alternating column and row normalisations of V (Ruiz's equilibration), rows accumulated in s.
// Power-of-two so that the scaling and its undoing are exact in floating point.
Vector balancing_scaling(const PrescribedTimeDesign& d) {
  GeneratorEigenbasis e;
  const Eigen::Index n = d.A.rows();
  Vector s = Vector::Ones(n);
  if (!structured_eigenbasis(d, e)) return s;
  Matrix V = e.V;
  constexpr int kSweeps = 8;  // equilibration converges in a few sweeps; 8 is ample for n <= 10
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    for (Eigen::Index j = 0; j < n; ++j) V.col(j) /= V.col(j).norm();
    for (Eigen::Index i = 0; i < n; ++i) {
      const double r = V.row(i).norm();
      V.row(i) /= r;
      s(i) *= r;
    }
  }
  const double ref = s.maxCoeff();
  for (Eigen::Index i = 0; i < n; ++i) s(i) = std::ldexp(1.0, static_cast<int>(std::lround(std::log2(s(i) / ref))));
  return s;
}

// Undoes the state scaling x = diag(s) x~ exactly (s powers of two): every matrix of the design
// as a function of x, with the certificates recomputed from them.
void undo_scaling(PrescribedTimeDesign& d, const Matrix& A, const Matrix& B, const Vector& s) {
  const auto D = s.asDiagonal();
  const auto Dinv = s.cwiseInverse().asDiagonal();
  d.A = A;
  d.B = B;
  d.G0 = D * d.G0 * Dinv;
  d.Gd = D * d.Gd * Dinv;
  d.Y0 = d.Y0 * Dinv;
  d.K0 = d.K0 * Dinv;
  d.A0 = A + B * d.K0;
  d.X = D * d.X * D;
  d.Y = d.Y * D;
  d.K = d.K * Dinv;
  d.KT = d.KT * Dinv;
  d.PT = Dinv * d.PT * Dinv;
  d.xi.Phi = D * d.xi.Phi;  // xi itself and the matrices in it are unchanged
  d.xi.Phi_inv = d.xi.Phi_inv * Dinv;
  d.state_scaling = s;
}

// Power-of-two diagonal balancing of the pair (Osborne's iteration, LAPACK's dgebal without its
// permutations): x = diag(s) x~ with A~ = diag(s)^-1 A diag(s), B~ = diag(s)^-1 B, such that each
// state's column of A~ (off the diagonal) and its row of [A~ B~] have norms within a factor ~2.
Vector osborne_scaling(const Matrix& A, const Matrix& B) {
  const Eigen::Index n = A.rows();
  Matrix At = A, Bt = B;
  Vector s = Vector::Ones(n);
  constexpr int kSweeps = 32;
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    bool changed = false;
    for (Eigen::Index i = 0; i < n; ++i) {
      double c = 0, r = Bt.row(i).squaredNorm();
      for (Eigen::Index j = 0; j < n; ++j)
        if (j != i) {
          c += At(j, i) * At(j, i);
          r += At(i, j) * At(i, j);
        }
      if (!(c > 0 && r > 0)) continue;
      const int e = static_cast<int>(std::lround(0.25 * std::log2(r / c)));
      if (e == 0) continue;
      const double f = std::ldexp(1.0, e);
      if (!(c * f * f + r / (f * f) < 0.95 * (c + r))) continue;  // dgebal's test
      At.col(i) *= f;
      At.row(i) /= f;
      Bt.row(i) /= f;
      s(i) *= f;
      changed = true;
    }
    if (!changed) break;
  }
  return s;
}

// The design failed in the given coordinates (the SDP at every time scale, or the rank test):
// repeated in balanced coordinates, mapped back exactly: first those that equilibrate Part 1's
// eigenbasis of G_d (balancing_scaling; when Part 1 was reached), then Osborne's balancing of
// the pair. A badly scaled state (x = D x~, D spread over decades: units of mm beside km) makes
// the SDP's X graded by D^2, so that CSDP misses its margins, or puts a singular value of the
// controllability staircase below the rank test's tolerance (relative to ||[A B]||), while the
// same plant in x~ designs (tools/plant_audit.py --random-plants, classes scaled and
// scaled_unstable, seeds 1-3: 8 of 10 such refusals certified with both). The first certified balanced
// design is kept; if none is, the first failure is reported as it was.
PrescribedTimeDesign design_balanced_after_failure(const Matrix& A, const Matrix& B, double T,
                                                   const DesignOptions& options,
                                                   const PrescribedTimeDesign& part1,
                                                   const std::exception_ptr& failure) {
  std::vector<Vector> scalings;
  if (!part1.block_sizes.empty()) scalings.push_back(balancing_scaling(part1));
  scalings.push_back(osborne_scaling(A, B));
  for (const Vector& s : scalings) {
    if ((s.array() == 1.0).all()) continue;
    const auto D = s.asDiagonal();
    const auto Dinv = s.cwiseInverse().asDiagonal();
    Matrix XT_b;
    PrescribedTimeDesign b;
    try {
      b = design_in_coordinates(Matrix(Dinv * A * D), Matrix(Dinv * B), T, options, XT_b);
    } catch (const std::exception&) {
      continue;
    }
    undo_scaling(b, A, B, s);
    certify_both(b, Matrix(D * XT_b * D));
    if (b.certificate.valid()) return b;
  }
  std::rethrow_exception(failure);
}

// The design at the time scales of `options` (one given c, or the automatic sequence), with the
// balancing below; certified.
PrescribedTimeDesign design_with_balancing(const Matrix& A, const Matrix& B, double T,
                                           const DesignOptions& options) {
  Matrix XT;
  PrescribedTimeDesign part1;
  PrescribedTimeDesign d;
  try {
    d = design_in_coordinates(A, B, T, options, XT, &part1);
  } catch (const std::runtime_error&) {
    return design_balanced_after_failure(A, B, T, options, part1, std::current_exception());
  } catch (const math::InputError& e) {
    // Only the rank test's verdict can depend on the state's units; bad sizes, NaN, T cannot.
    if (std::string(e.what()).rfind("uncontrollable", 0) != 0) throw;
    return design_balanced_after_failure(A, B, T, options, part1, std::current_exception());
  }
  certify_both(d, XT);
  // Balancing: when the eigenbasis of G_d is ill-conditioned, the gains cancel large terms
  // (K0 ~ cond(V) ||A||) and the simulator's coordinates inherit that rounding; the design is then
  // repeated for the equilibrated state x~ = diag(s)^{-1} x and mapped back exactly (measured on
  // the fast-mode plant: cond(V) 4.9e7 -> ~1, the rate error of the simulator's coordinates
  // 1.1e-8 -> the exported pair's). The balanced design is kept if its rate error is not worse.
  GeneratorEigenbasis e;
  if (!structured_eigenbasis(d, e) || !(math::condition_number(e.V) > kBalancingTrigger))
    return d;
  const Vector s = balancing_scaling(d);
  if ((s.array() == 1.0).all()) return d;
  const auto D = s.asDiagonal();
  const auto Dinv = s.cwiseInverse().asDiagonal();
  try {
    Matrix XT_b;
    PrescribedTimeDesign b =
        design_in_coordinates(Matrix(Dinv * A * D), Matrix(Dinv * B), T, options, XT_b);
    undo_scaling(b, A, B, s);
    certify_both(b, Matrix(D * XT_b * D));
    if (b.certificate.settling_rate_error <=
        std::max(d.certificate.settling_rate_error, Certificate::kResidualTolerance))
      return b;
  } catch (const std::runtime_error&) {
    // The balanced SDP failed where the unbalanced one did not: keep the latter.
  }
  return d;
}

}  // namespace

PrescribedTimeDesign design_prescribed_time(const Matrix& A, const Matrix& B, double T,
                                            const DesignOptions& options) {
  require_plant(A, B);
  require_T(T);
  if (!(options.rank_tolerance > 0.0 && options.rank_tolerance < 1.0)) {
    std::ostringstream msg;
    msg << "rank_tolerance: expected a number in (0, 1), got " << options.rank_tolerance;
    throw InputError(msg.str());
  }
  if (!(std::isfinite(options.sdp_time_scale) && options.sdp_time_scale >= 0.0)) {
    std::ostringstream msg;
    msg << "sdp_time_scale: expected 0 (automatic) or a finite number > 0, got "
        << options.sdp_time_scale;
    throw InputError(msg.str());
  }
  PrescribedTimeDesign d = design_with_balancing(A, B, T, options);
  if (options.sdp_time_scale > 0.0 || !d.certificate.valid() ||
      !(d.rotation_rate > kMaxRotationRate))
    return d;
  // The closed loop turns too fast for the integrator (see kMaxRotationRate): smaller time scales
  // c trade conditioning for rotation, and each halving of c roughly halves the rate. Halve c
  // while the certificate stays valid, until the rate is at most kMaxRotationRate; keep the last
  // valid design (the slowest).
  DesignOptions fixed = options;
  for (int j = 1; j <= kMaxRotationHalvings; ++j) {
    fixed.sdp_time_scale = d.sdp_time_scale * 0.5;
    PrescribedTimeDesign slower;
    try {
      slower = design_with_balancing(A, B, T, fixed);
    } catch (const std::runtime_error&) {
      break;  // the SDP fails at this time scale (and, in practice, at every smaller one)
    }
    if (!slower.certificate.valid()) break;
    d = std::move(slower);
    if (d.rotation_rate <= kMaxRotationRate) break;
  }
  return d;
}

bool structured_eigenbasis(const PrescribedTimeDesign& d, GeneratorEigenbasis& out) {
  const Matrix& Q = d.staircase_basis;
  const Matrix& G = d.staircase_generator;
  const Eigen::Index n = G.rows();
  if (d.block_sizes.empty() || n == 0 || Q.rows() != n || Q.cols() != n) return false;
  if (std::accumulate(d.block_sizes.begin(), d.block_sizes.end(), 0) != n) return false;
  const Matrix W = generator_eigenvectors<double>(G, d.block_sizes);
  out.V = Q * W;
  out.V_inv = W.triangularView<Eigen::UnitUpper>().solve(Q.transpose());
  if (d.state_scaling.size() == n) {  // x = diag(s) x~, Q the staircase basis of x~
    out.V = d.state_scaling.asDiagonal() * out.V;
    out.V_inv = out.V_inv * d.state_scaling.cwiseInverse().asDiagonal();
  }
  out.lambda = block_eigenvalues(d.block_sizes);
  return true;
}

PrescribedTimeDesign complete_design(const Matrix& A, const Matrix& B, double T, const Matrix& K0,
                                     const Matrix& Gd, const Matrix& X, const Matrix& K) {
  const auto [n, m] = require_plant(A, B);
  require_T(T);
  math::require_shape(K0, m, n, "K0");
  math::require_shape(Gd, n, n, "Gd");
  math::require_shape(X, n, n, "X");
  math::require_shape(K, m, n, "K");
  math::require_finite(K0, "K0");
  math::require_finite(Gd, "Gd");
  math::require_finite(X, "X");
  math::require_finite(K, "K");

  PrescribedTimeDesign d;
  d.A = A;
  d.B = B;
  d.T = T;
  d.K0 = K0;
  d.Gd = Gd;
  d.X = X;
  d.K = K;
  d.G0 = Matrix::Identity(n, n) - Gd;     // eq. gen_Gd with mu = -1
  d.Y0 = K0 * (d.G0 - Matrix::Identity(n, n));
  d.A0 = A + B * K0;
  d.Y = K * X;
  d.sdp_time_scale = T;
  finish_from_unit_time(d);
  // X_T = P_T^{-1} = d(ln T) X d(ln T)^T, formed directly rather than by inverting P_T.
  const Matrix D = dilation(Gd, std::log(T));
  certify_both(d, symmetric(Matrix(D * X * D.transpose())));
  return d;
}

}  // namespace ptsim::design
