#pragma once
// MATLAB-style matrix literals, as typed on the command line: rows separated by ';', entries by
// spaces or commas, e.g. "0 1; -1 0" (2x2), "0; 1" (2x1), "1 0" (1x2). Entries are parsed with
// strtod (so "1e-3", "inf" and "nan" are read, then rejected by the callers' finiteness checks
// with a message naming the entry).

#include <string>

#include "math/linalg.hpp"

namespace ptsim::io {

// Throws math::InputError naming `field`, the row and column and what was expected for: an empty
// text, an empty row, a token that is not a number, rows of different lengths.
math::Matrix parse_matrix(const std::string& text, const std::string& field);

}  // namespace ptsim::io
