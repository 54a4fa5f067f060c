// Fuzz target: the matrix literal parser of `ptsim design --A/--B` (engine/io/matrix_text.hpp),
// with the finiteness check the command applies next (engine/cli/design_command.cpp). The design
// itself (CSDP, milliseconds per call) is kept out of the loop.
//
// Expected outcome of bad input: math::InputError. Any other exception, a crash, a sanitizer report
// or a broken contract (FUZZ_CHECK) is a finding. Contract checked on success: a non-empty matrix
// with no more entries than the text has characters, and printing it with 17 significant digits
// and parsing that again gives the same matrix bit for bit (the parser reads what it accepts).

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>

#include "fuzz_check.hpp"
#include "io/matrix_text.hpp"

namespace {

std::string to_literal(const ptsim::math::Matrix& M) {
  std::ostringstream out;
  out.precision(17);
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    if (i) out << "; ";
    for (Eigen::Index j = 0; j < M.cols(); ++j) out << (j ? " " : "") << M(i, j);
  }
  return out.str();
}

bool same_bits(const ptsim::math::Matrix& X, const ptsim::math::Matrix& Y) {
  return X.rows() == Y.rows() && X.cols() == Y.cols() &&
         std::memcmp(X.data(), Y.data(), sizeof(double) * static_cast<std::size_t>(X.size())) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  ptsim::math::Matrix M;
  try {
    M = ptsim::io::parse_matrix(text, "--A");
    ptsim::math::require_finite(M, "--A");  // nan/inf are rejected next, as `ptsim design` does
  } catch (const ptsim::math::InputError&) {
    return 0;  // expected: bad input is rejected with a message naming the field, row and entry
  }
  FUZZ_CHECK(M.rows() >= 1 && M.cols() >= 1, "a parsed matrix is not empty");
  FUZZ_CHECK(static_cast<std::size_t>(M.size()) <= size, "one entry needs at least one character");
  // Every entry is finite, so printing with 17 digits is exact; the re-parse is outside the try:
  // rejecting what the parser itself accepted would be a finding too.
  FUZZ_CHECK(same_bits(ptsim::io::parse_matrix(to_literal(M), "--A"), M),
             "printing a parsed matrix and parsing it again gives the same matrix");
  return 0;
}
