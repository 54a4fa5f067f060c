#include "scenario/yaml_reader.hpp"

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <utility>

namespace ptsim::scenario {
namespace {

// Control characters (a NUL byte in a key would end what() early, found by fuzzing) are shown
// as \xNN, so that a message is always one complete line.
std::string printable(const std::string& text) {
  std::string out;
  for (unsigned char c : text) {
    if (c < 0x20 || c == 0x7f) {
      static const char* hex = "0123456789abcdef";
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

std::string format_error(const std::string& file, int line, int column, const std::string& key_path,
                         const std::string& message) {
  std::ostringstream out;
  out << printable(file) << ':' << line << ':' << column << ": ";
  if (!key_path.empty()) out << printable(key_path) << ": ";
  out << printable(message);
  return out.str();
}

}  // namespace

ScenarioError::ScenarioError(std::string file, int line, int column, std::string key_path,
                             std::string message)
    : math::InputError(format_error(file, line, column, key_path, message)),
      file_(std::move(file)),
      line_(line),
      column_(column),
      key_path_(printable(key_path)),
      message_(printable(message)) {}

ScenarioError::ScenarioError(std::string file, std::string message)
    : math::InputError(printable(file) + ": " + printable(message)),
      file_(std::move(file)),
      message_(printable(message)) {}

namespace yaml {
namespace {

// Shown as the key path of errors about the document as a whole.
const char* const kDocumentPath = "(document)";

// ---- scalars -------------------------------------------------------------------------------

bool is_digit(char c) { return c >= '0' && c <= '9'; }

// [-+]? (digits [. digits?] | . digits) ([eE] [-+]? digits)?   (YAML 1.2 core schema float/int)
bool is_decimal_literal(const std::string& s) {
  std::size_t i = 0;
  const std::size_t n = s.size();
  if (i < n && (s[i] == '+' || s[i] == '-')) ++i;
  std::size_t digits = 0;
  while (i < n && is_digit(s[i])) ++i, ++digits;
  if (i < n && s[i] == '.') {
    ++i;
    while (i < n && is_digit(s[i])) ++i, ++digits;
  }
  if (digits == 0) return false;
  if (i < n && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    if (i < n && (s[i] == '+' || s[i] == '-')) ++i;
    std::size_t exp_digits = 0;
    while (i < n && is_digit(s[i])) ++i, ++exp_digits;
    if (exp_digits == 0) return false;
  }
  return i == n;
}

// [-+]? digits
bool is_integer_literal(const std::string& s) {
  std::size_t i = (!s.empty() && (s[0] == '+' || s[0] == '-')) ? 1 : 0;
  if (i == s.size()) return false;
  for (; i < s.size(); ++i)
    if (!is_digit(s[i])) return false;
  return true;
}

// The spellings of infinity and NaN of YAML (.inf, .nan, ...) and of strtod (inf, nan, ...).
bool is_nonfinite_literal(const std::string& s) {
  std::string t = (!s.empty() && (s[0] == '+' || s[0] == '-')) ? s.substr(1) : s;
  for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return t == ".inf" || t == "inf" || t == "infinity" || t == ".nan" || t == "nan";
}

// Plain scalars and scalars explicitly tagged as numbers may be numbers; quoted ones are strings.
bool numeric_tag(const YAML::Node& node, const char* yaml_type) {
  const std::string& tag = node.Tag();
  return tag == "?" || tag == std::string("tag:yaml.org,2002:") + yaml_type;
}

// Records where each YAML document starts; ignores everything else.
struct DocumentCounter final : YAML::EventHandler {
  std::vector<YAML::Mark> starts;
  void OnDocumentStart(const YAML::Mark& mark) override { starts.push_back(mark); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                       YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t,
                  YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};
constexpr std::size_t kMaxDocuments = 16;

std::string too_large_message() {
  return "expected a scenario file of at most " + std::to_string(kMaxScenarioBytes >> 20) +
         " MiB, got more (a scenario is a few kB of YAML)";
}

}  // namespace

void Context::fail(const YAML::Mark& mark, const std::string& path,
                   const std::string& message) const {
  // yaml-cpp marks are 0-based; a null mark (-1) means "no position": the document's start.
  const int line = mark.line >= 0 ? mark.line + 1 : 1;
  const int column = mark.column >= 0 ? mark.column + 1 : 1;
  throw ScenarioError(file_, line, column, path.empty() ? kDocumentPath : path, message);
}

Context::Position Context::position(const std::string& path) const {
  std::string p = path;
  for (bool given = true;; given = false) {
    if (auto it = positions_.find(p); it != positions_.end()) return {it->second, given};
    if (p.empty()) return {YAML::Mark(), false};
    // The parent: up to the last '.' or '['.
    const std::size_t cut = p.find_last_of(".[");
    p = cut == std::string::npos ? std::string() : p.substr(0, cut);
  }
}

std::string join(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}
std::string indexed(const std::string& parent, std::size_t i) {
  return parent + "[" + std::to_string(i) + "]";
}
std::string format_number(double x) {
  std::ostringstream out;
  out.precision(6);
  out << x;
  return out.str();
}

std::string shape(Index rows, Index cols) { return std::to_string(rows) + "x" + std::to_string(cols); }
// "1 entry", "3 entries".
std::string entries_text(std::size_t k) {
  return std::to_string(k) + (k == 1 ? " entry" : " entries");
}
// "1 number", "3 numbers".
std::string numbers_text(Eigen::Index k) {
  return std::to_string(k) + (k == 1 ? " number" : " numbers");
}
std::string list_of(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

// How a node is described after "got" in messages.
std::string describe(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null: return "an empty value";
    case YAML::NodeType::Sequence: return node.size() == 0 ? "an empty sequence" : "a sequence";
    case YAML::NodeType::Map: return "a mapping";
    case YAML::NodeType::Scalar:
      if (node.Tag() == "!") return "the quoted string \"" + node.Scalar() + "\"";
      return "'" + node.Scalar() + "'";
    default: return "nothing";
  }
}

// A node with the key path that leads to it and the position used in its messages: its own
std::vector<Value> elements(const Context& ctx, const Value& seq) {
  std::vector<Value> out;
  std::size_t i = 0;
  for (auto it = seq.node.begin(); it != seq.node.end(); ++it, ++i) {
    const YAML::Node child = *it;
    out.push_back({child, indexed(seq.path, i), child.IsNull() ? seq.mark : child.Mark()});
    ctx.record(out.back());
  }
  return out;
}

Mapping::Mapping(const Context& ctx, Value self, std::vector<std::string> allowed)
    : ctx_(ctx), self_(std::move(self)), allowed_(std::move(allowed)) {
  if (!self_.node.IsMap())
    ctx_.fail(self_, "expected a mapping with keys " + list_of(allowed_) + ", got " +
                         describe(self_.node));
  for (auto it = self_.node.begin(); it != self_.node.end(); ++it) {
    const YAML::Node key = it->first;
    if (!key.IsScalar())
      ctx_.fail(key.Mark(), self_.path, "expected a key name, got " + describe(key) + " as a key");
    const std::string name = key.Scalar();
    const std::string path = join(self_.path, name);
    bool known = false;
    for (const auto& a : allowed_) known = known || a == name;
    if (!known)
      ctx_.fail(key.Mark(), path,
                "unknown key; allowed keys " +
                    (self_.path.empty() ? std::string("at the top level") : "of " + self_.path) +
                    ": " + list_of(allowed_));
    for (const auto& e : entries_)
      if (e.key == name)
        ctx_.fail(key.Mark(), path,
                  "duplicate key (first given at line " + std::to_string(e.key_line + 1) + ")");
    const YAML::Node value = it->second;
    entries_.push_back(
        {name, Value{value, path, value.IsNull() ? key.Mark() : value.Mark()}, key.Mark().line});
    ctx_.record(entries_.back().value);
  }
}

std::optional<Value> Mapping::find(const std::string& key) const {
  for (const auto& e : entries_)
    if (e.key == key) return e.value;
  return std::nullopt;
}

Value Mapping::required(const std::string& key, const std::string& what) const {
  if (auto v = find(key)) return *v;
  ctx_.fail(self_.mark, join(self_.path, key), "required key missing: " + what);
}

double number(const Context& ctx, const Value& v) {
  const YAML::Node& node = v.node;
  if (!node.IsScalar() || !(numeric_tag(node, "float") || numeric_tag(node, "int")))
    ctx.fail(v, "expected a number, got " + describe(node));
  const std::string& text = node.Scalar();
  if (is_nonfinite_literal(text)) ctx.fail(v, "expected a finite number, got " + text);
  if (!is_decimal_literal(text)) ctx.fail(v, "expected a number, got " + describe(node));
  const double x = std::strtod(text.c_str(), nullptr);  // overflow gives inf: caught below
  if (!std::isfinite(x) || std::abs(x) > kMaxMagnitude)
    ctx.fail(v, "expected |value| <= 1e150 (sanity bound on every number), got " + text);
  return x;
}

double positive(const Context& ctx, const Value& v) {
  const double x = number(ctx, v);
  if (!(x > 0)) ctx.fail(v, "expected a value > 0, got " + v.node.Scalar());
  return x;
}

long long positive_integer(const Context& ctx, const Value& v, long long max_value) {
  const YAML::Node& node = v.node;
  if (!node.IsScalar() || !numeric_tag(node, "int"))
    ctx.fail(v, "expected an integer, got " + describe(node));
  const std::string& text = node.Scalar();
  if (!is_integer_literal(text)) ctx.fail(v, "expected an integer, got " + describe(node));
  errno = 0;
  const long long x = std::strtoll(text.c_str(), nullptr, 10);
  if (errno == ERANGE || x <= 0 || x > max_value)
    ctx.fail(v, "expected an integer in [1, " + std::to_string(max_value) + "], got " + text);
  return x;
}

std::uint64_t unsigned_integer(const Context& ctx, const Value& v) {
  const YAML::Node& node = v.node;
  if (!node.IsScalar() || !numeric_tag(node, "int"))
    ctx.fail(v, "expected a non-negative integer, got " + describe(node));
  const std::string& text = node.Scalar();
  if (!is_integer_literal(text) || text[0] == '-')
    ctx.fail(v, "expected a non-negative integer, got " + describe(node));
  errno = 0;
  const unsigned long long x = std::strtoull(text.c_str(), nullptr, 10);
  if (errno == ERANGE || x > std::numeric_limits<std::uint64_t>::max())
    ctx.fail(v, "expected a non-negative integer < 2^64, got " + text);
  return static_cast<std::uint64_t>(x);
}

bool boolean(const Context& ctx, const Value& v) {
  const YAML::Node& node = v.node;
  if (node.IsScalar() && numeric_tag(node, "bool")) {
    const std::string& t = node.Scalar();
    if (t == "true" || t == "True" || t == "TRUE") return true;
    if (t == "false" || t == "False" || t == "FALSE") return false;
  }
  ctx.fail(v, "expected true or false, got " + describe(node));
}

std::string text(const Context& ctx, const Value& v) {
  if (!v.node.IsScalar() || v.node.Scalar().empty())
    ctx.fail(v, "expected a string, got " + describe(v.node));
  return v.node.Scalar();
}

// ---- matrices and vectors ------------------------------------------------------------------

// A list of rows; a flat list of numbers is one row.
Matrix matrix(const Context& ctx, const Value& v) {
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a matrix as a list of rows, e.g. [[0, 1], [-1, 0]], got " + describe(v.node));
  // Sizes are checked before any element is read: YAML aliases can make a short file describe a
  // huge matrix (found by fuzzing).
  if (v.node.size() > static_cast<std::size_t>(kMaxMatrixDimension))
    ctx.fail(v, "expected at most " + std::to_string(kMaxMatrixDimension) + " rows (absurd size), got " +
                    std::to_string(v.node.size()));
  for (auto it = v.node.begin(); it != v.node.end(); ++it)
    if (it->IsSequence() && it->size() > static_cast<std::size_t>(kMaxMatrixDimension))
      ctx.fail(v, "expected at most " + std::to_string(kMaxMatrixDimension) +
                      " entries per row (absurd size), got " + std::to_string(it->size()));
  const auto rows = elements(ctx, v);
  if (rows.empty()) ctx.fail(v, "expected a non-empty list of rows, got an empty sequence");
  if (!rows.front().node.IsSequence()) {  // a flat list: one row
    Matrix M(1, static_cast<Index>(rows.size()));
    for (std::size_t j = 0; j < rows.size(); ++j) M(0, static_cast<Index>(j)) = number(ctx, rows[j]);
    return M;
  }
  std::vector<std::vector<double>> values;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!rows[i].node.IsSequence())
      ctx.fail(rows[i], "expected a row (a list of numbers) like row 0, got " + describe(rows[i].node));
    const auto entries = elements(ctx, rows[i]);
    if (entries.empty()) ctx.fail(rows[i], "expected a non-empty row, got an empty sequence");
    if (i > 0 && entries.size() != values.front().size())
      ctx.fail(rows[i], "expected " + entries_text(values.front().size()) + " like row 0, got " +
                            std::to_string(entries.size()));
    std::vector<double> row;
    for (const auto& e : entries) row.push_back(number(ctx, e));
    values.push_back(std::move(row));
  }
  Matrix M(static_cast<Index>(values.size()), static_cast<Index>(values.front().size()));
  for (std::size_t i = 0; i < values.size(); ++i)
    for (std::size_t j = 0; j < values[i].size(); ++j)
      M(static_cast<Index>(i), static_cast<Index>(j)) = values[i][j];
  return M;
}

Matrix matrix_of_shape(const Context& ctx, const Value& v, Index rows, Index cols,
                       const std::string& note) {
  Matrix M = matrix(ctx, v);
  if (M.rows() != rows || M.cols() != cols)
    ctx.fail(v, "expected " + shape(rows, cols) + " (" + note + "), got " + shape(M.rows(), M.cols()));
  return M;
}

Vector vector(const Context& ctx, const Value& v) {
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a list of numbers, got " + describe(v.node));
  const auto entries = elements(ctx, v);
  if (entries.empty()) ctx.fail(v, "expected a non-empty list of numbers, got an empty sequence");
  if (entries.size() > static_cast<std::size_t>(kMaxMatrixDimension))
    ctx.fail(v, "expected at most " + std::to_string(kMaxMatrixDimension) +
                    " entries (absurd size), got " + std::to_string(entries.size()));
  const bool column = entries.front().node.IsSequence();
  Vector x(static_cast<Index>(entries.size()));
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const Value& e = entries[i];
    if (column && (!e.node.IsSequence() || e.node.size() != 1))
      ctx.fail(e, "expected a one-entry row [value] (a vector given as a column), got " +
                      (e.node.IsSequence() ? std::to_string(e.node.size()) + " entries"
                                           : describe(e.node)));
    x(static_cast<Index>(i)) = number(ctx, column ? elements(ctx, e).front() : e);
  }
  return x;
}

Vector vector(const Context& ctx, const Value& v, Index n, const std::string& note) {
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a list of " + numbers_text(n) + " (" + note + "), got " + describe(v.node));
  if (static_cast<Index>(v.node.size()) != n)
    ctx.fail(v, "expected " + entries_text(static_cast<std::size_t>(n)) + " (" + note + "), got " +
                    std::to_string(v.node.size()));
  return vector(ctx, v);
}

Value read_document(const Context& ctx, const std::string& text) {
  if (text.size() > kMaxScenarioBytes) throw ScenarioError(ctx.file(), too_large_message());
  // Documents are counted by a bounded loop, not by YAML::LoadAll: yaml-cpp 0.7 returns null
  // documents forever for some inputs (a lone ',', found by fuzzing).
  DocumentCounter counter;
  YAML::Node document;
  try {
    std::istringstream in(text);
    YAML::Parser parser(in);
    while (counter.starts.size() < kMaxDocuments && parser.HandleNextDocument(counter)) {
    }
    if (!counter.starts.empty()) document = YAML::Load(text);
  } catch (const YAML::DeepRecursion& e) {
    ctx.fail(e.mark, "(syntax)",
             "nesting too deep: more than " + std::to_string(e.depth() - 1) +
                 " levels of nested lists or mappings (the YAML parser's limit; a scenario "
                 "needs at most 5)");
  } catch (const YAML::Exception& e) {
    ctx.fail(e.mark, "(syntax)", "YAML syntax error: " + e.msg);
  }
  if (counter.starts.empty() || document.IsNull())
    ctx.fail(YAML::Mark(), kDocumentPath, "expected a YAML mapping, got an empty document");
  if (counter.starts.size() > 1)
    ctx.fail(counter.starts[1], kDocumentPath,
             "expected one YAML document, got " +
                 (counter.starts.size() < kMaxDocuments
                      ? std::to_string(counter.starts.size())
                      : "at least " + std::to_string(kMaxDocuments)) +
                 " ('---' starts another one)");
  const Value root{document, "", document.Mark()};
  ctx.record(root);
  return root;
}

}  // namespace yaml
}  // namespace ptsim::scenario
