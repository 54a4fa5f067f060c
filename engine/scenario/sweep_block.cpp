#include "scenario/sweep_block.hpp"

#include <algorithm>

#include "scenario/closed_loop_spec.hpp"
#include "scenario/scenario_sections.hpp"

namespace ptsim::scenario::sections {

using namespace yaml;  // NOLINT: the reader's vocabulary (Value, Mapping, number, ...)

namespace {

// ---- sweep -----------------------------------------------------------------------------------

// The largest number of runs per cell, histogram bins and runs of a sweep (sanity bounds: a run
// index and its row must stay addressable; 1e12 runs at 1e4 runs/s would take three years).
constexpr long long kMaxRunsPerCell = 1000000000;
constexpr long long kMaxHistogramBins = 100000;
constexpr double kMaxSweepRuns = 1e12;

// A bound on ||x0||: > 0 and in the supported range of initial states (closed_loop_spec.hpp).
double initial_norm(const Context& ctx, const Value& v) {
  const double x = positive(ctx, v);
  if (const std::string p = initial_norm_problem(x); !p.empty()) ctx.fail(v, p);
  return x;
}

// A non-empty list, the elements read by `read`.
template <class T, class F>
std::vector<T> axis(const Context& ctx, const Value& v, F read) {
  if (!v.node.IsSequence())
    ctx.fail(v, "expected a non-empty list of values (a grid axis), got " + describe(v.node));
  const auto list = elements(ctx, v);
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
  if (auto x = map.find("direction"))
    d.direction = choice(ctx, *x, sweep::kDirectionKindNames);
  if (auto x = map.find("norm"))
    d.norm = choice(ctx, *x, sweep::kDirectionNormNames);
  const auto dv = map.find("directions");
  if (d.direction == D::list) {
    const Value lv = map.required("directions", "direction list needs the list of directions "
                                                "(each a list of n numbers)");
    if (!lv.node.IsSequence() || lv.node.size() == 0)
      ctx.fail(lv, "expected a non-empty list of directions, e.g. [[1, 0], [0, 1]], got " +
                       describe(lv.node));
    const std::string note = "n = " + std::to_string(n) + ", the size of plant.A";
    for (const auto& e : elements(ctx, lv)) {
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
      d.magnitude = choice(ctx, *kv, sweep::kMagnitudeKindNames);
    const bool log_uniform = d.magnitude == M::log_uniform;
    const char* kind = sweep::to_string(d.magnitude);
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

sweep::ControllerChoice read_controller_choice(const Context& ctx, const Value& v) {
  sweep::ControllerChoice c;
  if (v.node.IsMap()) {
    c.options = read_controller(ctx, v);
  } else {
    c.options.kind = choice(ctx, v, control::kControllerKindNames);
    if (c.options.kind == control::ControllerKind::linear)
      ctx.fail(v, "kind linear needs its gain: write the mapping {kind: linear, gain: [[...]]}");
  }
  c.name = control::to_string(c.options.kind);
  return c;
}

// Checks an axis value by the rules of the field it sets: the scenario's settings with `set`
// applied go through validate_settings, with T = T. A rule of `field` (or of a key inside it, as
// controller.gain) is reported at the value, a rule of another field with its key path.
template <class Set>
void check_axis_value(const Context& ctx, const Value& e, const Scenario& s, double T,
                      const std::string& field, Set set) {
  simulation::ClosedLoopSpec spec = loop_settings(s);
  set(spec);
  simulation::PlantShape shape = plant_shape(s);
  shape.T = T;
  try {
    simulation::validate_settings(spec, shape);
  } catch (const simulation::SpecError& err) {
    const std::string& p = err.path();
    const bool inside = p.compare(0, field.size(), field) == 0 &&
                        (p.size() == field.size() || p[field.size()] == '.' || p[field.size()] == '[');
    if (!inside) ctx.fail(e, "with this value, " + p + ": " + err.message());
    const std::string path = e.path + p.substr(field.size());
    ctx.fail(ctx.position(path).mark, path, err.message());
  }
}

// The grid's axes, each value checked by the rule of its field (check_axis_value); the sampling
// axes with the smallest T of the sweep, with a sampled scheme.
sweep::GridAxes read_grid(const Context& ctx, const Value& v, const Scenario& s) {
  const Mapping grid(ctx, v, {"controller", "T", "sampling_scheme", "sampling_period", "tau",
                              "noise_amplitude", "disturbance_amplitude", "disturbance_frequency",
                              "rtol", "atol", "method", "arrival_threshold"});
  using Spec = simulation::ClosedLoopSpec;
  sweep::GridAxes g;
  if (auto x = grid.find("controller"))
    g.controller = axis<sweep::ControllerChoice>(ctx, *x, [&](const Value& e) {
      sweep::ControllerChoice c = read_controller_choice(ctx, e);
      check_axis_value(ctx, e, s, s.T, "controller", [&](Spec& spec) { spec.controller = c.options; });
      return c;
    });
  if (auto x = grid.find("T"))
    g.T = axis<double>(ctx, *x, [&](const Value& e) {
      const double T = number(ctx, e);
      check_axis_value(ctx, e, s, T, "T", [](Spec&) {});
      return T;
    });
  using S = simulation::SamplingScheme;
  const auto scheme_v = grid.find("sampling_scheme");
  if (scheme_v)
    g.sampling_scheme = axis<S>(ctx, *scheme_v, [&](const Value& e) {
      return choice(ctx, e, control::kSamplingSchemeNames);
    });
  const double T_min = g.T.empty() ? s.T : *std::min_element(g.T.begin(), g.T.end());
  if (auto x = grid.find("sampling_period"))
    g.sampling_period = axis<double>(ctx, *x, [&](const Value& e) {
      const double h = number(ctx, e);
      check_axis_value(ctx, e, s, T_min, "sampling.period", [&](Spec& spec) {
        if (spec.sampling.scheme == S::continuous) spec.sampling.scheme = S::explicit_hold;
        spec.sampling.period = h;
      });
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
      check_axis_value(ctx, e, s, s.T, "delay.tau", [&](Spec& spec) { spec.delay.tau = tau; });
      return tau;
    });
  if (auto x = grid.find("noise_amplitude")) {
    if (s.noise.signal.kind == plant::SignalKind::zero)
      ctx.fail(*x, "needs a noise block of kind constant, sinusoid or random (the axis sets its "
                   "amplitude), got no noise");
    // A noise amplitude is a size (0: an exact measurement), whatever the noise's kind.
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
    g.disturbance_amplitude = axis<double>(ctx, *x, [&](const Value& e) {
      const double a = number(ctx, e);
      check_axis_value(ctx, e, s, s.T, "disturbance.amplitude",
                       [&](Spec& spec) { spec.disturbance.signal.amplitude.setConstant(a); });
      return a;
    });
  }
  if (auto x = grid.find("disturbance_frequency")) {
    if (s.disturbance.signal.kind != plant::SignalKind::sinusoid)
      ctx.fail(*x, "needs a disturbance block of kind sinusoid (the axis sets its frequency)");
    g.disturbance_frequency = axis<double>(ctx, *x, [&](const Value& e) { return number(ctx, e); });
  }
  auto integrator_axis = [&](const char* key, const std::string& field, double simulation::IntegratorSettings::*member) {
    std::vector<double> out;
    if (auto x = grid.find(key))
      out = axis<double>(ctx, *x, [&](const Value& e) {
        const double value = number(ctx, e);
        check_axis_value(ctx, e, s, s.T, field, [&](Spec& spec) { spec.integrator.*member = value; });
        return value;
      });
    return out;
  };
  g.rtol = integrator_axis("rtol", "integrator.rtol", &simulation::IntegratorSettings::rtol);
  g.atol = integrator_axis("atol", "integrator.atol", &simulation::IntegratorSettings::atol);
  if (auto x = grid.find("method"))
    g.method = axis<simulation::IntegrationMethod>(
        ctx, *x, [&](const Value& e) { return choice(ctx, e, simulation::kIntegrationMethodNames); });
  g.arrival_threshold = integrator_axis("arrival_threshold", "integrator.arrival_threshold",
                                        &simulation::IntegratorSettings::arrival_threshold);
  return g;
}

}  // namespace

sweep::SweepSpec read_sweep(const Context& ctx, const Value& v, const Scenario& s) {
  const Mapping map(ctx, v, {"runs_per_cell", "seed", "initial_state", "grid", "histogram_bins"});
  const Index n = s.A.rows();
  sweep::SweepSpec spec;
  const Value rv = map.required("runs_per_cell", "the number of runs per grid cell");
  spec.runs_per_cell = static_cast<std::uint64_t>(positive_integer(ctx, rv, kMaxRunsPerCell));
  if (auto x = map.find("seed")) spec.seed = unsigned_integer(ctx, *x);
  if (auto x = map.find("histogram_bins"))
    spec.histogram_bins = static_cast<int>(positive_integer(ctx, *x, kMaxHistogramBins));
  if (auto x = map.find("initial_state")) spec.initial_state = read_sweep_initial_state(ctx, *x, n);

  double cells = 1;
  if (auto gv = map.find("grid")) {
    spec.grid = read_grid(ctx, *gv, s);
    const auto& g = spec.grid;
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

}  // namespace ptsim::scenario::sections
