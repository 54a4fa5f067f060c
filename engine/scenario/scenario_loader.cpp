#include "scenario/scenario_loader.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "scenario/scenario_sections.hpp"
#include "scenario/sweep_block.hpp"
#include "scenario/yaml_reader.hpp"

namespace ptsim::scenario {
// The three layers in turn: the document (yaml_reader), the sections and the rules on their
// values (scenario_sections), then the sweep block, whose axes are checked against the settings.
Scenario load_scenario_text(const std::string& text, const std::string& path_for_messages) {
  const yaml::Context ctx(path_for_messages);
  std::string default_name = std::filesystem::path(path_for_messages).stem().string();
  if (default_name.empty()) default_name = "scenario";
  const yaml::Value root = yaml::read_document(ctx, text);
  Scenario s;
  try {
    sections::Sections read = sections::read_sections(ctx, root, default_name);
    sections::check_settings(ctx, read.scenario);
    s = std::move(read.scenario);
    if (read.sweep) s.sweep = sections::read_sweep(ctx, *read.sweep, s);
  } catch (const YAML::Exception& e) {  // not expected: every access is checked first
    ctx.fail(e.mark, "(document)", std::string("unexpected YAML error: ") + e.msg);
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
  // At most kMaxScenarioBytes + 1 bytes are read, so that a pipe that never ends is refused too;
  // in blocks, because a buffer of the bound itself (16 MiB, zeroed) cost 40-70 ms of page
  // faults per process -- a share of a small sweep that every MPI rank paid.
  std::string text;
  char block[1 << 16];
  while (text.size() <= kMaxScenarioBytes && in) {
    in.read(block, static_cast<std::streamsize>(
                       std::min<std::size_t>(sizeof block, kMaxScenarioBytes + 1 - text.size())));
    text.append(block, static_cast<std::size_t>(in.gcount()));
  }
  if (in.bad()) throw ScenarioError(path, "cannot open (read error)");
  // too long (kMaxScenarioBytes + 1 bytes): refused by the reader
  return load_scenario_text(text, path);
}

}  // namespace ptsim::scenario
