#pragma once
// Numeric constants of the engine, defined once here (C++17 inline variables) instead of in each
// file's anonymous namespace: copies of one name there cannot share a translation unit, and the
// sanitizer build (tools/test-sanitize) compiles each library as a unity build.

#include <limits>

namespace ptsim {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace ptsim
