#pragma once
// The strict YAML layer of the scenario loader: one YAML document read into checked values, each
// with the key path that leads to it and its position, and errors
// "<file>:<line>:<column>: <key.path>: <message>". It knows no scenario: the sections
// (scenario_sections.hpp) say which keys a mapping allows and what each value must be. Fuzzed
// alone (fuzz/fuzz_yaml_reader.cpp).
//
//  * Scalars are strict: a number is a plain decimal literal (`1`, `-0.5`, `1.0e-3`); `.nan`/`.inf`
//    are recognised and rejected as non-finite; a quoted "1.0" is a string, not a number. Integer
//    fields take integer literals only (`200000`, not `2e5` or `200000.0`). Booleans are
//    `true`/`false` only (not `yes`, `on`, `1` or "true").
//  * Sanity bound: every number must satisfy |value| <= kMaxMagnitude = 1e150, so that the product
//    of any two inputs (A x, B u, ...) is still finite in double precision.
//  * A matrix is a list of rows, `[[0, 1], [-1, 0]]`; a flat list `[a, b]` is one row (1 x 2). A
//    vector is a flat list `[0.2, 0]` or, equivalently, a column `[[0.2], [0]]`. Matrices have at
//    most kMaxMatrixDimension rows and columns, checked before any element is read (YAML aliases
//    can make a short file describe a huge matrix).
//  * One YAML document per text; at most kMaxScenarioBytes; lists and mappings nested at most 499
//    deep (yaml-cpp's depth limit). Control characters in keys or values are shown as \xNN.
//
// Positions. Line and column are 1-based (yaml-cpp's marks + 1). The key path joins mapping keys
// with '.' and list indices as [i], from 0 ("plant.A[1][0]"). A missing key is reported at its
// parent's position; a key with an empty value at the key's position; a YAML syntax error with
// the key path "(syntax)", the document as a whole "(document)". Every value read is recorded
// with its path, so that a rule checked later (simulation::validate_settings) can be reported at
// the key it names (Context::position).

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "math/enum_names.hpp"
#include "math/linalg.hpp"

namespace ptsim::scenario {

using math::Matrix;
using math::Vector;

// The sanity bound on every number of a scenario file (see above).
inline constexpr double kMaxMagnitude = 1e150;
// The largest scenario file (and scenario text) accepted: far above any real scenario (a
// 200 x 200 matrix in full precision is about 1 MB), small enough that reading it is instant.
// Longer files, and devices such as /dev/zero, are refused before parsing.
inline constexpr std::size_t kMaxScenarioBytes = std::size_t{16} << 20;
// The largest number of rows and of columns of a matrix in a scenario (the design's semidefinite
// program is far beyond practical long before: its cost grows like n^6).
inline constexpr long kMaxMatrixDimension = 200;

class ScenarioError : public math::InputError {
 public:
  // A positioned error; line and column 1-based.
  ScenarioError(std::string file, int line, int column, std::string key_path, std::string message);
  // An error without a position (e.g. "cannot open"): what() = "<file>: <message>".
  ScenarioError(std::string file, std::string message);

  const std::string& file() const { return file_; }
  int line() const { return line_; }      // 0 when there is no position
  int column() const { return column_; }  // 0 when there is no position
  // The key path and message with control characters shown as \xNN (as in what()).
  const std::string& key_path() const { return key_path_; }
  const std::string& message() const { return message_; }

 private:
  std::string file_;
  int line_ = 0, column_ = 0;
  std::string key_path_, message_;
};

namespace yaml {

using Index = Eigen::Index;

// A node with the key path that leads to it and the position used in its messages: its own
// mark, or, for an empty value (whose mark yaml-cpp puts at the next token), its key's mark.
struct Value {
  YAML::Node node;
  std::string path;
  YAML::Mark mark;
};

// The file being read: names it in errors and records the position of every value read.
class Context {
 public:
  explicit Context(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }
  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& path,
                         const std::string& message) const;
  [[noreturn]] void fail(const Value& v, const std::string& message) const { fail(v.mark, v.path, message); }

  void record(const Value& v) const { positions_[v.path] = v.mark; }
  // The position of `path` if a value was read there (given = true); else that of its nearest
  // ancestor read (a missing key's parent, as above), given = false.
  struct Position {
    YAML::Mark mark;
    bool given = false;
  };
  Position position(const std::string& path) const;

 private:
  std::string file_;
  // A record of where each value read lies, filled as the values are read (hence mutable: it
  // changes no result, only the positions later messages can name).
  mutable std::map<std::string, YAML::Mark> positions_;
};

// The root of the single document of `text` (see the rules above); recorded with path "".
// Throws ScenarioError without a position for a text longer than kMaxScenarioBytes.
Value read_document(const Context& ctx, const std::string& text);

std::string join(const std::string& parent, const std::string& key);
std::string indexed(const std::string& parent, std::size_t i);
// "1 entry", "3 entries"; "1 number", "3 numbers".
std::string entries_text(std::size_t k);
std::string numbers_text(Index k);
std::string list_of(const std::vector<std::string>& names);
std::string shape(Index rows, Index cols);
// A number derived from the input (an eigenvalue, a bound), to 6 significant digits.
std::string format_number(double x);
// How a node is described after "got" in messages ("an empty value", "'abc'", ...).
std::string describe(const YAML::Node& node);

// The elements of a sequence node as Values.
std::vector<Value> elements(const Context& ctx, const Value& seq);

// A mapping whose keys were checked: each a plain name, allowed, and given once.
class Mapping {
 public:
  Mapping(const Context& ctx, Value self, std::vector<std::string> allowed);
  std::optional<Value> find(const std::string& key) const;
  // A missing key is reported at the parent's position.
  Value required(const std::string& key, const std::string& what) const;
  const Value& self() const { return self_; }

 private:
  struct Entry {
    std::string key;
    Value value;
    int key_line;
  };
  const Context& ctx_;
  Value self_;
  std::vector<std::string> allowed_;
  std::vector<Entry> entries_;
};

// Scalars (the rules above).
double number(const Context& ctx, const Value& v);
double positive(const Context& ctx, const Value& v);  // a number > 0
long long positive_integer(const Context& ctx, const Value& v, long long max_value);  // in [1, max]
std::uint64_t unsigned_integer(const Context& ctx, const Value& v);
bool boolean(const Context& ctx, const Value& v);
std::string text(const Context& ctx, const Value& v);  // a non-empty string

// One of the names of `table` ("expected one of a, b, got 'c'").
template <class E, std::size_t N>
E choice(const Context& ctx, const Value& v, const math::EnumNames<E, N>& table) {
  if (v.node.IsScalar())
    if (auto e = math::value_named(table, v.node.Scalar())) return *e;
  ctx.fail(v, "expected one of " + math::names_list(table) + ", got " + describe(v.node));
}

// A list of rows; a flat list of numbers is one row.
Matrix matrix(const Context& ctx, const Value& v);
// A matrix of the given shape (note: where the shape comes from, for messages).
Matrix matrix_of_shape(const Context& ctx, const Value& v, Index rows, Index cols,
                       const std::string& note);
// A flat list of numbers, or a column [[x1], ..., [xk]]: any length k >= 1 (the sizes a vector
// must have are rules of the fields, simulation::validate_settings).
Vector vector(const Context& ctx, const Value& v);
// The same with exactly n entries (note: where n comes from).
Vector vector(const Context& ctx, const Value& v, Index n, const std::string& note);

}  // namespace yaml
}  // namespace ptsim::scenario
