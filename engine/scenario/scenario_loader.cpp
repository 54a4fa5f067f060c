#include "scenario/scenario_loader.hpp"

#include <yaml-cpp/depthguard.h>
#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <utility>
#include <vector>

#include "scenario/closed_loop_spec.hpp"
#include "simulation/output_grid.hpp"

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

namespace {

using Index = Eigen::Index;

// Shown as the key path of errors about the document as a whole.
const char* const kDocumentPath = "(document)";

std::string join(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}
std::string indexed(const std::string& parent, std::size_t i) {
  return parent + "[" + std::to_string(i) + "]";
}
std::string shape(const Matrix& M) { return std::to_string(M.rows()) + "x" + std::to_string(M.cols()); }
std::string shape(Index rows, Index cols) { return std::to_string(rows) + "x" + std::to_string(cols); }
std::string format_number(double x) {
  std::ostringstream out;
  out.precision(6);
  out << x;
  return out.str();
}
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
// mark, or, for an empty value (whose mark yaml-cpp puts at the next token), its key's mark.
struct Value {
  YAML::Node node;
  std::string path;
  YAML::Mark mark;
};

class Context {
 public:
  explicit Context(std::string file) : file_(std::move(file)) {}
  [[noreturn]] void fail(const YAML::Mark& mark, const std::string& path,
                         const std::string& message) const {
    // yaml-cpp marks are 0-based; a null mark (-1) means "no position": the document's start.
    const int line = mark.line >= 0 ? mark.line + 1 : 1;
    const int column = mark.column >= 0 ? mark.column + 1 : 1;
    throw ScenarioError(file_, line, column, path.empty() ? kDocumentPath : path, message);
  }
  [[noreturn]] void fail(const Value& v, const std::string& message) const {
    fail(v.mark, v.path, message);
  }

 private:
  std::string file_;
};

// The elements of a sequence node as Values.
std::vector<Value> elements(const Value& seq) {
  std::vector<Value> out;
  std::size_t i = 0;
  for (auto it = seq.node.begin(); it != seq.node.end(); ++it, ++i) {
    const YAML::Node child = *it;
    out.push_back({child, indexed(seq.path, i), child.IsNull() ? seq.mark : child.Mark()});
  }
  return out;
}

// A mapping whose keys were checked: each a plain name, allowed, and given once.
class Mapping {
 public:
  Mapping(const Context& ctx, Value self, std::vector<std::string> allowed)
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
        if (e.first == name)
          ctx_.fail(key.Mark(), path,
                    "duplicate key (first given at line " + std::to_string(e.second.key_line + 1) + ")");
      const YAML::Node value = it->second;
      entries_.push_back(
          {name, Entry{Value{value, path, value.IsNull() ? key.Mark() : value.Mark()}, key.Mark().line}});
    }
  }

  std::optional<Value> find(const std::string& key) const {
    for (const auto& e : entries_)
      if (e.first == key) return e.second.value;
    return std::nullopt;
  }

  // A missing key is reported at the parent's position.
  Value required(const std::string& key, const std::string& what) const {
    if (auto v = find(key)) return *v;
    ctx_.fail(self_.mark, join(self_.path, key), "required key missing: " + what);
  }

 private:
  struct Entry {
    Value value;
    int key_line;
  };
  const Context& ctx_;
  Value self_;
  std::vector<std::string> allowed_;
  std::vector<std::pair<std::string, Entry>> entries_;
};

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

// A prescribed time: > 0 and in the supported range (closed_loop_spec.hpp).
double prescribed_time(const Context& ctx, const Value& v) {
  const double T = positive(ctx, v);
  if (const std::string p = prescribed_time_problem(T); !p.empty()) ctx.fail(v, p);
  return T;
}

// A bound on ||x0||: > 0 and in the supported range of initial states (closed_loop_spec.hpp).
double initial_norm(const Context& ctx, const Value& v) {
  const double x = positive(ctx, v);
  if (const std::string p = initial_norm_problem(x); !p.empty()) ctx.fail(v, p);
  return x;
}

double in_open_unit_interval(const Context& ctx, const Value& v) {
  const double x = number(ctx, v);
  if (!(x > 0 && x < 1)) ctx.fail(v, "expected a value in (0, 1), got " + v.node.Scalar());
  return x;
}

double in_half_open_unit_interval(const Context& ctx, const Value& v) {
  const double x = number(ctx, v);
  if (!(x > 0 && x <= 1)) ctx.fail(v, "expected a value in (0, 1], got " + v.node.Scalar());
  return x;
}

// A positive integer <= max_value; integer literals only.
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

template <class E>
E choice(const Context& ctx, const Value& v, const std::vector<std::pair<std::string, E>>& options) {
  std::vector<std::string> names;
  for (const auto& o : options) names.push_back(o.first);
  if (v.node.IsScalar())
    for (const auto& o : options)
      if (v.node.Scalar() == o.first) return o.second;
  ctx.fail(v, "expected one of " + list_of(names) + ", got " + describe(v.node));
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
  const auto rows = elements(v);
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
    const auto entries = elements(rows[i]);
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
    ctx.fail(v, "expected " + shape(rows, cols) + " (" + note + "), got " + shape(M));
  return M;
}

// A flat list of n numbers, or the column [[x1], ..., [xn]].
Vector vector(const Context& ctx, const Value& v, Index n, const std::string& note) {
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a list of " + numbers_text(n) + " (" + note + "), got " + describe(v.node));
  const auto entries = elements(v);
  if (static_cast<Index>(entries.size()) != n)
    ctx.fail(v, "expected " + entries_text(static_cast<std::size_t>(n)) + " (" + note + "), got " +
                    std::to_string(entries.size()));
  Vector x(n);
  const bool column = !entries.empty() && entries.front().node.IsSequence();
  for (Index i = 0; i < n; ++i) {
    const Value& e = entries[static_cast<std::size_t>(i)];
    if (column) {
      if (!e.node.IsSequence() || e.node.size() != 1)
        ctx.fail(e, "expected a one-entry row [value] (a vector given as a column), got " +
                        (e.node.IsSequence() ? std::to_string(e.node.size()) + " entries"
                                             : describe(e.node)));
      x(i) = number(ctx, elements(e).front());
    } else {
      x(i) = number(ctx, e);
    }
  }
  return x;
}

// ---- sections ------------------------------------------------------------------------------

const std::vector<std::string> kTopKeys{"name",       "plant",       "T",     "design",
                                        "controller", "initial_states", "disturbance", "noise",
                                        "integrator", "horizon",     "output", "seed",
                                        "delay",      "sampling",    "sweep"};

// Names used in file names and tables: letters, digits, '_', '-', '.'.
std::string read_name(const Context& ctx, const Value& v) {
  const std::string name = text(ctx, v);
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || is_digit(c) || c == '_' ||
                    c == '-' || c == '.';
    if (!ok)
      ctx.fail(v, "expected a name of letters, digits, '_', '-' and '.', got " + describe(v.node));
  }
  return name;
}

// A list of `count` strings naming the state or input components (plant.state_names, ...): one
// line of text each (no control characters: they are figure labels). Names are non-empty; a unit
// may be "" (dimensionless: no unit shown).
std::vector<std::string> read_labels(const Context& ctx, const Value& v, Index count,
                                     const std::string& note, bool allow_empty) {
  const std::string expected = "expected a list of " + std::to_string(count) + " strings (" + note + ")";
  if (!v.node.IsSequence()) ctx.fail(v, expected + ", got " + describe(v.node));
  const auto list = elements(v);
  if (static_cast<Index>(list.size()) != count)
    ctx.fail(v, expected + ", got " + entries_text(list.size()));
  std::vector<std::string> out;
  for (const auto& e : list) {
    if (!e.node.IsScalar() || (!allow_empty && e.node.Scalar().empty()))
      ctx.fail(e, std::string("expected a ") + (allow_empty ? "" : "non-empty ") + "string, got " +
                      describe(e.node));
    const std::string& label = e.node.Scalar();
    for (unsigned char c : label)
      if (c < 0x20 || c == 0x7f)
        ctx.fail(e, "expected one line of text (a figure label), got a control character");
    out.push_back(label);
  }
  return out;
}

// The shape note of an m x n gain.
std::string mn_note(Index n, Index m) {
  return "m x n, m = " + std::to_string(m) + " from plant.B, n = " + std::to_string(n) + " from plant.A";
}

GivenGains read_gains(const Context& ctx, const Value& v, Index n, Index m) {
  const Mapping map(ctx, v, {"K0", "Gd", "X", "K"});
  const std::string all = "a design block gives all four gains K0, Gd, X, K of Theorem 1";
  const std::string mn = mn_note(n, m);
  const std::string nn = "n x n, n = " + std::to_string(n) + " from plant.A";
  GivenGains g;
  g.K0 = matrix_of_shape(ctx, map.required("K0", all), m, n, mn);
  g.Gd = matrix_of_shape(ctx, map.required("Gd", all), n, n, nn);
  const Value xv = map.required("X", all);
  g.X = matrix_of_shape(ctx, xv, n, n, nn);
  const double scale = g.X.cwiseAbs().maxCoeff();
  if ((g.X - g.X.transpose()).cwiseAbs().maxCoeff() > 1e-12 * scale)
    ctx.fail(xv, "expected a symmetric matrix (X = X^T > 0, Theorem 1), got X != X^T");
  if (!(math::lambda_min_sym(g.X) > 0))
    ctx.fail(xv, "expected a positive definite matrix (X = X^T > 0, Theorem 1), got smallest "
                 "eigenvalue " + format_number(math::lambda_min_sym(g.X)));
  g.K = matrix_of_shape(ctx, map.required("K", all), m, n, mn);
  return g;
}

control::ControllerOptions read_controller(const Context& ctx, const Value& v, Index n, Index m) {
  const Mapping map(ctx, v, {"kind", "gain", "tv_freeze_fraction"});
  control::ControllerOptions opt;
  if (auto kv = map.find("kind")) {
    const std::string name = text(ctx, *kv);
    try {
      opt.kind = control::parse_controller_kind(name);
    } catch (const math::InputError& e) {
      // Its message lists the valid names; its own "controller: " prefix is replaced by the key path.
      std::string message = e.what();
      const std::string prefix = "controller: ";
      if (message.compare(0, prefix.size(), prefix) == 0) message.erase(0, prefix.size());
      ctx.fail(*kv, message);
    }
  }
  const std::string kind = control::to_string(opt.kind);
  if (opt.kind == control::ControllerKind::linear) {
    const Value gv = map.required("gain", "kind linear needs the m x n gain K_lin of u = K_lin x");
    opt.linear_gain = matrix_of_shape(ctx, gv, m, n, mn_note(n, m));
  } else if (auto gv = map.find("gain")) {
    ctx.fail(*gv, "only allowed with kind linear (kind is " + kind + ")");
  }
  if (auto fv = map.find("tv_freeze_fraction")) {
    if (opt.kind != control::ControllerKind::tv)
      ctx.fail(*fv, "only used by kind tv (kind is " + kind + ")");
    opt.tv_freeze_fraction = in_open_unit_interval(ctx, *fv);
  }
  return opt;
}

std::vector<Vector> read_initial_states(const Context& ctx, const Value& v, Index n) {
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a list of initial states (each a list of " + std::to_string(n) +
                    " numbers), e.g. [[0.2, 0]], got " + describe(v.node));
  const auto states = elements(v);
  if (states.empty())
    ctx.fail(v, "expected a non-empty list of initial states, e.g. [[0.2, 0]], got an empty sequence");
  if (!states.front().node.IsSequence())
    ctx.fail(v, "expected a list of initial states (each a list of " + std::to_string(n) +
                    " numbers), got a list of numbers: write one state as [[0.2, 0]]");
  std::vector<Vector> out;
  const std::string note = "n = " + std::to_string(n) + ", the size of plant.A";
  for (const auto& s : states) {
    Vector x0 = vector(ctx, s, n, note);
    if (x0.isZero(0))
      ctx.fail(s, "expected a nonzero state: the feedback is defined for x0 != 0 (x0 = 0 gives the "
                  "trivial zero solution)");
    if (const std::string p = initial_norm_problem(x0.stableNorm()); !p.empty()) ctx.fail(s, p);
    out.push_back(std::move(x0));
  }
  return out;
}

// A number (the same for every component) or a list of dim numbers.
Vector amplitude(const Context& ctx, const Value& v, Index dim, const std::string& note) {
  if (v.node.IsScalar()) return Vector::Constant(dim, number(ctx, v));
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a number or a list of " + numbers_text(dim) + " (" + note +
                    "), got " + describe(v.node));
  return vector(ctx, v, dim, note);
}

// The keys of a signal block that belong to SignalSpec, and the kinds that use each.
struct SignalKey {
  const char* key;
  std::vector<plant::SignalKind> used_by;
  const char* used_by_text;
};
const std::vector<SignalKey>& signal_keys() {
  using K = plant::SignalKind;
  static const std::vector<SignalKey> keys{
      {"amplitude", {K::constant, K::sinusoid, K::random}, "constant, sinusoid and random"},
      {"frequency", {K::sinusoid}, "sinusoid"},
      {"phase", {K::sinusoid}, "sinusoid"},
      {"period", {K::random}, "random"},
      {"distribution", {K::random}, "random"}};
  return keys;
}

std::string kind_name(plant::SignalKind k) {
  switch (k) {
    case plant::SignalKind::zero: return "none";
    case plant::SignalKind::constant: return "constant";
    case plant::SignalKind::sinusoid: return "sinusoid";
    case plant::SignalKind::random: return "random";
  }
  return "?";
}

// Reads the SignalSpec part of a disturbance or noise block (the caller reads its own keys).
// dim: the signal's dimension, note: where it comes from (for messages).
plant::SignalSpec read_signal(const Context& ctx, const Mapping& map, Index dim,
                              const std::string& note, double horizon) {
  using K = plant::SignalKind;
  plant::SignalSpec spec;
  if (auto kv = map.find("kind"))
    spec.kind = choice<K>(ctx, *kv, {{"none", K::zero},
                                     {"constant", K::constant},
                                     {"sinusoid", K::sinusoid},
                                     {"random", K::random}});
  const std::string kind = kind_name(spec.kind);
  for (const auto& k : signal_keys()) {
    bool used = false;
    for (K u : k.used_by) used = used || u == spec.kind;
    if (auto v = map.find(k.key); v && !used)
      ctx.fail(*v, "not used by kind " + kind + " (used by kind " + k.used_by_text + ")");
  }
  if (spec.kind == K::zero) return spec;

  const Value av = map.required(
      "amplitude", "kind " + kind + " needs an amplitude: a number or a list of " +
                       numbers_text(dim) + " (" + note + ")");
  spec.amplitude = amplitude(ctx, av, dim, note);
  if (spec.kind == K::random && (spec.amplitude.array() < 0).any())
    ctx.fail(av, "expected amplitudes >= 0 (random: the half-width of the uniform distribution or "
                 "the standard deviation), got a negative value");

  if (spec.kind == K::sinusoid) {
    spec.frequency = number(
        ctx, map.required("frequency", "kind sinusoid needs a frequency omega in rad per time unit "
                                       "(q = a sin(omega t + phase))"));
    if (auto pv = map.find("phase")) spec.phase = number(ctx, *pv);
  }
  if (spec.kind == K::random) {
    if (auto pv = map.find("period")) {
      spec.period = positive(ctx, *pv);
      if (horizon / spec.period > kMaxSampleCount)
        ctx.fail(*pv, "expected horizon/period <= 1e7 held values, got " +
                          format_number(horizon / spec.period) + " (horizon " +
                          format_number(horizon) + ", period " + pv->node.Scalar() + ")");
    }
    if (auto dv = map.find("distribution"))
      spec.distribution = choice<plant::RandomDistribution>(
          ctx, *dv,
          {{"uniform", plant::RandomDistribution::uniform},
           {"gaussian", plant::RandomDistribution::gaussian}});
  }
  return spec;
}

simulation::DisturbanceSettings read_disturbance(const Context& ctx, const Value& v, Index n,
                                                 Index m, double horizon) {
  const Mapping map(ctx, v,
                    {"kind", "matched", "amplitude", "frequency", "phase", "period", "distribution"});
  simulation::DisturbanceSettings d;
  const auto mv = map.find("matched");
  if (mv) d.matched = boolean(ctx, *mv);
  const Index dim = d.matched ? m : n;
  const std::string note = d.matched ? "m = " + std::to_string(m) + ", matched: q2 = B gamma"
                                     : "n = " + std::to_string(n) + ", unmatched: q2 in R^n";
  d.signal = read_signal(ctx, map, dim, note, horizon);
  if (mv && d.signal.kind == plant::SignalKind::zero)
    ctx.fail(*mv, "not used by kind none (used by kind constant, sinusoid and random)");
  return d;
}

simulation::NoiseSettings read_noise(const Context& ctx, const Value& v, Index n, double horizon) {
  const Mapping map(ctx, v, {"kind", "amplitude", "frequency", "phase", "period", "distribution",
                             "initial_offset"});
  simulation::NoiseSettings q;
  const std::string note = "n = " + std::to_string(n) + ", the size of plant.A";
  q.signal = read_signal(ctx, map, n, note, horizon);
  if (auto ov = map.find("initial_offset")) q.initial_offset = vector(ctx, *ov, n, note);
  return q;
}

simulation::IntegratorSettings read_integrator(const Context& ctx, const Value& v) {
  const Mapping map(ctx, v, {"method", "rtol", "atol", "max_steps", "arrival_threshold",
                             "max_origin_events", "error_estimate"});
  simulation::IntegratorSettings s;
  using M = simulation::IntegrationMethod;
  if (auto x = map.find("method")) s.method = choice<M>(ctx, *x, {{"adams", M::adams}, {"bdf", M::bdf}});
  if (auto x = map.find("rtol")) s.rtol = in_open_unit_interval(ctx, *x);
  if (auto x = map.find("atol")) s.atol = positive(ctx, *x);
  if (auto x = map.find("max_steps"))
    s.max_steps = static_cast<long>(positive_integer(ctx, *x, std::numeric_limits<long>::max()));
  if (auto x = map.find("arrival_threshold")) s.arrival_threshold = in_open_unit_interval(ctx, *x);
  if (auto x = map.find("max_origin_events"))
    s.max_origin_events = static_cast<int>(positive_integer(ctx, *x, std::numeric_limits<int>::max()));
  if (auto x = map.find("error_estimate")) s.error_estimate = boolean(ctx, *x);
  return s;
}

simulation::OutputSettings read_output(const Context& ctx, const Value& v, double horizon) {
  const Mapping map(ctx, v, {"sample_period", "sampling", "log_start", "log_floor", "samples_per_decade",
                             "epsilons", "final_window", "keep_samples"});
  simulation::OutputSettings s;
  // sampling and its log_to_T parameters: the rules of simulation::validate_output_grid.
  using S = simulation::OutputSampling;
  if (auto x = map.find("sampling"))
    s.sampling = choice<S>(ctx, *x, {{"uniform", S::uniform}, {"log_to_T", S::log_to_T}});
  for (const char* key : {"log_start", "log_floor", "samples_per_decade"})
    if (auto x = map.find(key); x && s.sampling != S::log_to_T)
      ctx.fail(*x, "only used by sampling log_to_T (sampling is uniform)");
  if (auto x = map.find("log_start")) s.log_start = in_open_unit_interval(ctx, *x);
  if (auto x = map.find("log_floor")) {
    s.log_floor = number(ctx, *x);
    if (!(s.log_floor >= simulation::kMinLogFloor && s.log_floor < 1 - s.log_start))
      ctx.fail(*x, "expected a fraction of T in [1e-14, 1 - log_start) = [1e-14, " +
                       format_number(1 - s.log_start) + "), got " + x->node.Scalar());
  }
  if (auto x = map.find("log_start"); x && !(s.log_floor < 1 - s.log_start))  // the default floor
    ctx.fail(*x, "expected log_start < 1 - log_floor = " + format_number(1 - s.log_floor) + ", got " +
                     x->node.Scalar());
  if (auto x = map.find("samples_per_decade"))
    s.samples_per_decade = static_cast<int>(positive_integer(ctx, *x, simulation::kMaxSamplesPerDecade));
  if (auto x = map.find("sample_period")) {
    s.sample_period = positive(ctx, *x);
    if (horizon / s.sample_period > kMaxSampleCount)
      ctx.fail(*x, "expected horizon/sample_period <= 1e7 samples, got " +
                       format_number(horizon / s.sample_period) + " (horizon " +
                       format_number(horizon) + ", sample_period " + x->node.Scalar() + ")");
  }
  if (auto x = map.find("epsilons")) {
    if (!x->node.IsSequence())
      ctx.fail(*x, "expected a list of numbers in (0, 1], got " + describe(x->node));
    const auto list = elements(*x);
    if (list.empty()) ctx.fail(*x, "expected a non-empty list of numbers in (0, 1], got an empty sequence");
    s.epsilons.clear();
    for (const auto& e : list) s.epsilons.push_back(in_half_open_unit_interval(ctx, e));
  }
  if (auto x = map.find("final_window")) {
    s.final_window = number(ctx, *x);
    if (!(s.final_window > 0 && s.final_window <= horizon))
      ctx.fail(*x, "expected a value in (0, horizon] = (0, " + format_number(horizon) + "], got " +
                       x->node.Scalar());
  }
  if (auto x = map.find("keep_samples")) s.keep_samples = boolean(ctx, *x);
  return s;
}

// delay: {tau, initial_control: {kind: zero | constant | samples, value, times, values}}.
simulation::DelaySettings read_delay(const Context& ctx, const Value& v, Index m) {
  const Mapping map(ctx, v, {"tau", "initial_control"});
  simulation::DelaySettings d;
  const Value tv = map.required("tau", "the input delay tau >= 0 of x' = A x + B u(t - tau)");
  d.tau = number(ctx, tv);
  if (!(d.tau >= 0)) ctx.fail(tv, "expected a delay tau >= 0, got " + tv.node.Scalar());
  const auto cv = map.find("initial_control");
  if (!cv) return d;
  const Mapping phi(ctx, *cv, {"kind", "value", "times", "values"});
  using K = simulation::InitialControlKind;
  if (auto kv = phi.find("kind"))
    d.initial_control = choice<K>(ctx, *kv, {{"zero", K::zero}, {"constant", K::constant},
                                             {"samples", K::samples}});
  if (d.initial_control != K::zero && d.tau == 0)
    ctx.fail(*cv, "an initial control on (-tau, 0) needs delay.tau > 0, got tau = 0");
  const std::string m_note = "m = " + std::to_string(m) + ", the columns of plant.B";
  const char* kind = d.initial_control == K::zero       ? "zero"
                     : d.initial_control == K::constant ? "constant"
                                                        : "samples";
  auto only = [&](const char* key, bool used, const char* by) {
    if (auto x = phi.find(key); x && !used)
      ctx.fail(*x, std::string("only used by kind ") + by + " (kind is " + kind + ")");
  };
  only("value", d.initial_control == K::constant, "constant");
  only("times", d.initial_control == K::samples, "samples");
  only("values", d.initial_control == K::samples, "samples");
  if (d.initial_control == K::constant)
    d.phi_value = vector(ctx, phi.required("value", "kind constant needs the control value (a list "
                                                    "of m numbers)"), m, m_note);
  if (d.initial_control == K::samples) {
    const Value times = phi.required("times", "kind samples needs the sample times in [-tau, 0)");
    const Value values = phi.required("values", "kind samples needs one control value per time");
    if (!times.node.IsSequence() || times.node.size() == 0)
      ctx.fail(times, "expected a non-empty list of times in [-tau, 0), got " + describe(times.node));
    const auto t_list = elements(times);
    for (std::size_t j = 0; j < t_list.size(); ++j) {
      const double t = number(ctx, t_list[j]);
      if (j == 0 && t != -d.tau)
        ctx.fail(t_list[j], "expected the first time to be -tau = " + format_number(-d.tau) +
                                " (phi must cover [-tau, 0)), got " + t_list[j].node.Scalar());
      if (!(t < 0)) ctx.fail(t_list[j], "expected a time in [-tau, 0), got " + t_list[j].node.Scalar());
      if (j > 0 && !(t > d.phi_times.back()))
        ctx.fail(t_list[j], "expected strictly increasing times, got " + t_list[j].node.Scalar() +
                                " after " + format_number(d.phi_times.back()));
      d.phi_times.push_back(t);
    }
    if (!values.node.IsSequence() || values.node.size() != t_list.size())
      ctx.fail(values, "expected a list of " + entries_text(t_list.size()) +
                           " (one control value per time), got " +
                           (values.node.IsSequence() ? std::to_string(values.node.size()) + " entries"
                                                     : describe(values.node)));
    const auto u_list = elements(values);
    d.phi_values.resize(m, static_cast<Index>(u_list.size()));
    for (std::size_t j = 0; j < u_list.size(); ++j)
      d.phi_values.col(static_cast<Index>(j)) = vector(ctx, u_list[j], m, m_note);
  }
  return d;
}

// sampling: {scheme: continuous | explicit | consistent, period}; checked against T (h <= T) and,
// for a sampled scheme with a delay, tau = N h.
simulation::SamplingSettings read_sampling(const Context& ctx, const Value& v, double T,
                                           double horizon) {
  const Mapping map(ctx, v, {"scheme", "period", "landing_samples"});
  simulation::SamplingSettings s;
  using S = simulation::SamplingScheme;
  if (auto x = map.find("scheme"))
    s.scheme = choice<S>(ctx, *x, {{"continuous", S::continuous}, {"explicit", S::explicit_hold},
                                   {"consistent", S::consistent}});
  if (auto x = map.find("landing_samples")) {
    // The lower bound nn (the samples the sampled pair needs) is checked with the design.
    if (s.scheme != S::consistent)
      ctx.fail(*x, "only used by the consistent scheme (scheme is " +
                       std::string(simulation::to_string(s.scheme)) + ")");
    s.landing_samples = static_cast<int>(positive_integer(ctx, *x, control::kMaxLandingSamples));
  }
  const auto pv = map.find("period");
  if (s.scheme == S::continuous) {
    if (pv) ctx.fail(*pv, "only used by the sampled schemes explicit and consistent (scheme is continuous)");
    return s;
  }
  const Value hv = map.required("period", std::string("scheme ") + simulation::to_string(s.scheme) +
                                              " needs the sampling period h in (0, T]");
  s.period = number(ctx, hv);
  if (!(s.period > 0 && s.period <= T))
    ctx.fail(hv, "expected a sampling period h in (0, T] = (0, " + format_number(T) + "], got " +
                     hv.node.Scalar());
  if (horizon / s.period > kMaxSampleCount)
    ctx.fail(hv, "expected horizon/period <= 1e7 samples, got " + format_number(horizon / s.period));
  return s;
}

// ---- sweep -----------------------------------------------------------------------------------

// The largest number of runs per cell, histogram bins and runs of a sweep (sanity bounds: a run
// index and its row must stay addressable; 1e12 runs at 1e4 runs/s would take three years).
constexpr long long kMaxRunsPerCell = 1000000000;
constexpr long long kMaxHistogramBins = 100000;
constexpr double kMaxSweepRuns = 1e12;

// A non-empty list, the elements read by `read`.
template <class T, class F>
std::vector<T> axis(const Context& ctx, const Value& v, F read) {
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a non-empty list of values (a grid axis), got " + describe(v.node));
  const auto list = elements(v);
  if (list.empty())
    ctx.fail(v, "expected a non-empty list of values (a grid axis; leave the key out to keep the "
                "scenario's value), got an empty sequence");
  std::vector<T> out;
  for (const auto& e : list) out.push_back(read(e));
  return out;
}

sweep::InitialStateDistribution read_sweep_initial_state(const Context& ctx, const Value& v, Index n) {
  const Mapping map(ctx, v, {"direction", "norm", "directions", "magnitude"});
  sweep::InitialStateDistribution d;
  using D = sweep::DirectionKind;
  using N = sweep::DirectionNorm;
  if (auto x = map.find("direction"))
    d.direction = choice<D>(ctx, *x, {{"sphere", D::sphere}, {"list", D::list}});
  if (auto x = map.find("norm"))
    d.norm = choice<N>(ctx, *x, {{"euclidean", N::euclidean}, {"PT", N::PT}});
  const auto dv = map.find("directions");
  if (d.direction == D::list) {
    const Value lv = map.required("directions", "direction list needs the list of directions "
                                                "(each a list of n numbers)");
    if (!lv.node.IsSequence() || lv.node.size() == 0)
      ctx.fail(lv, "expected a non-empty list of directions, e.g. [[1, 0], [0, 1]], got " +
                       describe(lv.node));
    const std::string note = "n = " + std::to_string(n) + ", the size of plant.A";
    for (const auto& e : elements(lv)) {
      Vector x = vector(ctx, e, n, note);
      if (x.isZero(0)) ctx.fail(e, "expected a nonzero direction");
      d.directions.push_back(std::move(x));
    }
  } else if (dv) {
    ctx.fail(*dv, "only used by direction list (direction is sphere)");
  }
  if (auto mv = map.find("magnitude")) {
    const Mapping mag(ctx, *mv, {"kind", "min", "max", "value"});
    using M = sweep::MagnitudeKind;
    if (auto kv = mag.find("kind"))
      d.magnitude = choice<M>(ctx, *kv, {{"log_uniform", M::log_uniform}, {"fixed", M::fixed}});
    const bool log_uniform = d.magnitude == M::log_uniform;
    const char* kind = log_uniform ? "log_uniform" : "fixed";
    auto only = [&](const char* key, bool used, const char* by) {
      if (auto x = mag.find(key); x && !used)
        ctx.fail(*x, std::string("only used by kind ") + by + " (kind is " + kind + ")");
    };
    only("min", log_uniform, "log_uniform");
    only("max", log_uniform, "log_uniform");
    only("value", !log_uniform, "fixed");
    if (log_uniform) {
      const Value lo = mag.required("min", "kind log_uniform needs the bounds min and max of ||x0||");
      const Value hi = mag.required("max", "kind log_uniform needs the bounds min and max of ||x0||");
      d.magnitude_min = initial_norm(ctx, lo);
      d.magnitude_max = initial_norm(ctx, hi);
      if (!(d.magnitude_max >= d.magnitude_min))
        ctx.fail(hi, "expected max >= min = " + format_number(d.magnitude_min) + ", got " +
                         hi.node.Scalar());
    } else {
      const Value xv = mag.required("value", "kind fixed needs the value of ||x0||");
      d.magnitude_min = d.magnitude_max = initial_norm(ctx, xv);
    }
  }
  return d;
}

sweep::ControllerChoice read_controller_choice(const Context& ctx, const Value& v, Index n, Index m) {
  sweep::ControllerChoice c;
  if (v.node.IsMap()) {
    c.options = read_controller(ctx, v, n, m);
  } else {
    const std::string name = text(ctx, v);
    try {
      c.options.kind = control::parse_controller_kind(name);
    } catch (const math::InputError& e) {
      std::string message = e.what();
      const std::string prefix = "controller: ";
      if (message.compare(0, prefix.size(), prefix) == 0) message.erase(0, prefix.size());
      ctx.fail(v, message);
    }
    if (c.options.kind == control::ControllerKind::linear)
      ctx.fail(v, "kind linear needs its gain: write the mapping {kind: linear, gain: [[...]]}");
  }
  c.name = control::to_string(c.options.kind);
  return c;
}

sweep::SweepSpec read_sweep(const Context& ctx, const Value& v, const Scenario& s) {
  const Mapping map(ctx, v, {"runs_per_cell", "seed", "initial_state", "grid", "histogram_bins"});
  const Index n = s.A.rows(), m = s.B.cols();
  sweep::SweepSpec spec;
  const Value rv = map.required("runs_per_cell", "the number of runs per grid cell");
  spec.runs_per_cell = static_cast<std::uint64_t>(positive_integer(ctx, rv, kMaxRunsPerCell));
  if (auto x = map.find("seed")) spec.seed = unsigned_integer(ctx, *x);
  if (auto x = map.find("histogram_bins"))
    spec.histogram_bins = static_cast<int>(positive_integer(ctx, *x, kMaxHistogramBins));
  if (auto x = map.find("initial_state")) spec.initial_state = read_sweep_initial_state(ctx, *x, n);

  double cells = 1;
  if (auto gv = map.find("grid")) {
    const Mapping grid(ctx, *gv, {"controller", "T", "sampling_scheme", "sampling_period", "tau",
                                  "noise_amplitude", "disturbance_amplitude",
                                  "disturbance_frequency", "rtol", "atol", "method",
                                  "arrival_threshold"});
    auto& g = spec.grid;
    if (auto x = grid.find("controller"))
      g.controller = axis<sweep::ControllerChoice>(
          ctx, *x, [&](const Value& e) { return read_controller_choice(ctx, e, n, m); });
    if (auto x = grid.find("T"))
      g.T = axis<double>(ctx, *x, [&](const Value& e) { return prescribed_time(ctx, e); });
    using S = simulation::SamplingScheme;
    const auto scheme_v = grid.find("sampling_scheme");
    if (scheme_v)
      g.sampling_scheme = axis<S>(ctx, *scheme_v, [&](const Value& e) {
        return choice<S>(ctx, e, {{"continuous", S::continuous}, {"explicit", S::explicit_hold},
                                  {"consistent", S::consistent}});
      });
    double T_min = s.T;
    if (!g.T.empty()) T_min = *std::min_element(g.T.begin(), g.T.end());
    if (auto x = grid.find("sampling_period"))
      g.sampling_period = axis<double>(ctx, *x, [&](const Value& e) {
        const double h = number(ctx, e);
        if (!(h > 0 && h <= T_min))
          ctx.fail(e, "expected a sampling period h in (0, T] = (0, " + format_number(T_min) +
                          "] (the smallest T of the sweep), got " + e.node.Scalar());
        if (s.horizon / h > kMaxSampleCount)
          ctx.fail(e, "expected horizon/period <= 1e7 samples, got " + format_number(s.horizon / h));
        return h;
      });
    if (scheme_v) {
      bool sampled = false;
      for (S x : g.sampling_scheme) sampled = sampled || x != S::continuous;
      if (sampled && g.sampling_period.empty() && !(s.sampling.period > 0))
        ctx.fail(*scheme_v, "a sampled scheme (explicit, consistent) needs a sampling period: give "
                            "sweep.grid.sampling_period or sampling.period");
    }
    if (auto x = grid.find("tau"))
      g.tau = axis<double>(ctx, *x, [&](const Value& e) {
        const double tau = number(ctx, e);
        if (!(tau >= 0)) ctx.fail(e, "expected a delay tau >= 0, got " + e.node.Scalar());
        return tau;
      });
    if (auto x = grid.find("noise_amplitude")) {
      if (s.noise.signal.kind == plant::SignalKind::zero)
        ctx.fail(*x, "needs a noise block of kind constant, sinusoid or random (the axis sets its "
                     "amplitude), got no noise");
      g.noise_amplitude = axis<double>(ctx, *x, [&](const Value& e) {
        const double a = number(ctx, e);
        if (!(a >= 0)) ctx.fail(e, "expected a noise amplitude >= 0, got " + e.node.Scalar());
        return a;
      });
    }
    if (auto x = grid.find("disturbance_amplitude")) {
      if (s.disturbance.signal.kind == plant::SignalKind::zero)
        ctx.fail(*x, "needs a disturbance block of kind constant, sinusoid or random (the axis "
                     "sets its amplitude), got no disturbance");
      const bool random = s.disturbance.signal.kind == plant::SignalKind::random;
      g.disturbance_amplitude = axis<double>(ctx, *x, [&](const Value& e) {
        const double a = number(ctx, e);
        if (random && !(a >= 0))
          ctx.fail(e, "expected an amplitude >= 0 (random disturbance), got " + e.node.Scalar());
        return a;
      });
    }
    if (auto x = grid.find("disturbance_frequency")) {
      if (s.disturbance.signal.kind != plant::SignalKind::sinusoid)
        ctx.fail(*x, "needs a disturbance block of kind sinusoid (the axis sets its frequency)");
      g.disturbance_frequency = axis<double>(ctx, *x, [&](const Value& e) { return number(ctx, e); });
    }
    // The integrator axes: each value under the rule of its integrator field (read_integrator).
    if (auto x = grid.find("rtol"))
      g.rtol = axis<double>(ctx, *x, [&](const Value& e) { return in_open_unit_interval(ctx, e); });
    if (auto x = grid.find("atol"))
      g.atol = axis<double>(ctx, *x, [&](const Value& e) { return positive(ctx, e); });
    if (auto x = grid.find("method")) {
      using M = simulation::IntegrationMethod;
      g.method = axis<M>(ctx, *x, [&](const Value& e) {
        return choice<M>(ctx, e, {{"adams", M::adams}, {"bdf", M::bdf}});
      });
    }
    if (auto x = grid.find("arrival_threshold"))
      g.arrival_threshold =
          axis<double>(ctx, *x, [&](const Value& e) { return in_open_unit_interval(ctx, e); });
    for (std::size_t k : {g.controller.size(), g.T.size(), g.sampling_scheme.size(),
                          g.sampling_period.size(), g.tau.size(), g.noise_amplitude.size(),
                          g.disturbance_amplitude.size(), g.disturbance_frequency.size(),
                          g.rtol.size(), g.atol.size(), g.method.size(), g.arrival_threshold.size()})
      cells *= static_cast<double>(std::max<std::size_t>(k, 1));
  }
  const double runs = cells * static_cast<double>(spec.runs_per_cell);
  if (runs > kMaxSweepRuns)
    ctx.fail(rv, "expected at most 1e12 runs in the sweep, got " + format_number(runs) + " (" +
                     format_number(cells) + " cells x " + rv.node.Scalar() + " runs per cell)");
  return spec;
}

Scenario parse(const Context& ctx, const YAML::Node& root, const std::string& default_name) {
  const Mapping top(ctx, Value{root, "", root.Mark()}, kTopKeys);
  Scenario s;
  s.name = default_name;
  if (auto v = top.find("name")) s.name = read_name(ctx, *v);

  const Mapping plant(ctx,
                      top.required("plant", "the plant x' = A x + B u, a mapping with keys A and B"),
                      {"A", "B", "state_names", "state_units", "input_names", "input_units"});
  const Value av = plant.required("A", "the n x n matrix A of x' = A x + B u");
  s.A = matrix(ctx, av);
  if (s.A.rows() != s.A.cols()) ctx.fail(av, "expected a square matrix (n x n), got " + shape(s.A));
  const Index n = s.A.rows();
  const Value bv = plant.required("B", "the n x m matrix B of x' = A x + B u");
  s.B = matrix(ctx, bv);
  if (s.B.rows() != n) {
    std::string msg = "expected " + std::to_string(n) + "xm (n = " + std::to_string(n) +
                      " rows like plant.A), got " + shape(s.B);
    if (s.B.rows() == 1 && !elements(bv).front().node.IsSequence())
      msg += "; a flat list is one row: write a column as [[0], [1]]";
    ctx.fail(bv, msg);
  }
  const Index m = s.B.cols();
  const std::string n_note = "n = " + std::to_string(n) + ", the size of plant.A";
  const std::string m_note = "m = " + std::to_string(m) + ", the columns of plant.B";
  if (auto v = plant.find("state_names")) s.labels.state_names = read_labels(ctx, *v, n, n_note, false);
  if (auto v = plant.find("state_units")) s.labels.state_units = read_labels(ctx, *v, n, n_note, true);
  if (auto v = plant.find("input_names")) s.labels.input_names = read_labels(ctx, *v, m, m_note, false);
  if (auto v = plant.find("input_units")) s.labels.input_units = read_labels(ctx, *v, m, m_note, true);

  if (auto v = top.find("T")) s.T = prescribed_time(ctx, *v);
  if (auto v = top.find("horizon")) s.horizon = positive(ctx, *v);
  if (auto v = top.find("design")) s.gains = read_gains(ctx, *v, n, m);
  if (auto v = top.find("controller")) s.controller = read_controller(ctx, *v, n, m);
  s.initial_states = read_initial_states(
      ctx, top.required("initial_states", "a non-empty list of initial states, e.g. [[0.2, 0]]"), n);
  if (auto v = top.find("disturbance")) s.disturbance = read_disturbance(ctx, *v, n, m, s.horizon);
  if (auto v = top.find("noise")) s.noise = read_noise(ctx, *v, n, s.horizon);
  if (auto v = top.find("integrator")) s.integrator = read_integrator(ctx, *v);
  if (auto v = top.find("output")) s.output = read_output(ctx, *v, s.horizon);
  // A given final_window was checked against the horizon above: only the default (0.1) can be
  // longer than a short horizon, which then must have been given.
  if (s.output.final_window > s.horizon)
    ctx.fail(top.required("horizon", "").mark, "horizon",
             "expected a horizon >= output.final_window = " + format_number(s.output.final_window) +
                 " (the default; give a shorter output.final_window), got " +
                 format_number(s.horizon));
  if (auto v = top.find("seed")) s.seed = unsigned_integer(ctx, *v);
  if (auto v = top.find("delay")) s.delay = read_delay(ctx, *v, m);
  if (auto v = top.find("sampling")) s.sampling = read_sampling(ctx, *v, s.T, s.horizon);
  if (s.sampling.scheme != simulation::SamplingScheme::continuous && s.delay.tau > 0) {
    // The sampled predictor sums whole held samples (sampled_simulator.hpp): tau = N h.
    const double N = s.delay.tau / s.sampling.period;
    if (std::abs(N - std::round(N)) > 1e-9 * std::max(1.0, N)) {
      const Value dv = *top.find("delay");
      const Mapping delay(ctx, dv, {"tau", "initial_control"});
      ctx.fail(delay.required("tau", ""),
               "expected an integer multiple of sampling.period h = " +
                   format_number(s.sampling.period) + " (the sampled predictor holds tau/h whole "
                   "samples), got tau/h = " + format_number(N));
    }
  }
  // Read last: its axes are checked against the blocks they modify (noise, disturbance, T).
  if (auto v = top.find("sweep")) s.sweep = read_sweep(ctx, *v, s);
  return s;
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

Scenario load_scenario_text(const std::string& text, const std::string& path_for_messages) {
  if (text.size() > kMaxScenarioBytes) throw ScenarioError(path_for_messages, too_large_message());
  const Context ctx(path_for_messages);
  std::string default_name = std::filesystem::path(path_for_messages).stem().string();
  if (default_name.empty()) default_name = "scenario";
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
  const std::string expected = "expected a mapping with keys " + list_of(kTopKeys);
  if (counter.starts.empty() || document.IsNull())
    ctx.fail(YAML::Mark(), kDocumentPath, expected + ", got an empty document");
  if (counter.starts.size() > 1)
    ctx.fail(counter.starts[1], kDocumentPath,
             "expected one YAML document, got " +
                 (counter.starts.size() < kMaxDocuments
                      ? std::to_string(counter.starts.size())
                      : "at least " + std::to_string(kMaxDocuments)) +
                 " ('---' starts another one)");
  Scenario s;
  try {
    s = parse(ctx, document, default_name);
  } catch (const YAML::Exception& e) {  // not expected: every access is checked first
    ctx.fail(e.mark, kDocumentPath, std::string("unexpected YAML error: ") + e.msg);
  }
  s.source_path = path_for_messages;
  s.source_text = text;
  return s;
}

Scenario load_scenario_file(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (std::filesystem::is_directory(status)) throw ScenarioError(path, "cannot open (a directory)");
  if (std::filesystem::is_character_file(status) || std::filesystem::is_block_file(status))
    throw ScenarioError(path, "cannot open (a device, not a file: a scenario is a YAML file)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path, "cannot open");
  // At most kMaxScenarioBytes + 1 bytes are read, so that a pipe that never ends is refused too.
  std::string text(kMaxScenarioBytes + 1, '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  if (in.bad()) throw ScenarioError(path, "cannot open (read error)");
  text.resize(static_cast<std::size_t>(in.gcount()));
  if (text.size() > kMaxScenarioBytes) throw ScenarioError(path, too_large_message());
  return load_scenario_text(text, path);
}

}  // namespace ptsim::scenario
