#pragma once
// Reading a scenario file (YAML) into scenario::Scenario, with every field validated, in three
// layers: the strict YAML reader (yaml_reader.hpp: scalars, matrices, keys, positions), the
// scenario's sections (scenario_sections.hpp) with the rules of simulation::validate_settings
// (simulation/closed_loop_spec.hpp) reported at the key they name, and the sweep block
// (sweep_block.hpp). The schema is the struct (scenario.hpp); scenarios/README.md documents every
// key with its unit and default. Summary of the rules (the README has the full tables):
//
//  * Every key is optional except plant.A, plant.B and initial_states (and, if a `design:` block is
//    present, its four gains; for controller kind `linear`, controller.gain). Absent keys keep the
//    struct's defaults. Unknown keys, duplicate keys and keys the chosen kind does not use (e.g.
//    `frequency` for a random disturbance, `gain` for kind ct) are errors that list the allowed keys.
//  * Scalars are strict: a number is a plain decimal literal (`1`, `-0.5`, `1.0e-3`); `.nan`/`.inf`
//    are recognised and rejected as non-finite; a quoted "1.0" is a string, not a number. Integer
//    fields take integer literals only (`200000`, not `2e5` or `200000.0`). Booleans are
//    `true`/`false` only (not `yes`, `on`, `1` or "true").
//  * Sanity bound: every number must satisfy |value| <= kMaxMagnitude = 1e150, so that the product
//    of any two inputs (A x, B u, ...) is still finite in double precision; larger values are
//    rejected as absurd ("expected |value| <= 1e150").
//  * A matrix is a list of rows, `[[0, 1], [-1, 0]]`. A flat list `[a, b]` is read as one row
//    (1 x 2): for B with m = 1 write the column `[[0], [1]]`; `B: [0, 1]` gives "expected 2xm ...,
//    got 1x2". A vector (an initial state, initial_offset, a list amplitude) is a flat list
//    `[0.2, 0]` or, equivalently, a column `[[0.2], [0]]`.
//  * Absurd sizes are rejected: horizon / output.sample_period <= 1e7 samples,
//    horizon / period <= 1e7 held values for random signals, matrices of at most 200 x 200.
//  * One YAML document per file; control characters in keys or values are shown as \xNN in
//    messages. At most kMaxScenarioBytes (16 MiB) of text; a regular file or a pipe, not a device;
//    lists and mappings nested at most 499 deep (yaml-cpp's depth limit), "nesting too deep" beyond.
//
// Errors: ScenarioError, what() = "<file>:<line>:<column>: <key.path>: <message>", line and column
// 1-based (from yaml-cpp's marks). The key path joins mapping keys with '.' and list indices as
// [i], counted from 0 (e.g. "plant.A[1][0]", "initial_states[2]"). A missing key is reported at its
// parent's position; a key with an empty value at the key's position. A YAML syntax error has
// yaml-cpp's position and the key path "(syntax)"; a document that is not a mapping "(document)".
// A file that cannot be read: "<file>: cannot open".

#include <string>

#include "scenario/scenario.hpp"
#include "scenario/yaml_reader.hpp"  // ScenarioError and the reader's bounds (kMaxMagnitude, ...)

namespace ptsim::scenario {

// Reads the file and parses it; source_path = path, source_text = the file's text.
// Throws ScenarioError (a math::InputError) for an unreadable file or any invalid content.
Scenario load_scenario_file(const std::string& path);

// Parses YAML text; path_for_messages names it in errors, becomes source_path and gives the
// default name (its file name without extension; "scenario" if empty).
Scenario load_scenario_text(const std::string& text, const std::string& path_for_messages);

}  // namespace ptsim::scenario
