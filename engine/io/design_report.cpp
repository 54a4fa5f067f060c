#include "io/design_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <vector>

namespace ptsim::io {
namespace {

// Text rendering only (--json keeps full values): an entry below kDisplayZero times the largest
// |entry| of its matrix is printed as 0. 1e-12 is ~5e3 eps: the rounding level of matrices formed
// by a few products of O(n) terms each (e.g. 1.8660525e-17 next to entries of size 2), while the
// smallest meaningful entries of the designs are far above it (the weights of P_T span at most
// ~1e10 for the designs that pass their certificate).
constexpr double kDisplayZero = 1e-12;

// Right-aligned columns of common width, two spaces apart, so that no two entries run together.
std::string format_matrix(const math::Matrix& M, const std::string& indent) {
  const double largest = M.size() > 0 ? M.cwiseAbs().maxCoeff() : 0.0;
  std::vector<std::string> cells;
  std::size_t width = 1;
  char buf[64];
  for (Eigen::Index i = 0; i < M.rows(); ++i)
    for (Eigen::Index j = 0; j < M.cols(); ++j) {
      const double v = std::abs(M(i, j)) < kDisplayZero * largest ? 0.0 : M(i, j);
      std::snprintf(buf, sizeof buf, "%.8g", v);
      cells.emplace_back(buf);
      width = std::max(width, cells.back().size());
    }
  std::ostringstream out;
  std::size_t k = 0;
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    out << indent << "[";
    for (Eigen::Index j = 0; j < M.cols(); ++j, ++k)
      out << "  " << std::string(width - cells[k].size(), ' ') << cells[k];
    out << " ]\n";
  }
  return out.str();
}

std::string sci(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3e", v);
  return buf;
}

}  // namespace

using math::Matrix;

nlohmann::json matrix_to_json(const math::Matrix& M) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index j = 0; j < M.cols(); ++j) row.push_back(M(i, j));
    rows.push_back(row);
  }
  return rows;
}

nlohmann::json certificate_to_json(const design::Certificate& c) {
  nlohmann::json j = {
      {"residual_sylvester", c.residual_sylvester},
      {"residual_G0B", c.residual_G0B},
      {"residual_homogeneity", c.residual_homogeneity},
      {"residual_GdB", c.residual_GdB},
      {"residual_lmi", c.residual_lmi},
      {"residual_K", c.residual_K},
      {"lambda_min_X", c.lambda_min_X},
      {"lambda_min_GdX", c.lambda_min_GdX},
      {"min_real_eig_Gd", c.min_real_eig_Gd},
      {"max_abs_real_eig_M", c.max_abs_real_eig_M},
      {"settling_rate_error", c.settling_rate_error},
      {"cond_X", c.cond_X},
      {"cond_G0_minus_I", c.cond_G0_minus_I},
      {"cond_eigenbasis_Gd", c.cond_eigenbasis_Gd},
      {"valid", c.valid()},
      {"failures", c.failures()},
  };
  // Only when it has been computed (ptsim design computes it; a run file's design may not have).
  if (c.settling_rate_error_integrated)
    j["settling_rate_error_integrated"] = *c.settling_rate_error_integrated;
  if (c.settling_rate_error_x) j["settling_rate_error_x"] = *c.settling_rate_error_x;
  return j;
}

nlohmann::json homogeneous_representation_to_json(const design::HomogeneousRepresentation& h) {
  return {
      {"Phi", matrix_to_json(h.Phi)}, {"Phi_inv", matrix_to_json(h.Phi_inv)},
      {"lambda", matrix_to_json(Matrix(h.lambda))}, {"A0", matrix_to_json(h.A0)},
      {"B", matrix_to_json(h.B)},     {"K0", matrix_to_json(h.K0)},
      {"KT", matrix_to_json(h.KT)},   {"PT", matrix_to_json(h.PT)},
      {"XT", matrix_to_json(h.XT)},
  };
}

nlohmann::json design_to_json(const design::PrescribedTimeDesign& d) {
  nlohmann::json j = {
      {"A", matrix_to_json(d.A)},   {"B", matrix_to_json(d.B)},   {"T", d.T},
      {"G0", matrix_to_json(d.G0)}, {"Y0", matrix_to_json(d.Y0)}, {"Gd", matrix_to_json(d.Gd)},
      {"K0", matrix_to_json(d.K0)}, {"A0", matrix_to_json(d.A0)}, {"X", matrix_to_json(d.X)},
      {"Y", matrix_to_json(d.Y)},   {"K", matrix_to_json(d.K)},   {"KT", matrix_to_json(d.KT)},
      {"PT", matrix_to_json(d.PT)}, {"block_sizes", d.block_sizes},
      {"certificate", certificate_to_json(d.certificate)},
  };
  if (!d.xi.empty()) j["xi"] = homogeneous_representation_to_json(d.xi);
  return j;
}

std::string design_to_text(const design::PrescribedTimeDesign& d) {
  std::ostringstream out;
  const std::string in = "    ";
  out << "Prescribed-time design (Polyakov & Krstic, Theorem 1), n = " << d.A.rows()
      << ", m = " << d.B.cols() << ", T = " << d.T << "\n";
  out << "  controllability blocks r_i:";
  for (int r : d.block_sizes) out << " " << r;
  out << "\n\n";
  auto section = [&](const char* title, const math::Matrix& M) {
    out << "  " << title << "\n" << format_matrix(M, in);
  };
  section("G0   (eq. Y_0G_0: A G0 - G0 A + B Y0 = A, G0 B = 0)", d.G0);
  section("Y0", d.Y0);
  section("Gd   (generator of the dilation d(s) = exp(s Gd), Gd = I - G0)", d.Gd);
  section("K0   (K0 = Y0 (G0 - I)^-1)", d.K0);
  section("A0   (A0 = A + B K0, A0 Gd = (Gd - I) A0)", d.A0);
  section("X    (eq. LMI_Rn)", d.X);
  section("Y", d.Y);
  section("K    (K = Y X^-1)", d.K);
  section("KT   (K d(-ln T))", d.KT);
  section("PT   (d(-ln T)^T X^-1 d(-ln T): the norm of Theorem 1, part 3)", d.PT);
  if (!d.xi.empty()) {
    out << "\n  in the simulator's coordinates xi, x = Phi xi (the exported pair: the certificate "
           "below is of these)\n";
    section("Phi", d.xi.Phi);
    section("lambda (Gd = diag(lambda) in xi)", Matrix(d.xi.lambda.transpose()));
    section("A0 in xi", d.xi.A0);
    section("B in xi", d.xi.B);
    section("K0 in xi", d.xi.K0);
    section("KT in xi", d.xi.KT);
    section("PT in xi", d.xi.PT);
  }
  const auto& c = d.certificate;
  out << "\n  certificate (" << (c.valid() ? "valid" : "INVALID") << ")\n";
  // The certificate is that of the feedback at time T (prescribed_time_design.hpp): its X is
  // X_T = P_T^-1 and its K is K_T, so the labels name those matrices.
  const auto line = [&](const char* label, double value) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%-46s%s\n", label, sci(value).c_str());
    out << in << buf;
  };
  line("residual A G0 - G0 A + B Y0 - A", c.residual_sylvester);
  line("residual G0 B", c.residual_G0B);
  line("residual A0 Gd - (Gd - I) A0", c.residual_homogeneity);
  line("residual Gd B - B", c.residual_GdB);
  line("residual of the LMI_Rn equality (time T)", c.residual_lmi);
  line("residual K_T P_T^-1 - Y_T", c.residual_K);
  line("settling-rate error, exported (P_T, K_T)", c.settling_rate_error);
  if (c.settling_rate_error_integrated)
    line("settling-rate error, simulator coordinates", *c.settling_rate_error_integrated);
  if (c.settling_rate_error_x && !d.xi.empty())
    line("settling-rate error, (P_T, K_T) in x", *c.settling_rate_error_x);
  line("lambda_min(P_T^-1)", c.lambda_min_X);
  line("lambda_min(Gd P_T^-1 + P_T^-1 Gd^T)", c.lambda_min_GdX);
  line("min Re eig(Gd)", c.min_real_eig_Gd);
  line("max |Re eig(T A0 + T B K_T + Gd)| / norm", c.max_abs_real_eig_M);
  line("cond(P_T^-1) = cond(P_T)", c.cond_X);
  line("cond(G0 - I)", c.cond_G0_minus_I);
  line("cond(eigenbasis of Gd)", c.cond_eigenbasis_Gd);
  out << in << "(entries below " << kDisplayZero
      << " times their matrix's largest entry are shown as 0; --json has full values)\n";
  for (const auto& f : c.failures()) out << in << "FAILED: " << f << "\n";
  return out.str();
}

}  // namespace ptsim::io
