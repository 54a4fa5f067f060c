#pragma once
// The scenario's sections (plant, T, design, controller, initial_states, disturbance, noise,
// integrator, output, delay, sampling) read from the document root by the strict YAML layer
// (yaml_reader.hpp): which keys each mapping allows, which keys a kind uses, the types and the
// sizes that reading needs (A square, B with n rows, the gains of a design block, n entries per
// initial state). The rules on the values of the settings are not here: they are
// simulation::validate_settings (closed_loop_spec.hpp), which check_settings() runs on what was
// read and reports at the position of the key it names.

#include <optional>
#include <string>
#include <vector>

#include "scenario/scenario.hpp"
#include "scenario/yaml_reader.hpp"

namespace ptsim::scenario::sections {

// The keys allowed at the top level.
extern const std::vector<std::string> kTopKeys;

struct Sections {
  Scenario scenario;               // without source_path, source_text and sweep
  std::optional<yaml::Value> sweep;  // the `sweep:` block, read after check_settings
};
Sections read_sections(const yaml::Context& ctx, const yaml::Value& root, const std::string& default_name);

// controller: {kind, gain, tv_freeze_fraction} (also an element of a sweep's controller axis).
control::ControllerOptions read_controller(const yaml::Context& ctx, const yaml::Value& v);

// simulation::validate_settings on the scenario's settings; a violated rule is reported at the
// position of the key it names, or, for a default value, at its parent's (as a missing key).
void check_settings(const yaml::Context& ctx, const Scenario& s);
// The same report for a SpecError caught elsewhere.
[[noreturn]] void fail_at_key(const yaml::Context& ctx, const simulation::SpecError& e);

}  // namespace ptsim::scenario::sections
