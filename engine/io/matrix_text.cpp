#include "io/matrix_text.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <vector>

namespace ptsim::io {
namespace {

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> parts;
  std::string current;
  for (char c : text) {
    if (c == sep) {
      parts.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  parts.push_back(current);
  return parts;
}

}  // namespace

math::Matrix parse_matrix(const std::string& text, const std::string& field) {
  std::vector<std::vector<double>> rows;
  const auto row_texts = split(text, ';');
  for (std::size_t i = 0; i < row_texts.size(); ++i) {
    std::string row = row_texts[i];
    for (char& c : row)
      if (c == ',' || c == '\t' || c == '\n' || c == '\r') c = ' ';
    std::istringstream tokens(row);
    std::vector<double> values;
    std::string token;
    while (tokens >> token) {
      errno = 0;
      char* end = nullptr;
      const double v = std::strtod(token.c_str(), &end);
      // ERANGE also flags underflow (a subnormal such as 4.9e-324, which strtod returns exactly
      // or rounded towards 0): that is a representable number; only overflow is out of range
      // (the fuzzer found 0x1p-1074 accepted while its decimal form was rejected).
      const bool overflow = errno == ERANGE && std::abs(v) > 1.0;
      if (end == token.c_str() || *end != '\0' || overflow) {
        std::ostringstream msg;
        msg << field << ": row " << i + 1 << ", entry " << values.size() + 1 << " is '" << token
            << "', expected a number" << (overflow ? " within double range" : "");
        throw math::InputError(msg.str());
      }
      values.push_back(v);
    }
    if (values.empty()) {
      // A single trailing ';' ("1 2;") is tolerated; any other empty row is an error.
      if (i + 1 == row_texts.size() && i > 0) continue;
      std::ostringstream msg;
      msg << field << ": row " << i + 1 << " is empty, expected numbers separated by spaces"
          << " and rows separated by ';' (e.g. \"0 1; -1 0\")";
      throw math::InputError(msg.str());
    }
    if (!rows.empty() && values.size() != rows.front().size()) {
      std::ostringstream msg;
      msg << field << ": row " << i + 1 << " has " << values.size() << " entries, expected "
          << rows.front().size() << " like row 1";
      throw math::InputError(msg.str());
    }
    rows.push_back(std::move(values));
  }
  math::Matrix M(static_cast<Eigen::Index>(rows.size()),
                 static_cast<Eigen::Index>(rows.front().size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < rows[i].size(); ++j) M(i, j) = rows[i][j];
  return M;
}

}  // namespace ptsim::io
