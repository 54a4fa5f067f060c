#include "io/design_report.hpp"

#include <cstdio>
#include <sstream>

namespace ptsim::io {
namespace {

std::string format_matrix(const math::Matrix& M, const std::string& indent) {
  std::ostringstream out;
  char buf[64];
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    out << indent << "[";
    for (Eigen::Index j = 0; j < M.cols(); ++j) {
      std::snprintf(buf, sizeof buf, "%14.8g", M(i, j));
      out << buf;
    }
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
  return {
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
      {"cond_X", c.cond_X},
      {"cond_G0_minus_I", c.cond_G0_minus_I},
      {"cond_eigenbasis_Gd", c.cond_eigenbasis_Gd},
      {"valid", c.valid()},
      {"failures", c.failures()},
  };
}

nlohmann::json design_to_json(const design::PrescribedTimeDesign& d) {
  return {
      {"A", matrix_to_json(d.A)},   {"B", matrix_to_json(d.B)},   {"T", d.T},
      {"G0", matrix_to_json(d.G0)}, {"Y0", matrix_to_json(d.Y0)}, {"Gd", matrix_to_json(d.Gd)},
      {"K0", matrix_to_json(d.K0)}, {"A0", matrix_to_json(d.A0)}, {"X", matrix_to_json(d.X)},
      {"Y", matrix_to_json(d.Y)},   {"K", matrix_to_json(d.K)},   {"KT", matrix_to_json(d.KT)},
      {"PT", matrix_to_json(d.PT)}, {"block_sizes", d.block_sizes},
      {"certificate", certificate_to_json(d.certificate)},
  };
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
  const auto& c = d.certificate;
  out << "\n  certificate (" << (c.valid() ? "valid" : "INVALID") << ")\n";
  out << in << "residual A G0 - G0 A + B Y0 - A      " << sci(c.residual_sylvester) << "\n";
  out << in << "residual G0 B                        " << sci(c.residual_G0B) << "\n";
  out << in << "residual A0 Gd - (Gd - I) A0         " << sci(c.residual_homogeneity) << "\n";
  out << in << "residual Gd B - B                    " << sci(c.residual_GdB) << "\n";
  out << in << "residual of the LMI_Rn equality      " << sci(c.residual_lmi) << "\n";
  out << in << "residual K X - Y                     " << sci(c.residual_K) << "\n";
  out << in << "lambda_min(X)                        " << sci(c.lambda_min_X) << "\n";
  out << in << "lambda_min(Gd X + X Gd^T)            " << sci(c.lambda_min_GdX) << "\n";
  out << in << "min Re eig(Gd)                       " << sci(c.min_real_eig_Gd) << "\n";
  out << in << "max |Re eig(A0 + B K + Gd)|          " << sci(c.max_abs_real_eig_M) << "\n";
  out << in << "cond(X)                              " << sci(c.cond_X) << "\n";
  out << in << "cond(G0 - I)                         " << sci(c.cond_G0_minus_I) << "\n";
  out << in << "cond(eigenbasis of Gd)               " << sci(c.cond_eigenbasis_Gd) << "\n";
  for (const auto& f : c.failures()) out << in << "FAILED: " << f << "\n";
  return out.str();
}

}  // namespace ptsim::io
