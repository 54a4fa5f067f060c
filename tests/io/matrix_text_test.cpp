// Tests of the matrix literal parser used by `ptsim design --A ... --B ...`.
#include "io/matrix_text.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using ptsim::io::parse_matrix;
using ptsim::math::InputError;
using ::testing::HasSubstr;

namespace {

std::string error_of(const std::string& text) {
  try {
    parse_matrix(text, "--A");
  } catch (const InputError& e) {
    return e.what();
  }
  return "no error";
}

TEST(MatrixText, ParsesRowsAndColumns) {
  const auto M = parse_matrix("0 1; -1 0", "--A");
  ASSERT_EQ(M.rows(), 2);
  ASSERT_EQ(M.cols(), 2);
  // Exact: the literals are representable doubles and strtod is correctly rounded.
  EXPECT_EQ(M(0, 1), 1.0);
  EXPECT_EQ(M(1, 0), -1.0);
  const auto col = parse_matrix("0; 1", "--B");
  EXPECT_EQ(col.rows(), 2);
  EXPECT_EQ(col.cols(), 1);
  const auto row = parse_matrix("1, 2.5e-3", "--K");
  EXPECT_EQ(row.rows(), 1);
  EXPECT_EQ(row(0, 1), 2.5e-3);
  EXPECT_EQ(parse_matrix("1 2;", "--A").rows(), 1);  // trailing ';' tolerated
}

TEST(MatrixText, RejectsMalformedText) {
  EXPECT_THAT(error_of(""), HasSubstr("row 1 is empty"));
  EXPECT_THAT(error_of("1 x; 2 3"), HasSubstr("--A: row 1, entry 2 is 'x', expected a number"));
  EXPECT_THAT(error_of("1 2; 3"), HasSubstr("row 2 has 1 entries, expected 2"));
  EXPECT_THAT(error_of("1;;2"), HasSubstr("row 2 is empty"));
  EXPECT_THAT(error_of("1e999"), HasSubstr("within double range"));
}

// Underflow is not an error: subnormals are numbers (strtod flags them with ERANGE), in decimal
// as in hexadecimal form (a fuzzing finding: fuzz/regressions/matrix_text/); ground truth:
// std::numeric_limits<double>::denorm_min().
TEST(MatrixText, AcceptsSubnormalsInEveryForm) {
  const double tiny = std::numeric_limits<double>::denorm_min();
  EXPECT_EQ(parse_matrix("4.9406564584124654e-324", "--A")(0, 0), tiny);
  EXPECT_EQ(parse_matrix("0x1p-1074", "--A")(0, 0), tiny);
  EXPECT_EQ(parse_matrix("-1e-400", "--A")(0, 0), 0.0);  // rounds to (negative) zero
  EXPECT_THAT(error_of("-1e999"), HasSubstr("within double range"));
}

TEST(MatrixText, ReadsNonFiniteSoThatCallersCanNameThem) {
  const auto M = parse_matrix("nan inf", "--A");
  EXPECT_TRUE(std::isnan(M(0, 0)));
  EXPECT_TRUE(std::isinf(M(0, 1)));
  EXPECT_THROW(ptsim::math::require_finite(M, "--A"), InputError);
}

}  // namespace
