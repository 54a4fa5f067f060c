// Fuzz target: the strict YAML layer alone (engine/scenario/yaml_reader.hpp), without the
// scenario's schema. The document is read, then every node is visited the way the sections read
// them: a mapping through yaml::Mapping with its own keys allowed (key checks, duplicates), a
// sequence as a matrix and as a vector, a scalar as a number, an integer, a boolean and a string.
//
// Expected outcome of bad input: ScenarioError, for the document or for any single read. Any
// other exception (a YAML::Exception escaping the reader), a crash, a sanitizer report, a hang or
// a broken contract is a finding. Contracts (FUZZ_CHECK): every ScenarioError as in
// scenario_error_check.hpp; a number read is finite and |x| <= kMaxMagnitude; a matrix read has at
// most kMaxMatrixDimension rows and columns.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_check.hpp"
#include "scenario/yaml_reader.hpp"
#include "scenario_error_check.hpp"

namespace {

namespace yaml = ptsim::scenario::yaml;
using ptsim::scenario::ScenarioError;

// Runs one read; a ScenarioError is an expected outcome (checked), anything else escapes.
template <class F>
void attempt(F read) {
  try {
    read();
  } catch (const ScenarioError& e) {
    check_error(e);
  }
}

void visit(const yaml::Context& ctx, const yaml::Value& v, int depth) {
  if (depth > 8) return;  // the reader's own depth limit is yaml-cpp's; the visit stays short
  if (v.node.IsMap()) {
    std::vector<std::string> keys;
    for (auto it = v.node.begin(); it != v.node.end(); ++it)
      if (it->first.IsScalar()) keys.push_back(it->first.Scalar());
    attempt([&] {
      const yaml::Mapping map(ctx, v, keys);
      for (const auto& key : keys)
        if (auto child = map.find(key)) visit(ctx, *child, depth + 1);
    });
  } else if (v.node.IsSequence()) {
    attempt([&] {
      const ptsim::math::Matrix M = yaml::matrix(ctx, v);
      FUZZ_CHECK(M.rows() <= ptsim::scenario::kMaxMatrixDimension &&
                     M.cols() <= ptsim::scenario::kMaxMatrixDimension,
                 "a matrix of at most kMaxMatrixDimension rows and columns");
    });
    attempt([&] { yaml::vector(ctx, v); });
    if (v.node.size() <= static_cast<std::size_t>(ptsim::scenario::kMaxMatrixDimension))
      for (const auto& e : yaml::elements(ctx, v)) visit(ctx, e, depth + 1);
  } else {
    attempt([&] {
      const double x = yaml::number(ctx, v);
      FUZZ_CHECK(std::isfinite(x) && std::abs(x) <= ptsim::scenario::kMaxMagnitude,
                 "a number is finite and within kMaxMagnitude");
    });
    attempt([&] { yaml::positive_integer(ctx, v, 1000); });
    attempt([&] { yaml::unsigned_integer(ctx, v); });
    attempt([&] { yaml::boolean(ctx, v); });
    attempt([&] { yaml::text(ctx, v); });
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const yaml::Context ctx(kPath);
  attempt([&] { visit(ctx, yaml::read_document(ctx, text), 0); });
  return 0;
}
