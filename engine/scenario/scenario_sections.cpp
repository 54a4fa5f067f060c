#include "scenario/scenario_sections.hpp"

#include <algorithm>
#include <limits>

#include "scenario/closed_loop_spec.hpp"

namespace ptsim::scenario::sections {

using namespace yaml;  // NOLINT: the reader's vocabulary (Value, Mapping, number, ...)

const std::vector<std::string> kTopKeys{"name",       "plant",       "T",     "design",
                                        "controller", "initial_states", "disturbance", "noise",
                                        "integrator", "horizon",     "output", "seed",
                                        "delay",      "sampling",    "sweep"};

namespace {

// Names used in file names and tables: letters, digits, '_', '-', '.'.
std::string read_name(const Context& ctx, const Value& v) {
  const std::string name = text(ctx, v);
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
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
  const auto list = elements(ctx, v);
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

// plant: {A, B, state_names, state_units, input_names, input_units}.
void read_plant(const Context& ctx, const Value& v, Scenario& s) {
  const Mapping plant(ctx, v, {"A", "B", "state_names", "state_units", "input_names", "input_units"});
  const Value av = plant.required("A", "the n x n matrix A of x' = A x + B u");
  s.A = matrix(ctx, av);
  if (s.A.rows() != s.A.cols())
    ctx.fail(av, "expected a square matrix (n x n), got " + shape(s.A.rows(), s.A.cols()));
  const Index n = s.A.rows();
  const Value bv = plant.required("B", "the n x m matrix B of x' = A x + B u");
  s.B = matrix(ctx, bv);
  if (s.B.rows() != n) {
    std::string msg = "expected " + std::to_string(n) + "xm (n = " + std::to_string(n) +
                      " rows like plant.A), got " + shape(s.B.rows(), s.B.cols());
    if (s.B.rows() == 1 && !elements(ctx, bv).front().node.IsSequence())
      msg += "; a flat list is one row: write a column as [[0], [1]]";
    ctx.fail(bv, msg);
  }
  const Index m = s.B.cols();
  const std::string n_note = "n = " + std::to_string(n) + ", the size of plant.A";
  const std::string m_note = "m = " + std::to_string(m) + ", the columns of plant.B";
  if (auto x = plant.find("state_names")) s.labels.state_names = read_labels(ctx, *x, n, n_note, false);
  if (auto x = plant.find("state_units")) s.labels.state_units = read_labels(ctx, *x, n, n_note, true);
  if (auto x = plant.find("input_names")) s.labels.input_names = read_labels(ctx, *x, m, m_note, false);
  if (auto x = plant.find("input_units")) s.labels.input_units = read_labels(ctx, *x, m, m_note, true);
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

}  // namespace

control::ControllerOptions read_controller(const Context& ctx, const Value& v) {
  const Mapping map(ctx, v, {"kind", "gain", "tv_freeze_fraction"});
  control::ControllerOptions opt;
  if (auto kv = map.find("kind")) opt.kind = choice(ctx, *kv, control::kControllerKindNames);
  const std::string kind = control::to_string(opt.kind);
  if (opt.kind == control::ControllerKind::linear) {
    opt.linear_gain = matrix(ctx, map.required("gain", "kind linear needs the m x n gain K_lin of u = K_lin x"));
  } else if (auto gv = map.find("gain")) {
    ctx.fail(*gv, "only allowed with kind linear (kind is " + kind + ")");
  }
  if (auto fv = map.find("tv_freeze_fraction")) {
    if (opt.kind != control::ControllerKind::tv)
      ctx.fail(*fv, "only used by kind tv (kind is " + kind + ")");
    opt.tv_freeze_fraction = number(ctx, *fv);
  }
  return opt;
}

namespace {

// The defaults of the settings that are times, relative to the scenario's prescribed time T, so
// that a scenario at T = 1e-3 or 1e3 gets the same run as one at T = 1 rescaled (at T = 1 they are
// the numbers of simulation::OutputSettings and plant::SignalSpec): horizon 2 T + tau (the run
// reaches the arrival T + tau and the same span after it), output.sample_period T / 1000,
// output.final_window T / 10 (at most the horizon), a random signal's period T / 100 (the
// paper's 0.01 at T = 1). Absolute defaults made a T = 1e3 scenario a run of 2 time units that
// never reaches T, with 2e6 samples once its horizon was set, and refused a T = 1e-3 one
// (final_window 0.1 > horizon). In a sweep over T they are those of the scenario's own T.
struct TimeScaleDefaults {
  TimeScaleDefaults(double T, double horizon)
      : sample_period(1e-3 * T), final_window(std::min(0.1 * T, horizon)), signal_period(1e-2 * T) {}
  double sample_period;
  double final_window;
  double signal_period;
};

std::vector<Vector> read_initial_states(const Context& ctx, const Value& v, Index n) {
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a list of initial states (each a list of " + std::to_string(n) +
                    " numbers), e.g. [[0.2, 0]], got " + describe(v.node));
  const auto states = elements(ctx, v);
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
  return vector(ctx, v);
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

// Reads the SignalSpec part of a disturbance or noise block (the caller reads its own keys).
// dim: the signal's dimension, note: where it comes from (for messages), T: the prescribed time,
// whose hundredth is a random signal's default period (TimeScaleDefaults).
plant::SignalSpec read_signal(const Context& ctx, const Mapping& map, Index dim,
                              const std::string& note, const TimeScaleDefaults& defaults) {
  using K = plant::SignalKind;
  plant::SignalSpec spec;
  spec.period = defaults.signal_period;
  if (auto kv = map.find("kind"))
    spec.kind = choice(ctx, *kv, plant::kSignalKindNames);
  const std::string kind = plant::to_string(spec.kind);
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

  if (spec.kind == K::sinusoid) {
    spec.frequency = number(
        ctx, map.required("frequency", "kind sinusoid needs a frequency omega in rad per time unit "
                                       "(q = a sin(omega t + phase))"));
    if (auto pv = map.find("phase")) spec.phase = number(ctx, *pv);
  }
  if (spec.kind == K::random) {
    if (auto pv = map.find("period")) spec.period = number(ctx, *pv);
    if (auto dv = map.find("distribution"))
      spec.distribution = choice(ctx, *dv, plant::kRandomDistributionNames);
  }
  return spec;
}

simulation::DisturbanceSettings read_disturbance(const Context& ctx, const Value& v, Index n,
                                                 Index m, const TimeScaleDefaults& defaults) {
  const Mapping map(ctx, v,
                    {"kind", "matched", "amplitude", "frequency", "phase", "period", "distribution"});
  simulation::DisturbanceSettings d;
  const auto mv = map.find("matched");
  if (mv) d.matched = boolean(ctx, *mv);
  const Index dim = d.matched ? m : n;
  const std::string note = d.matched ? "m = " + std::to_string(m) + ", matched: q2 = B gamma"
                                     : "n = " + std::to_string(n) + ", unmatched: q2 in R^n";
  d.signal = read_signal(ctx, map, dim, note, defaults);
  if (mv && d.signal.kind == plant::SignalKind::zero)
    ctx.fail(*mv, "not used by kind none (used by kind constant, sinusoid and random)");
  return d;
}

simulation::NoiseSettings read_noise(const Context& ctx, const Value& v, Index n,
                                     const TimeScaleDefaults& defaults) {
  const Mapping map(ctx, v, {"kind", "amplitude", "frequency", "phase", "period", "distribution",
                             "initial_offset"});
  simulation::NoiseSettings q;
  const std::string note = "n = " + std::to_string(n) + ", the size of plant.A";
  q.signal = read_signal(ctx, map, n, note, defaults);
  if (auto ov = map.find("initial_offset")) q.initial_offset = vector(ctx, *ov);
  return q;
}

simulation::IntegratorSettings read_integrator(const Context& ctx, const Value& v) {
  const Mapping map(ctx, v, {"method", "frame", "rtol", "atol", "max_steps", "arrival_threshold",
                             "max_origin_events", "error_estimate", "graded_tolerances"});
  simulation::IntegratorSettings s;
  if (auto x = map.find("method")) s.method = choice(ctx, *x, simulation::kIntegrationMethodNames);
  if (auto x = map.find("frame")) s.frame = choice(ctx, *x, simulation::kIntegrationFrameNames);
  if (auto x = map.find("rtol")) s.rtol = number(ctx, *x);
  if (auto x = map.find("atol")) s.atol = number(ctx, *x);
  if (auto x = map.find("max_steps"))
    s.max_steps = static_cast<long>(positive_integer(ctx, *x, std::numeric_limits<long>::max()));
  if (auto x = map.find("arrival_threshold")) s.arrival_threshold = number(ctx, *x);
  if (auto x = map.find("max_origin_events"))
    s.max_origin_events = static_cast<int>(positive_integer(ctx, *x, std::numeric_limits<int>::max()));
  if (auto x = map.find("error_estimate")) s.error_estimate = boolean(ctx, *x);
  if (auto x = map.find("graded_tolerances")) s.graded_tolerances = boolean(ctx, *x);
  return s;
}

simulation::OutputSettings read_output(const Context& ctx, const Value& v,
                                       const TimeScaleDefaults& defaults) {
  const Mapping map(ctx, v, {"sample_period", "sampling", "log_start", "log_floor", "samples_per_decade",
                             "epsilons", "final_window", "keep_samples"});
  simulation::OutputSettings s;
  s.sample_period = defaults.sample_period;
  s.final_window = defaults.final_window;
  if (auto x = map.find("sampling")) s.sampling = choice(ctx, *x, simulation::kOutputSamplingNames);
  for (const char* key : {"log_start", "log_floor", "samples_per_decade"})
    if (auto x = map.find(key); x && s.sampling != simulation::OutputSampling::log_to_T)
      ctx.fail(*x, "only used by sampling log_to_T (sampling is uniform)");
  if (auto x = map.find("log_start")) s.log_start = number(ctx, *x);
  if (auto x = map.find("log_floor")) s.log_floor = number(ctx, *x);
  if (auto x = map.find("samples_per_decade"))
    s.samples_per_decade = static_cast<int>(positive_integer(ctx, *x, std::numeric_limits<int>::max()));
  if (auto x = map.find("sample_period")) s.sample_period = number(ctx, *x);
  if (auto x = map.find("epsilons")) {
    if (!x->node.IsSequence())
      ctx.fail(*x, "expected a list of numbers in (0, 1], got " + describe(x->node));
    s.epsilons.clear();
    for (const auto& e : elements(ctx, *x)) s.epsilons.push_back(number(ctx, e));
  }
  if (auto x = map.find("final_window")) s.final_window = number(ctx, *x);
  if (auto x = map.find("keep_samples")) s.keep_samples = boolean(ctx, *x);
  return s;
}

// delay: {tau, initial_control: {kind: zero | constant | samples, value, times, values}}.
simulation::DelaySettings read_delay(const Context& ctx, const Value& v) {
  const Mapping map(ctx, v, {"tau", "initial_control"});
  simulation::DelaySettings d;
  d.tau = number(ctx, map.required("tau", "the input delay tau >= 0 of x' = A x + B u(t - tau)"));
  const auto cv = map.find("initial_control");
  if (!cv) return d;
  const Mapping phi(ctx, *cv, {"kind", "value", "times", "values"});
  using K = simulation::InitialControlKind;
  if (auto kv = phi.find("kind")) d.initial_control = choice(ctx, *kv, simulation::kInitialControlKindNames);
  const std::string kind = simulation::to_string(d.initial_control);
  auto only = [&](const char* key, K used_by) {
    if (auto x = phi.find(key); x && d.initial_control != used_by)
      ctx.fail(*x, std::string("only used by kind ") + simulation::to_string(used_by) + " (kind is " +
                       kind + ")");
  };
  only("value", K::constant);
  only("times", K::samples);
  only("values", K::samples);
  if (d.initial_control == K::constant)
    d.phi_value = vector(ctx, phi.required("value", "kind constant needs the control value (a list "
                                                    "of m numbers)"));
  if (d.initial_control != K::samples) return d;
  const Value times = phi.required("times", "kind samples needs the sample times in [-tau, 0)");
  const Value values = phi.required("values", "kind samples needs one control value per time");
  if (!times.node.IsSequence() || times.node.size() == 0)
    ctx.fail(times, "expected a non-empty list of times in [-tau, 0), got " + describe(times.node));
  for (const auto& t : elements(ctx, times)) d.phi_times.push_back(number(ctx, t));
  if (!values.node.IsSequence())
    ctx.fail(values, "expected a list of control values (one per time), got " + describe(values.node));
  // The values are the columns of one matrix: each as long as the first.
  const auto u_list = elements(ctx, values);
  for (std::size_t j = 0; j < u_list.size(); ++j) {
    const Vector u = vector(ctx, u_list[j]);
    if (j == 0) d.phi_values.resize(u.size(), static_cast<Index>(u_list.size()));
    if (u.size() != d.phi_values.rows())
      ctx.fail(u_list[j], "expected " + entries_text(static_cast<std::size_t>(d.phi_values.rows())) +
                              " like values[0], got " + std::to_string(u.size()));
    d.phi_values.col(static_cast<Index>(j)) = u;
  }
  return d;
}

// sampling: {scheme: continuous | explicit | consistent, period, landing_samples}.
simulation::SamplingSettings read_sampling(const Context& ctx, const Value& v) {
  const Mapping map(ctx, v, {"scheme", "period", "landing_samples"});
  simulation::SamplingSettings s;
  using S = simulation::SamplingScheme;
  if (auto x = map.find("scheme")) s.scheme = choice(ctx, *x, control::kSamplingSchemeNames);
  // landing_samples: its lower bound nn (the samples the sampled pair needs) is checked with the
  // design, its other rules by validate_settings.
  if (auto x = map.find("landing_samples"))
    s.landing_samples = static_cast<int>(positive_integer(ctx, *x, control::kMaxLandingSamples));
  const auto pv = map.find("period");
  if (s.scheme == S::continuous) {
    if (pv) ctx.fail(*pv, "only used by the sampled schemes explicit and consistent (scheme is continuous)");
    return s;
  }
  s.period = number(ctx, map.required("period", std::string("scheme ") + simulation::to_string(s.scheme) +
                                                    " needs the sampling period h in (0, T]"));
  return s;
}

}  // namespace

Sections read_sections(const Context& ctx, const Value& root, const std::string& default_name) {
  const Mapping top(ctx, root, kTopKeys);
  Sections out;
  Scenario& s = out.scenario;
  s.name = default_name;
  if (auto v = top.find("name")) s.name = read_name(ctx, *v);
  read_plant(ctx, top.required("plant", "the plant x' = A x + B u, a mapping with keys A and B"), s);
  const Index n = s.A.rows(), m = s.B.cols();
  if (auto v = top.find("T")) s.T = number(ctx, *v);
  // The delay before the horizon: its default is 2 T + tau (TimeScaleDefaults).
  if (auto v = top.find("delay")) s.delay = read_delay(ctx, *v);
  s.horizon = 2 * s.T + s.delay.tau;
  if (auto v = top.find("horizon")) s.horizon = number(ctx, *v);
  const TimeScaleDefaults defaults{s.T, s.horizon};
  if (auto v = top.find("design")) s.gains = read_gains(ctx, *v, n, m);
  if (auto v = top.find("controller")) s.controller = read_controller(ctx, *v);
  s.initial_states = read_initial_states(
      ctx, top.required("initial_states", "a non-empty list of initial states, e.g. [[0.2, 0]]"), n);
  if (auto v = top.find("disturbance")) s.disturbance = read_disturbance(ctx, *v, n, m, defaults);
  if (auto v = top.find("noise")) s.noise = read_noise(ctx, *v, n, defaults);
  if (auto v = top.find("integrator")) s.integrator = read_integrator(ctx, *v);
  if (auto v = top.find("output")) {
    s.output = read_output(ctx, *v, defaults);
  } else {
    s.output.sample_period = defaults.sample_period;
    s.output.final_window = defaults.final_window;
  }
  if (auto v = top.find("seed")) s.seed = unsigned_integer(ctx, *v);
  if (auto v = top.find("sampling")) s.sampling = read_sampling(ctx, *v);
  out.sweep = top.find("sweep");
  return out;
}

void fail_at_key(const Context& ctx, const simulation::SpecError& e) {
  const Context::Position at = ctx.position(e.path());
  ctx.fail(at.mark, e.path(),
           at.given ? e.message()
                    : e.message() + " (the default value: " + e.path() + " is not in the file)");
}

void check_settings(const Context& ctx, const Scenario& s) {
  try {
    simulation::validate_settings(loop_settings(s), plant_shape(s));
  } catch (const simulation::SpecError& e) {
    fail_at_key(ctx, e);
  }
}

}  // namespace ptsim::scenario::sections
